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
import time
from collections.abc import Callable, Mapping, Sequence
from typing import Any

import numpy as np

from fodesign.options import integer
from fodesign.tune.draws import (
    BLOWUP_PENALTY,
    DRAWS_SEED,
    EFFORT_WEIGHT,
    EVALUATION_OFFSET,
    EXPLORE_SHARE,
    HORIZON,
    LEADER_SPREAD,
    OBJECTIVE,
    OPTIMISER_SEED,
    STEP,
    case_objective,
    check_seeds,
    draws_campaign,
)
from fodesign.tune.optimiser import (
    MAX_CANDIDATES,
    MIN_CANDIDATES,
    OPTIMISER,
    RTOL,
    WINDOW,
    Optimum,
    StoppingRule,
    budget_rule,
    minimise,
)
from fodesign.tune.parameters import (
    ALIASES,
    TUNABLES,
    Parameter,
    controller_id,
    current_values,
    explicit_defaults,
    set_path,
    variant,
)
from fodesign.tune.provenance import formulation_sha256, json_ready, provenance, scenario_data
from fodesign.tune.result import TunedParameter, TuneProvenance, TuneResult, tune_result

__all__ = [
    "ALIASES", "BLOWUP_PENALTY", "DRAWS_SEED", "EFFORT_WEIGHT", "EVALUATION_OFFSET",
    "EXPLORE_SHARE", "HORIZON", "LEADER_SPREAD", "MAX_CANDIDATES", "MIN_CANDIDATES", "OBJECTIVE",
    "OPTIMISER", "OPTIMISER_SEED", "RTOL", "STEP", "TUNABLES", "WINDOW", "Optimum", "Parameter",
    "StoppingRule", "budget_rule", "case_objective", "controller_id", "current_values",
    "draws_campaign", "explicit_defaults", "formulation_sha256", "json_ready", "minimise",
    "objective_of", "provenance", "scenario_data", "set_path", "tune", "tune_result", "variant",
    "TunedParameter", "TuneProvenance", "TuneResult",
]  # fmt: skip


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
) -> TuneResult:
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
    TuneResult
        What a tune file holds (its :meth:`~TuneResult.as_dict`): ``gains`` ({path: value}),
        the objective's definition, ``objective_initial``, ``objective_final``, ``budget``
        (the maximum), ``rule``, ``simulations``, ``candidates``, ``converged``,
        ``stop_reason``, ``best_so_far`` (per candidate), ``history`` (objective per
        candidate), ``blowups_on_tuning_seeds`` (the seeds where the best candidate blew up),
        ``tuning_seeds``, ``parameters``, ``provenance`` and ``wall_time_s``.
    """
    from fodesign.sweep import close_client, dask_client

    t0 = time.perf_counter()
    ctrl = controller_id(controller)
    seeds = check_seeds(tuning_seeds)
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
    return TuneResult.from_dict({
        "scenario": str(scenario), "controller": ctrl,
        "gains": variant(best, params, data, n),
        "objective": OBJECTIVE, "objective_initial": opt.history[0],
        "objective_final": opt.value, "budget": rule.max_budget, "rule": rule.as_dict(),
        "simulations": opt.simulations, "candidates": opt.candidates,
        "converged": opt.converged, "stop_reason": opt.stop_reason,
        "best_so_far": opt.best_so_far, "blowups_on_tuning_seeds": blown,
        "tuning_seeds": seeds, "draws_seed": DRAWS_SEED, "horizon": float(t_end),
        "step": float(step), "optimiser": OPTIMISER,
        "parameters": [{"name": p.name, "paths": p.paths, "lo": p.lo, "hi": p.hi,
                        "log": p.log, "initial": a, "final": b}
                       for p, a, b in zip(params, init, best, strict=True)],
        "history": opt.history,
        "provenance": provenance(scenario, ctrl, command=command, rule=rule, seeds=seeds,
                                 seed=seed, provisional=provisional),
        "wall_time_s": time.perf_counter() - t0,
    })  # fmt: skip


def objective_of(tuned: TuneResult | Mapping[str, Any], *, engine: str | None = None, client=None,
                 workers: int | None = None, scheduler: str | None = None) -> float:  # fmt: skip
    """A tune file's gains re-evaluated on its tuning seeds: the mean ``J`` (module docstring)
    the tuner recorded as ``objective_final``, recomputed the same way.

    ``engine`` (``"python"``, ``"c"``; default the campaign's ``auto``) picks the time loop.
    The loops agree to rounding, but on the stiff faulted runs rounding grows: the same gains
    give ``J`` differing by ~4e-4 relative between the loops (measured on ``repaired``'s
    type-1 file), far below the tuner's ``rtol`` of 1 %.
    """
    from fodesign.sweep import close_client, dask_client

    res = tune_result(tuned)
    ctrl = controller_id(res.controller)
    _, _, _, camp = _problem(res.scenario, ctrl, res.horizon, res.step)
    if engine is not None:
        camp = dataclasses.replace(camp, engine=engine)
    seeds = check_seeds(list(res.tuning_seeds))
    owned = False
    if client is None:
        client, owned = dask_client(scheduler, workers)
    try:
        return _objectives(camp, [res.variant], seeds, res.horizon, client)[0][0]
    finally:
        if owned:
            close_client(client)
