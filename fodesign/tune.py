"""Tuning a controller's free parameters on *tuning seeds*, through the campaign engine.

The fair comparison (issue 13) gives every controller the same optimiser, objective and budget:

- **Draws.** :func:`draws_campaign` builds one campaign on a scenario: random follower starts
  (uniform on the box of the scenario's starts, widened by 1), leader starts (normal, standard
  deviation :data:`LEADER_SPREAD`), and per follower a fault onset in [0.3 T, 0.5 T], a clearance
  in [0.65 T, 0.85 T], an effectiveness beta^F in [0.3, 1] and a bias 0.2 or cos(2.5 t) of (4).
  Its draws 0, 1, ... are the *tuning seeds*; :data:`EVALUATION_OFFSET` and up are reserved for
  the held-out evaluation (:mod:`fodesign.compare.fair`), so the tuner cannot see them
  (:func:`tune` refuses a seed at or above the offset).
- **Objective** (:func:`case_objective`): on each tuning seed,
  ``J = ITAE + lambda * E``, ``ITAE = int t max_i dist(s_i, Co{v_k}) dt`` (eqs. (11)-(12), the
  worst follower's hull distance), ``E = int sum_i ||u_i||^2 dt`` and ``lambda =``
  :data:`EFFORT_WEIGHT`; a blow-up at ``t_b`` scores ``BLOWUP_PENALTY * (2 - t_b / T)`` (worse
  than any completed run, and a later blow-up is better, so the optimiser has a slope out of the
  unstable region). The objective of a candidate is the mean of ``J`` over the tuning seeds.
- **Optimiser** (:func:`tune`), in the unit cube of the parameters (log scale where stated):
  the scenario's own values, a Latin hypercube of :data:`EXPLORE_SHARE` of the candidates run as
  one parallel batch (a start that blows up, as the paper's PID gains do, still finds the stable
  region), then bounded Nelder--Mead (``scipy.optimize.minimize``) from the best point,
  restarted with a halved simplex while the budget lasts. The **budget** is
  a number of simulations (candidates times tuning seeds), the initial point included.
- **Parameters** (:data:`TUNABLES`): per controller id the scenario-data paths the tuner sets.
  The proposed controller's free parameters are its adaptation rates (15) in three groups
  (gamma3-4 of the sign terms, gamma5-6 of the fuzzy weights, gamma7-8 of beta and mu) and the
  sign slope ``sign_k`` (section 5.2). ``eps1``/``eps2`` of (18) do not enter the simulated law
  (9), (15)-(17) (only the certificate), so tuning them cannot change a run.
"""

from __future__ import annotations

import copy
import dataclasses
import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from fodesign.errors import ScenarioError, echo
from fodesign.options import integer, positive
from fodesign.registry import Registry

__all__ = [
    "EFFORT_WEIGHT", "EVALUATION_OFFSET", "TUNABLES", "Parameter", "case_objective",
    "draws_campaign", "explicit_defaults", "json_ready", "tune",
]  # fmt: skip

#: lambda of the objective: the proposed controller's effort at the shipped gains of
#: ``repaired`` (1.7e4 over 10 s) then weighs about 1/8 of its ITAE (1.35).
EFFORT_WEIGHT = 1e-5
#: Score of a blow-up at t = 0 is twice this; at t = T, once (module docstring).
BLOWUP_PENALTY = 1e6
#: Draw indices from here on are evaluation seeds; tuning seeds lie below.
EVALUATION_OFFSET = 1000
#: Campaign seed of the fair comparison's draws (the date the protocol was fixed).
DRAWS_SEED = 20261215
#: Share of the candidates spent on the Latin-hypercube start (the rest: Nelder--Mead).
EXPLORE_SHARE = 0.4
#: Standard deviation of the leaders' random starts (state units).
LEADER_SPREAD = 0.1
#: Horizon and step of the tuning and evaluation runs (s).
HORIZON, STEP = 10.0, 1e-3
OBJECTIVE = (
    "mean over the tuning seeds of ITAE(max_i dist(s_i, Co{v_k})) + "
    f"{EFFORT_WEIGHT:g} * int sum_i ||u_i||^2 dt; a blow-up at t_b scores "
    f"{BLOWUP_PENALTY:g} * (2 - t_b / T)"
)
OPTIMISER = (
    "the scenario's values, then a Latin hypercube (scipy.stats.qmc, 40 % of the candidates, "
    "one parallel batch), then scipy.optimize.minimize(method='Nelder-Mead') with bounds from "
    "the best point, restarted with a halved simplex until the budget (simulations) is spent; "
    "all in the unit cube of the parameters (log scale where marked)"
)


# ----------------------------------------------------------------------------- parameters
@dataclass(frozen=True)
class Parameter:
    """One coordinate of the tuner: the scenario-data paths it sets and its range.

    ``index`` selects one entry of a vector-valued path (a per-axis gain); ``default`` is the
    value when the base data does not write the path (the loader's default).
    """

    name: str
    paths: tuple[str, ...]
    lo: float
    hi: float
    log: bool = True
    index: int | None = None
    default: float = 1.0

    def to_unit(self, value: float) -> float:
        """The value's coordinate in [0, 1] (clipped)."""
        v = min(max(float(value), self.lo), self.hi)
        if self.log:
            return math.log(v / self.lo) / math.log(self.hi / self.lo)
        return (v - self.lo) / (self.hi - self.lo)

    def from_unit(self, x: float) -> float:
        """The value at coordinate ``x`` (clipped to [0, 1])."""
        x = min(max(float(x), 0.0), 1.0)
        if self.log:
            return float(self.lo * (self.hi / self.lo) ** x)
        return float(self.lo + x * (self.hi - self.lo))


def _proposed(n: int) -> tuple[Parameter, ...]:
    rate = {"lo": 1.0, "hi": 1000.0, "default": 1.0}
    return (
        Parameter("gamma_sign", ("controller.gamma3", "controller.gamma4"), **rate),
        Parameter("gamma_fuzzy", ("controller.gamma5", "controller.gamma6"), **rate),
        Parameter("gamma_gain", ("controller.gamma7", "controller.gamma8"), **rate),
        Parameter("sign_k", ("controller.sign_k",), 1.0, 100.0, default=10.0),
    )


def _pid(n: int) -> tuple[Parameter, ...]:
    # ranges measured on repaired at h = 1e-3 (PECE): above them the explicit solver, not the
    # loop, fails (K_p 500 blows up at 0.014 s; K_d / T_f above ~400)
    out = []
    for gain, lo, hi, default in (("kp", 0.5, 300.0, 0.8), ("ki", 0.01, 1000.0, 0.5),
                                  ("kd", 0.001, 15.0, 0.2)):  # fmt: skip
        out += [Parameter(f"{gain}[{k}]", (f"baselines.pid.{gain}",), lo, hi, index=k,
                          default=default) for k in range(n)]  # fmt: skip
    return tuple(out)


def _type1(n: int) -> tuple[Parameter, ...]:
    # the error, rate and output at which the FLC saturates (fodesign.baselines.type1)
    return (
        Parameter("input_scale", ("baselines.type1.input_scale",), 0.01, 50.0, default=45.0),
        Parameter("rate_scale", ("baselines.type1.rate_scale",), 0.05, 1000.0, default=180.0),
        Parameter("output_scale", ("baselines.type1.output_scale",), 5.0, 2000.0, default=20.0),
    )


#: Controller id -> ``params(n_state) -> tuple[Parameter, ...]``.
TUNABLES: Registry[Callable[[int], tuple[Parameter, ...]]] = Registry(
    "tunable controller", "--controller"
)
TUNABLES.register("symbolic", _proposed, display="proposed",
                  doc="gamma3-4, gamma5-6, gamma7-8 of (15) and sign_k")  # fmt: skip
TUNABLES.register("pid", _pid, display="PID", doc="per-axis K_p, K_i, K_d shared by followers")
TUNABLES.register("type1", _type1, display="type-1 fuzzy", doc="input, rate, output scaling")
#: What the CLI accepts for ``--controller`` besides the ids.
ALIASES = {"proposed": "symbolic"}


def controller_id(name: object) -> str:
    """The canonical id of a tunable controller (``proposed`` is ``symbolic``)."""
    name = ALIASES.get(name, name) if isinstance(name, str) else name
    if name not in TUNABLES.names():
        raise ScenarioError("--controller", f"expected one of pid, type1, proposed, got "
                                            f"{echo(name)}")  # fmt: skip
    return str(name)


# ----------------------------------------------------------------------------- data paths
def _get(data: dict, path: str):
    node = data
    for seg in path.split("."):
        if not isinstance(node, dict) or seg not in node:
            return None
        node = node[seg]
    return node


def set_path(data: dict, path: str, value: object) -> None:
    """Set a dotted path in nested mappings, creating the missing ones."""
    parts = path.split(".")
    node = data
    for seg in parts[:-1]:
        node = node.setdefault(seg, {})
    node[parts[-1]] = value


def explicit_defaults(data: dict, params: Sequence[Parameter], n: int) -> dict:
    """``data`` with every tuned path written out (its default where absent), so the campaign
    engine -- which only sets paths the base file writes -- can set them."""
    out = copy.deepcopy(data)
    for p in params:
        for path in p.paths:
            cur = _get(out, path)
            if p.index is not None:
                vec = list(cur) if isinstance(cur, list) else [p.default if cur is None
                                                                else cur] * n  # fmt: skip
                set_path(out, path, [float(v) for v in vec])
            elif cur is None:
                set_path(out, path, float(p.default))
    return out


def current_values(data: dict, params: Sequence[Parameter]) -> np.ndarray:
    """The base data's value of each parameter (first path; per-follower lists: their mean)."""
    vals = []
    for p in params:
        cur = _get(data, p.paths[0])
        if p.index is not None and isinstance(cur, list):
            cur = cur[p.index]
        elif isinstance(cur, list):
            cur = float(np.mean(cur))
        vals.append(p.default if cur is None else float(cur))
    return np.array(vals, dtype=float)


def variant(values: Sequence[float], params: Sequence[Parameter], data: dict, n: int) -> dict:
    """``{path: value}`` setting each parameter (vector paths assembled from their entries)."""
    out: dict[str, object] = {}
    for p, v in zip(params, values, strict=True):
        for path in p.paths:
            if p.index is None:
                out[path] = float(v)
            else:
                vec = out.get(path) or list(_get(data, path) or [p.default] * n)
                vec = [float(x) for x in vec]
                vec[p.index] = float(v)
                out[path] = vec
    return out


# ----------------------------------------------------------------------------- the draws
def draws_campaign(scenario: str, *, controller: str = "symbolic", t_end: float = HORIZON,
                   step: float = STEP, data: dict | None = None):  # fmt: skip
    """The campaign whose draws are the tuning and evaluation seeds (module docstring).

    ``scenario`` is a built-in name or a file; ``data`` (its parsed YAML, possibly with
    :func:`explicit_defaults` written in) replaces the base text when given. Every saved sample
    is kept (``samples`` = steps + 1): the metrics are taken on the solver's full grid.
    """
    from fodesign.sweep.draw import parsed_base
    from fodesign.sweep.spec import campaign_from_data

    t_end, step = positive(t_end, "--horizon"), positive(step, "--step")
    probe = campaign_from_data({"name": "fair-draws", "base": scenario, "t_end": t_end,
                                "step": step})  # fmt: skip
    base = copy.deepcopy(parsed_base(probe.base_text)) if data is None else data
    vary: dict[str, object] = {}
    starts = np.array([f["initial"] for f in base["followers"]], dtype=float)
    lo, hi = starts.min(axis=0) - 1.0, starts.max(axis=0) + 1.0
    vary["followers.*.initial"] = {"uniform": [lo.tolist(), hi.tolist()]}
    for k, ld in enumerate(base["leaders"]):
        if "initial" in ld:
            vary[f"leaders.{k}.initial"] = {"normal": [list(map(float, ld["initial"])),
                                                       LEADER_SPREAD]}  # fmt: skip
    if all(f.get("faults") for f in base["followers"]):
        vary.update({
            "followers.*.faults.0.start": {"uniform": [0.3 * t_end, 0.5 * t_end]},
            "followers.*.faults.0.end": {"uniform": [0.65 * t_end, 0.85 * t_end]},
            "followers.*.faults.0.effectiveness": {"uniform": [0.3, 1.0]},
            "followers.*.faults.0.bias": {"choice": [0.2, "cos(2.5*t)"]},
        })  # fmt: skip
    camp = campaign_from_data({
        "name": "fair-draws", "base": scenario, "t_end": t_end, "step": step,
        "method": "pece", "controller": controller, "faults": True, "seed": DRAWS_SEED,
        "cases": 2 * EVALUATION_OFFSET, "vary": vary,
        "samples": int(math.ceil(t_end / step)) + 1,
    })  # fmt: skip
    if data is not None:
        import yaml

        camp = dataclasses.replace(camp, base_text=yaml.safe_dump(data, sort_keys=False))
    return camp


# ----------------------------------------------------------------------------- objective
def case_objective(row: dict, t_end: float) -> float:
    """``J`` of one campaign row (module docstring): ITAE + lambda effort, or the penalty."""
    status = row.get("status")
    if status == "ok":
        j = float(row["itae"]) + EFFORT_WEIGHT * float(row["control_effort"])
        return min(j, BLOWUP_PENALTY) if math.isfinite(j) else BLOWUP_PENALTY
    tb = row.get("blowup_time")
    tb = float(tb) if status == "blowup" and tb is not None and math.isfinite(tb) else 0.0
    return BLOWUP_PENALTY * (2.0 - min(max(tb / t_end, 0.0), 1.0))


def _check_seeds(seeds: object) -> list[int]:
    if isinstance(seeds, int | np.integer):
        seeds = list(range(int(seeds)))
    if not isinstance(seeds, Sequence) or not seeds:
        raise ScenarioError("--tuning-seeds", f"expected a count or a list of draw indices, "
                                              f"got {echo(seeds)}")  # fmt: skip
    out = [integer(s, f"tuning_seeds[{k}]", lo=0, hi=EVALUATION_OFFSET - 1)
           for k, s in enumerate(seeds)]  # fmt: skip
    if len(set(out)) != len(out):
        raise ScenarioError("--tuning-seeds", f"expected distinct seeds, got {out}")
    return out


def json_ready(x: object) -> object:
    """``x`` with numpy scalars as Python numbers and non-finite floats as None (JSON)."""
    if isinstance(x, dict):
        return {k: json_ready(v) for k, v in x.items()}
    if isinstance(x, list | tuple):
        return [json_ready(v) for v in x]
    if isinstance(x, np.floating | np.integer):
        x = x.item()
    if isinstance(x, float) and not math.isfinite(x):
        return None
    return x


# ----------------------------------------------------------------------------- the optimiser
class _Budget(Exception):
    """The budget is spent (ends the current Nelder--Mead run)."""


def tune(
    scenario: str,
    *,
    controller: str,
    budget: int,
    tuning_seeds: int | Sequence[int] = 2,
    t_end: float = HORIZON,
    step: float = STEP,
    client=None,
    workers: int | None = None,
    scheduler: str | None = None,
    progress: Callable[[int, int, float], object] | None = None,
) -> dict:
    """Tune ``controller`` on ``scenario`` over the tuning seeds (module docstring).

    Parameters
    ----------
    scenario : str
        A built-in scenario name or a scenario file.
    controller : str
        ``"pid"``, ``"type1"``, ``"symbolic"`` (or ``"proposed"``).
    budget : int
        Simulations to spend, at least one candidate (``len(tuning_seeds)``).
    tuning_seeds : int or sequence of int
        Draw indices of :func:`draws_campaign` below :data:`EVALUATION_OFFSET` (an int ``k``:
        ``0 .. k-1``).
    t_end, step : float
        Horizon and step of each run.
    client, workers, scheduler
        The Dask cluster, as for :func:`fodesign.sweep.run`.
    progress : callable, optional
        ``progress(simulations_done, budget, best_objective)`` after each candidate.

    Returns
    -------
    dict
        The tune file's content: ``gains`` ({path: value}), ``objective`` (its definition),
        ``objective_initial``, ``objective_final``, ``budget``, ``simulations``,
        ``tuning_seeds``, ``controller``, ``scenario``, ``optimiser``, ``parameters`` (name,
        range, initial and final value each), ``history`` (objective per candidate) and
        ``wall_time_s``.
    """
    from scipy.optimize import minimize
    from scipy.stats import qmc

    from fodesign.sweep.draw import parsed_base
    from fodesign.sweep.runner import _client, _close, run_variants

    t0 = time.perf_counter()
    ctrl = controller_id(controller)
    seeds = _check_seeds(tuning_seeds)
    budget = integer(budget, "--budget", lo=len(seeds))
    probe = draws_campaign(scenario, controller=ctrl, t_end=t_end, step=step)
    raw = copy.deepcopy(parsed_base(probe.base_text))
    n = int(raw.get("n_state", len(raw["followers"][0]["initial"])))
    params = TUNABLES.get(ctrl)(n)
    data = explicit_defaults(raw, params, n)
    camp = draws_campaign(scenario, controller=ctrl, t_end=t_end, step=step, data=data)
    v0 = current_values(data, params)
    x0 = np.array([p.to_unit(v) for p, v in zip(params, v0, strict=True)])
    cache: dict[tuple, float] = {}
    history: list[float] = []
    state = {"sims": 0, "best": math.inf, "best_x": x0}
    owned = False
    if client is None:
        client, owned = _client(scheduler, workers)

    def evaluate(xs: Sequence[np.ndarray]) -> list[float]:
        """Objectives of candidates (unit cube), new ones in one batch; raises _Budget."""
        xs = [np.clip(np.asarray(x, dtype=float), 0.0, 1.0) for x in xs]
        keys = [tuple(np.round(x, 12)) for x in xs]
        new = [i for i, key in enumerate(keys) if key not in cache]
        if state["sims"] + len(new) * len(seeds) > budget:
            raise _Budget
        if new:
            cands = [[p.from_unit(v) for p, v in zip(params, xs[i], strict=True)] for i in new]
            rows = run_variants(camp, [variant(c, params, data, n) for c in cands], cases=seeds,
                                client=client).to_dict("records")  # fmt: skip
            state["sims"] += len(new) * len(seeds)
            for k, i in enumerate(new):
                j = float(np.mean([case_objective(r, t_end) for r in rows if r["variant"] == k]))
                cache[keys[i]] = j
                history.append(j)
                if j < state["best"]:
                    state["best"], state["best_x"] = j, xs[i]
            if progress is not None:
                progress(state["sims"], budget, state["best"])
        return [cache[key] for key in keys]

    try:
        j0 = evaluate([x0])[0]
        # the space-filling start: a Latin hypercube of EXPLORE_SHARE of the candidates, one
        # batch (every worker busy), before Nelder--Mead refines the best point
        m = min(int(EXPLORE_SHARE * (budget // len(seeds))), budget // len(seeds) - 1)
        if m >= 1:
            evaluate(list(qmc.LatinHypercube(d=len(params), seed=DRAWS_SEED).random(m)))
        scale, start = 0.25, state["best_x"]
        while state["sims"] + len(seeds) <= budget and scale > 1e-3:
            try:
                minimize(lambda x: evaluate([x])[0], start, method="Nelder-Mead",
                         bounds=[(0, 1)] * len(params),
                         options={"initial_simplex": _simplex(start, scale), "xatol": 1e-3,
                                  "fatol": 1e-6, "maxfev": 10**6})  # fmt: skip
            except _Budget:
                break
            start, scale = state["best_x"], scale / 2
    finally:
        if owned:
            _close(client)
    init = [float(v) for v in v0]  # the scenario's own values, exactly
    best = (
        init
        if np.array_equal(state["best_x"], x0)
        else [p.from_unit(v) for p, v in zip(params, state["best_x"], strict=True)]
    )
    return {
        "scenario": str(scenario), "controller": ctrl,
        "gains": variant(best, params, data, n),
        "objective": OBJECTIVE, "objective_initial": j0, "objective_final": state["best"],
        "budget": budget, "simulations": state["sims"], "tuning_seeds": seeds,
        "draws_seed": DRAWS_SEED, "horizon": float(t_end), "step": float(step),
        "optimiser": OPTIMISER,
        "parameters": [{"name": p.name, "paths": list(p.paths), "lo": p.lo, "hi": p.hi,
                        "log": p.log, "initial": a, "final": b}
                       for p, a, b in zip(params, init, best, strict=True)],
        "history": history, "wall_time_s": time.perf_counter() - t0,
    }  # fmt: skip


def _simplex(x: np.ndarray, scale: float) -> np.ndarray:
    """Nelder--Mead's start: ``x`` and one step of ``scale`` per axis, inward at a bound."""
    pts = [x.copy()]
    for k in range(len(x)):
        p = x.copy()
        p[k] = x[k] + scale if x[k] + scale <= 1.0 else x[k] - scale
        pts.append(p)
    return np.array(pts)
