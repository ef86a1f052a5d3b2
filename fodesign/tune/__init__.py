"""Tuning a controller's free parameters on *tuning seeds*, through the campaign engine.

The fair comparison (issues 13, 21) gives every controller the same optimiser, objective,
stopping rule and limits:

- **Draws.** :func:`draws_campaign` builds one campaign on a scenario: random follower starts
  (uniform on the box of the scenario's starts, widened by 1), leader starts (normal, standard
  deviation :data:`LEADER_SPREAD`), and per follower (each where the scenario's first fault
  writes that key: a campaign varies no default) a fault onset in [0.3 T, 0.5 T], a clearance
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
- **Optimiser** (:func:`minimise`), in the unit cube of the parameters (log scale where
  stated): the scenario's own values, a Latin hypercube of :data:`EXPLORE_SHARE` of the minimum
  budget's candidates run as one parallel batch (a start that blows up, as the paper's PID gains
  do, still finds the stable region), then bounded Nelder--Mead (``scipy.optimize.minimize``)
  from the best point, restarted with a halved simplex. Budgets are numbers of simulations
  (candidates times tuning seeds), the initial point included.
- **Stopping rule** (:class:`StoppingRule`, issue 21): the same for every controller. Once
  ``min_budget`` simulations are spent, stop when the best-so-far objective improved by less
  than ``rtol`` (default 1 %) over the last ``window`` (default 30 %) of the candidates
  (``converged``); else stop at ``max_budget`` (not converged). A tune file records both, the
  best-so-far curve and the reason it stopped, and its :func:`provenance` (command, budget,
  seeds, optimiser, versions and :func:`formulation_sha256` of what it was tuned on).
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
    "EFFORT_WEIGHT", "EVALUATION_OFFSET", "TUNABLES", "Optimum", "Parameter", "StoppingRule",
    "budget_rule", "case_objective", "draws_campaign", "explicit_defaults",
    "formulation_sha256", "json_ready", "minimise", "objective_of", "provenance", "tune",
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
#: Seed of the optimiser's Latin hypercube (a second seed measures the verdicts' stability).
OPTIMISER_SEED = DRAWS_SEED
#: Share of the minimum budget's candidates spent on the Latin-hypercube start.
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
    "the scenario's values, then a Latin hypercube (scipy.stats.qmc, 40 % of the minimum "
    "budget's candidates, one parallel batch), then scipy.optimize.minimize(method="
    "'Nelder-Mead') with bounds from the best point, restarted with a halved simplex, until the "
    "stopping rule (best-so-far improved by < rtol over the last window of the candidates, "
    "after min_budget) or max_budget simulations; all in the unit cube of the parameters (log "
    "scale where marked)"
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
        draws = {
            "start": {"uniform": [0.3 * t_end, 0.5 * t_end]},
            "end": {"uniform": [0.65 * t_end, 0.85 * t_end]},
            "effectiveness": {"uniform": [0.3, 1.0]},
            "bias": {"choice": [0.2, "cos(2.5*t)"]},
        }
        # only what every first fault writes: a campaign varies no key its base leaves to the
        # default (a fault without ``end`` never clears, and keeps doing so in the draws)
        firsts = [f["faults"][0] for f in base["followers"]]
        vary.update({f"followers.*.faults.0.{k}": v for k, v in draws.items()
                     if all(isinstance(w, dict) and k in w for w in firsts)})  # fmt: skip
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


# ----------------------------------------------------------------------------- stopping rule
@dataclass(frozen=True)
class StoppingRule:
    """When the tuner stops (issue 21): the same rule and limits for every controller.

    After every batch of candidates, once at least ``min_budget`` simulations are spent, the
    tuner stops *converged* when the best-so-far objective ``b`` improved by less than ``rtol``
    (relative) over the last ``window`` fraction of the candidates:
    ``b[c - 1 - k] - b[c - 1] < rtol |b[c - 1 - k]|`` with ``k = ceil(window c)`` of ``c``
    candidates, and ``k`` at least one Nelder--Mead simplex (``d + 1`` candidates in ``d``
    parameters: a simplex that has not moved yet is no evidence of convergence -- measured: on
    a 3-parameter quadratic the bare rule stopped at 10 candidates, 68 % above the optimum). A
    best-so-far at or above ``ceiling`` (a blow-up score) never counts as converged. It stops
    *unconverged* when the next candidate would exceed ``max_budget``. Budgets are simulations
    (candidates times tuning seeds).
    """

    min_budget: int
    max_budget: int
    rtol: float = 0.01
    window: float = 0.3
    ceiling: float = math.inf

    def __post_init__(self) -> None:
        if not (isinstance(self.rtol, int | float) and math.isfinite(self.rtol)
                and self.rtol > 0):  # fmt: skip
            raise ScenarioError("--rtol", f"expected a number > 0, got {echo(self.rtol)}")
        if not (isinstance(self.window, int | float) and 0 < self.window < 1):
            raise ScenarioError("--window", f"expected a fraction in (0, 1), got "
                                            f"{echo(self.window)}")  # fmt: skip
        integer(self.min_budget, "--min-budget", lo=1)
        integer(self.max_budget, "--max-budget", lo=1)
        if self.min_budget > self.max_budget:
            msg = f"expected at most --max-budget ({self.max_budget}), got {self.min_budget}"
            raise ScenarioError("--min-budget", msg)

    def satisfied(self, best_so_far: Sequence[float], *, min_window: int = 1) -> bool:
        """Whether the curve's last ``window`` fraction (at least ``min_window`` candidates)
        improved by less than ``rtol``."""
        c = len(best_so_far)
        k = max(1, int(min_window), math.ceil(self.window * c))
        if c <= k:
            return False
        old, new = float(best_so_far[c - 1 - k]), float(best_so_far[-1])
        if not math.isfinite(new) or new >= self.ceiling:
            return False
        return old - new < self.rtol * abs(old)

    def as_dict(self) -> dict:
        """The rule as recorded in a tune file."""
        return {"min_budget": self.min_budget, "max_budget": self.max_budget, "rtol": self.rtol,
                "window": self.window}  # fmt: skip


#: Defaults of the rule (issue 21): 1 % over the last 30 % of the candidates.
RTOL, WINDOW = 0.01, 0.3
#: Default limits in candidates (times the tuning seeds: the budgets in simulations).
MIN_CANDIDATES, MAX_CANDIDATES = 30, 150


def budget_rule(*, budget: int | None = None, min_budget: int | None = None,
                max_budget: int | None = None, n_seeds: int, rtol: float = RTOL,
                window: float = WINDOW) -> StoppingRule:  # fmt: skip
    """The stopping rule from the options (``budget`` = a fixed budget: ``min = max = budget``).

    Without limits, :data:`MIN_CANDIDATES` and :data:`MAX_CANDIDATES` candidates; one limit
    alone clips the other's default to it. Every budget must fit one candidate (``n_seeds``).
    """
    if budget is not None:
        if min_budget is not None or max_budget is not None:
            raise ScenarioError("--budget", "expected either --budget (a fixed budget) or "
                                            "--min-budget/--max-budget, got both")  # fmt: skip
        min_budget = max_budget = integer(budget, "--budget", lo=n_seeds)
    for name, v in (("--min-budget", min_budget), ("--max-budget", max_budget)):
        if v is not None:
            integer(v, name, lo=n_seeds)
    if min_budget is None:
        min_budget = MIN_CANDIDATES * n_seeds
        min_budget = min_budget if max_budget is None else min(min_budget, max_budget)
    if max_budget is None:
        max_budget = max(MAX_CANDIDATES * n_seeds, min_budget)
    return StoppingRule(int(min_budget), int(max_budget), rtol=rtol, window=window,
                        ceiling=BLOWUP_PENALTY)  # fmt: skip


@dataclass(frozen=True)
class Optimum:
    """What :func:`minimise` found: the best point and how the search went."""

    x: np.ndarray
    value: float
    history: tuple[float, ...]
    best_so_far: tuple[float, ...]
    simulations: int
    converged: bool
    stop_reason: str

    @property
    def candidates(self) -> int:
        """Distinct points evaluated."""
        return len(self.history)


class _Stop(Exception):
    """The rule or the budget ends the search (ends the current Nelder--Mead run)."""


def minimise(
    evaluate: Callable[[list[np.ndarray]], list[float]],
    x0: np.ndarray,
    *,
    rule: StoppingRule,
    per_candidate: int = 1,
    seed: int | None = None,
    on_batch: Callable[[int, float], object] | None = None,
) -> Optimum:
    """Minimise over the unit cube: ``x0``, a Latin hypercube, Nelder--Mead with restarts.

    Parameters
    ----------
    evaluate : callable
        ``evaluate(points) -> values``: a batch of new points of ``[0, 1]^d`` (evaluated
        together, e.g. in parallel), each worth ``per_candidate`` simulations.
    x0 : array
        The start (the scenario's own values), evaluated first.
    rule : StoppingRule
        When to stop (the same for every controller).
    per_candidate : int
        Simulations per candidate (the tuning seeds).
    seed : int, optional
        Seed of the Latin hypercube (default :data:`OPTIMISER_SEED`).
    on_batch : callable, optional
        ``on_batch(simulations, best)`` after each batch.

    Returns
    -------
    Optimum
        The best point, its value, every candidate's value, the best-so-far curve, and why
        the search stopped: ``"converged"``, ``"max_budget"`` or ``"simplex collapsed"``.
    """
    from scipy.optimize import minimize
    from scipy.stats import qmc

    cache: dict[tuple, float] = {}
    history: list[float] = []
    curve: list[float] = []
    x0 = np.clip(np.asarray(x0, dtype=float), 0.0, 1.0)
    st = {"sims": 0, "best": math.inf, "x": x0, "reason": None}
    per = int(per_candidate)
    d = x0.size

    def batch(xs: Sequence[np.ndarray]) -> list[float]:
        xs = [np.clip(np.asarray(x, dtype=float), 0.0, 1.0) for x in xs]
        keys = [tuple(np.round(x, 12)) for x in xs]
        new, seen = [], set()
        for i, key in enumerate(keys):
            if key not in cache and key not in seen:
                new.append(i)
                seen.add(key)
        room = (rule.max_budget - st["sims"]) // per
        if len(new) > room:  # evaluate what fits, then stop
            new = new[:room]
            st["reason"] = "max_budget"
        if new:
            vals = evaluate([xs[i] for i in new])
            st["sims"] += len(new) * per
            for i, j in zip(new, vals, strict=True):
                cache[keys[i]] = float(j)
                history.append(float(j))
                if j < st["best"]:
                    st["best"], st["x"] = float(j), xs[i]
                curve.append(st["best"])
            if on_batch is not None:
                on_batch(st["sims"], st["best"])
        if (
            st["reason"] is None
            and st["sims"] >= rule.min_budget
            and rule.satisfied(curve, min_window=d + 1)
        ):
            st["reason"] = "converged"
        if st["reason"] is not None:
            raise _Stop
        return [cache[key] for key in keys]

    try:
        batch([x0])
        # the space-filling start: a Latin hypercube of EXPLORE_SHARE of the minimum budget's
        # candidates, one batch (every worker busy), before Nelder--Mead refines the best point
        m = max(1, int(EXPLORE_SHARE * (rule.min_budget // per)))
        batch(list(qmc.LatinHypercube(d=d, seed=OPTIMISER_SEED if seed is None
                                      else seed).random(m)))  # fmt: skip
        scale = 0.25
        while scale > 1e-3:
            start = st["x"]
            minimize(lambda x: batch([x])[0], start, method="Nelder-Mead",
                     bounds=[(0, 1)] * d,
                     options={"initial_simplex": _simplex(start, scale), "xatol": 1e-3,
                              "fatol": 1e-6, "maxfev": 10**6})  # fmt: skip
            scale /= 2
        st["reason"] = "simplex collapsed"
    except _Stop:
        pass
    return Optimum(
        x=st["x"], value=st["best"], history=tuple(history), best_so_far=tuple(curve),
        simulations=st["sims"], converged=st["reason"] == "converged"
        or (st["reason"] == "simplex collapsed" and rule.satisfied(curve, min_window=d + 1)),
        stop_reason=st["reason"],
    )  # fmt: skip


# ----------------------------------------------------------------------------- formulation
def scenario_data(scenario: str) -> dict:
    """The scenario's data as the tuner reads it (the parsed base of its draws campaign)."""
    from fodesign.sweep.draw import parsed_base

    return copy.deepcopy(parsed_base(draws_campaign(scenario).base_text))


def _delete(data: dict, path: str) -> None:
    parts = path.split(".")
    trail, node = [], data
    for seg in parts[:-1]:
        if not isinstance(node, dict) or seg not in node:
            return
        trail.append((node, seg))
        node = node[seg]
    if isinstance(node, dict):
        node.pop(parts[-1], None)
    for parent, seg in reversed(trail):  # prune what the deletion emptied
        if parent[seg] == {}:
            del parent[seg]


def formulation_sha256(scenario: str, controller: str) -> str:
    """SHA-256 of what a tune file was tuned on: the scenario's data with the controller's
    tuned paths (:data:`TUNABLES`) removed, and the controller id.

    Retuning changes only the removed values, so a tuned file keeps its hash; any other edit
    of the scenario (plant, graph, faults, another controller's settings) or another
    controller changes it. Canonical JSON (sorted keys) of ``{"scenario", "controller"}``.
    """
    import hashlib
    import json

    ctrl = controller_id(controller)
    data = scenario_data(scenario)
    n = int(data.get("n_state", len(data["followers"][0]["initial"])))
    for p in TUNABLES.get(ctrl)(n):
        for path in p.paths:
            _delete(data, path)
    text = json.dumps({"scenario": data, "controller": ctrl}, sort_keys=True,
                      separators=(",", ":"), default=str)  # fmt: skip
    return hashlib.sha256(text.encode("utf-8")).hexdigest()


def provenance(scenario: str, controller: str, *, command: str | None, rule: StoppingRule,
               seeds: Sequence[int], seed: int, provisional: bool = False) -> dict:  # fmt: skip
    """Where a tune file comes from: command, budget, seeds, optimiser, versions, hash."""
    import datetime as _dt

    from fodesign.versions import package_versions

    v = package_versions(("fodesign", "casadi", "numpy", "scipy"))
    return {
        "command": command or f"fodesign.tune.tune({scenario!r}, controller={controller!r})",
        "budget": rule.as_dict(), "tuning_seeds": list(seeds), "optimiser": OPTIMISER,
        "optimiser_seed": int(seed), "versions": v,
        "formulation_sha256": formulation_sha256(scenario, controller),
        "provisional": bool(provisional),
        "created": _dt.datetime.now(_dt.UTC).isoformat(timespec="seconds"),
    }  # fmt: skip


# ----------------------------------------------------------------------------- the tuner
def _problem(scenario: str, ctrl: str, t_end: float, step: float):
    """``(params, data, n, campaign)`` of a tuning: the draws with every tuned path written."""
    probe = draws_campaign(scenario, controller=ctrl, t_end=t_end, step=step)
    from fodesign.sweep.draw import parsed_base

    raw = copy.deepcopy(parsed_base(probe.base_text))
    n = int(raw.get("n_state", len(raw["followers"][0]["initial"])))
    params = TUNABLES.get(ctrl)(n)
    data = explicit_defaults(raw, params, n)
    camp = draws_campaign(scenario, controller=ctrl, t_end=t_end, step=step, data=data)
    return params, data, n, camp


def _objectives(camp, variants: list[dict], seeds: list[int], t_end: float,
                client) -> list[tuple[float, list[str]]]:  # fmt: skip
    """``(mean J, status per seed)`` of each variant on the tuning seeds."""
    from fodesign.sweep.runner import run_variants

    rows = run_variants(camp, variants, cases=seeds, client=client).to_dict("records")
    out = []
    for k in range(len(variants)):
        mine = sorted((r for r in rows if r["variant"] == k), key=lambda r: r["case"])
        out.append((float(np.mean([case_objective(r, t_end) for r in mine])),
                    [str(r["status"]) for r in mine]))  # fmt: skip
    return out


def tune(
    scenario: str,
    *,
    controller: str,
    budget: int | None = None,
    min_budget: int | None = None,
    max_budget: int | None = None,
    rtol: float = RTOL,
    window: float = WINDOW,
    tuning_seeds: int | Sequence[int] = 2,
    t_end: float = HORIZON,
    step: float = STEP,
    optimiser_seed: int | None = None,
    command: str | None = None,
    provisional: bool = False,
    client=None,
    workers: int | None = None,
    scheduler: str | None = None,
    progress: Callable[[int, int, float], object] | None = None,
) -> dict:
    """Tune ``controller`` on ``scenario`` over the tuning seeds until the rule stops it.

    Parameters
    ----------
    scenario : str
        A built-in scenario name or a scenario file.
    controller : str
        ``"pid"``, ``"type1"``, ``"symbolic"`` (or ``"proposed"``).
    budget : int, optional
        A fixed budget (``min_budget = max_budget = budget``), the pre-issue-21 interface.
    min_budget, max_budget : int, optional
        Limits of the stopping rule in simulations (:func:`budget_rule` for the defaults).
    rtol, window : float
        The rule (:class:`StoppingRule`): stop when the best-so-far objective improved by less
        than ``rtol`` over the last ``window`` fraction of the candidates.
    tuning_seeds : int or sequence of int
        Draw indices of :func:`draws_campaign` below :data:`EVALUATION_OFFSET` (an int ``k``:
        ``0 .. k-1``).
    t_end, step : float
        Horizon and step of each run.
    optimiser_seed : int, optional
        Seed of the Latin hypercube (default :data:`OPTIMISER_SEED`).
    command, provisional
        Recorded in ``provenance``.
    client, workers, scheduler
        The Dask cluster, as for :func:`fodesign.sweep.run`.
    progress : callable, optional
        ``progress(simulations_done, max_budget, best_objective)`` after each batch.

    Returns
    -------
    dict
        The tune file's content: ``gains`` ({path: value}), ``objective`` (its definition),
        ``objective_initial``, ``objective_final``, ``budget`` (the maximum), ``rule``,
        ``simulations``, ``candidates``, ``converged``, ``stop_reason``, ``best_so_far`` (per
        candidate), ``history`` (objective per candidate), ``blowups_on_tuning_seeds`` (the
        seeds where the best candidate blew up), ``tuning_seeds``, ``controller``,
        ``scenario``, ``optimiser``, ``parameters``, ``provenance`` and ``wall_time_s``.
    """
    from fodesign.sweep import close_client, dask_client

    t0 = time.perf_counter()
    ctrl = controller_id(controller)
    seeds = _check_seeds(tuning_seeds)
    rule = budget_rule(budget=budget, min_budget=min_budget, max_budget=max_budget,
                       n_seeds=len(seeds), rtol=rtol, window=window)  # fmt: skip
    seed = OPTIMISER_SEED
    if optimiser_seed is not None:
        seed = integer(optimiser_seed, "--optimiser-seed", lo=0)
    params, data, n, camp = _problem(scenario, ctrl, t_end, step)
    v0 = current_values(data, params)
    x0 = np.array([p.to_unit(v) for p, v in zip(params, v0, strict=True)])
    key0 = tuple(np.round(np.clip(x0, 0.0, 1.0), 12))
    statuses: dict[tuple, list[str]] = {}

    def values(x: np.ndarray) -> list[float]:
        # the start is the scenario's own values exactly (not a round trip through the cube)
        if tuple(np.round(x, 12)) == key0:
            return [float(v) for v in v0]
        return [p.from_unit(v) for p, v in zip(params, x, strict=True)]

    owned = False
    if client is None:
        client, owned = dask_client(scheduler, workers)

    def evaluate(xs: list[np.ndarray]) -> list[float]:
        res = _objectives(camp, [variant(values(x), params, data, n) for x in xs], seeds, t_end,
                          client)  # fmt: skip
        for x, (_, st) in zip(xs, res, strict=True):
            statuses[tuple(np.round(x, 12))] = st
        return [j for j, _ in res]

    def on_batch(sims: int, best: float) -> None:
        if progress is not None:
            progress(sims, rule.max_budget, best)

    try:
        opt = minimise(evaluate, x0, rule=rule, per_candidate=len(seeds), seed=seed,
                       on_batch=on_batch)  # fmt: skip
    finally:
        if owned:
            close_client(client)
    init = [float(v) for v in v0]
    best = values(opt.x)
    blown = [s for s, st in zip(seeds, statuses[tuple(np.round(opt.x, 12))], strict=True)
             if st != "ok"]  # fmt: skip
    return {
        "scenario": str(scenario), "controller": ctrl,
        "gains": variant(best, params, data, n),
        "objective": OBJECTIVE, "objective_initial": opt.history[0],
        "objective_final": opt.value, "budget": rule.max_budget, "rule": rule.as_dict(),
        "simulations": opt.simulations, "candidates": opt.candidates,
        "converged": opt.converged, "stop_reason": opt.stop_reason,
        "best_so_far": list(opt.best_so_far), "blowups_on_tuning_seeds": blown,
        "tuning_seeds": seeds, "draws_seed": DRAWS_SEED, "horizon": float(t_end),
        "step": float(step), "optimiser": OPTIMISER,
        "parameters": [{"name": p.name, "paths": list(p.paths), "lo": p.lo, "hi": p.hi,
                        "log": p.log, "initial": a, "final": b}
                       for p, a, b in zip(params, init, best, strict=True)],
        "history": list(opt.history),
        "provenance": provenance(scenario, ctrl, command=command, rule=rule, seeds=seeds,
                                 seed=seed, provisional=provisional),
        "wall_time_s": time.perf_counter() - t0,
    }  # fmt: skip


def objective_of(tuned: dict, *, engine: str | None = None, client=None,
                 workers: int | None = None, scheduler: str | None = None) -> float:  # fmt: skip
    """A tune file's gains re-evaluated on its tuning seeds: the mean ``J`` (module docstring)
    the tuner recorded as ``objective_final``, recomputed the same way.

    ``engine`` (``"python"``, ``"c"``; default the campaign's ``auto``) picks the time loop.
    The loops agree to rounding, but on the stiff faulted runs rounding grows: the same gains
    give ``J`` differing by ~4e-4 relative between the loops (measured on ``repaired``'s
    type-1 file), far below the tuner's ``rtol`` of 1 %.
    """
    from fodesign.sweep import close_client, dask_client

    ctrl = controller_id(tuned["controller"])
    t_end = float(tuned.get("horizon", HORIZON))
    _, _, _, camp = _problem(tuned["scenario"], ctrl, t_end, float(tuned.get("step", STEP)))
    if engine is not None:
        camp = dataclasses.replace(camp, engine=engine)
    seeds = _check_seeds(list(tuned["tuning_seeds"]))
    owned = False
    if client is None:
        client, owned = dask_client(scheduler, workers)
    try:
        return _objectives(camp, [tuned["gains"]], seeds, t_end, client)[0][0]
    finally:
        if owned:
            close_client(client)


def _simplex(x: np.ndarray, scale: float) -> np.ndarray:
    """Nelder--Mead's start: ``x`` and one step of ``scale`` per axis, inward at a bound."""
    pts = [x.copy()]
    for k in range(len(x)):
        p = x.copy()
        p[k] = x[k] + scale if x[k] + scale <= 1.0 else x[k] - scale
        pts.append(p)
    return np.array(pts)
