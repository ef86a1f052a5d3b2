"""The fair comparison: tuned controllers and ablations judged on held-out seeds (issue 13).

Per scenario, on the draws of :func:`fodesign.tune.draws_campaign` (random starts and fault
draws, horizon :data:`fodesign.tune.HORIZON`):

1. **Tune** the proposed controller, PID and type-1 with the same optimiser, objective,
   stopping rule and limits on the *tuning seeds* (:func:`fodesign.tune.tune`; issue 21: 8
   seeds, 3 with ``--quick``); each result is a tune file. ``fodesign report`` evaluates the
   shipped ones (:func:`shipped_files`, their formulation hash checked) unless ``--retune``.
2. **Evaluate** each tuned controller on the *evaluation seeds* (draws from
   :data:`fodesign.tune.EVALUATION_OFFSET`, disjoint from the tuning seeds: asserted).
3. **Ablate** the tuned proposed law on the same seeds (:data:`VARIANTS`): type-1 basis instead
   of IT2 (1)-(3), (10); no fuzzy term (gamma5 = gamma6 = 0, Xi = 0); ideal leader information
   instead of the observers (6)-(7); the adaptive gains frozen at their final values of the
   tuned run on the first tuning seed (gamma3..gamma8 = 0); no sign terms (gamma3 = gamma4 = 0,
   N = M = 0).
4. **Judge** with :mod:`fodesign.compare.stats`: per metric a summary per controller and a
   paired Wilcoxon test of the proposed controller against each tuned baseline (and of each
   ablation against the full law), a blow-up ranked worst; p-values Holm--Bonferroni adjusted
   within each family of tests behind one claim (:func:`family_of`). "outperforms" only where
   the adjusted p < 0.05 in the claimed direction.

:func:`fair_comparison` returns a frozen :class:`~fodesign.compare.result.FairComparison`
(its ``to_json()`` is the ``fair_comparison`` record of metrics.json; the report's "Fair
comparison" section renders it).
"""

from __future__ import annotations

import copy
import dataclasses
import time
from collections.abc import Callable, Sequence
from pathlib import Path

import numpy as np

from fodesign.atomic import write_json
from fodesign.compare.judge import families, family_of, it2_verdict, summaries, test_pair
from fodesign.compare.judge import samples as seed_samples
from fodesign.compare.protocol import (
    COMPARED,
    FULL,
    METRICS,
    QUICK,
    TABLE3_METRICS,
    VARIANTS,
    FairOptions,
    check_protocol,
    compared,
    fair_scenarios,
    seed_sets,
)
from fodesign.compare.result import (
    Ablation,
    ComparisonTest,
    FairComparison,
    It2Verdict,
    LeaderSpeed,
    TableRow,
    TunedArm,
)
from fodesign.compare.stats import HOLM
from fodesign.compare.tune_files import (
    GATE_ASIDE,
    check_tune_files,
    display_path,
    shipped_files,
    shipped_path,
    shipped_solver_sensitivity,
    shipped_stability,
    tune_file_name,
    tuned_from,
    tuned_record,
    write_tune_files,
)
from fodesign.controller_names import PROPOSED
from fodesign.metrics import TRANSIENT
from fodesign.progress import PlannedProgress
from fodesign.tune import (
    OBJECTIVE,
    OPTIMISER,
    TUNABLES,
    draws_campaign,
    explicit_defaults,
    json_ready,
    set_path,
    tune,
)

__all__ = [
    "COMPARED", "FULL", "GATE_ASIDE", "METRICS", "QUICK", "TABLE3_METRICS", "VARIANTS",
    "FairComparison", "FairOptions", "TunedArm", "check_protocol", "check_tune_files",
    "compared", "fair_comparison", "fair_scenarios", "family_of", "it2_verdict", "seed_sets",
    "shipped_files", "shipped_path", "shipped_solver_sensitivity", "shipped_stability",
    "tuned_from", "write_tune_files",
]  # fmt: skip


def _ablation_data(data: dict) -> dict:
    """The base data with the ablation knobs written out at their defaults (the campaign
    engine only sets paths the base writes)."""
    out = copy.deepcopy(data)
    out.setdefault("fuzzy", {}).setdefault("basis", "it2")
    ctrl = out.setdefault("controller", {})
    ctrl.setdefault("leader_info", "observer")
    init = ctrl.setdefault("initial", {})
    for key in ("beta", "mu", "n_hat", "m_hat", "xi"):
        init.setdefault(key, 0.0)
    return out


def _variants(gains: dict, frozen_initial: dict) -> dict[str, dict]:
    """``{variant: {path: value}}``: the tuned gains with each knob of :data:`VARIANTS`."""
    zero = {f"controller.gamma{k}": 0.0 for k in range(3, 9)}
    return {
        "type1_basis": {**gains, "fuzzy.basis": "type1"},
        "no_fuzzy": {**gains, "controller.gamma5": 0.0, "controller.gamma6": 0.0,
                     "controller.initial.xi": 0.0},
        "ideal_leaders": {**gains, "controller.leader_info": "ideal"},
        "frozen_gains": {**gains, **zero, "controller.initial": frozen_initial},
        "no_sign": {**gains, "controller.gamma3": 0.0, "controller.gamma4": 0.0,
                    "controller.initial.n_hat": 0.0, "controller.initial.m_hat": 0.0},
    }  # fmt: skip


def _apply(data: dict, gains: dict) -> dict:
    """``data`` with ``{dotted path: value}`` set (paths as :mod:`fodesign.tune` writes)."""
    out = copy.deepcopy(data)
    for path, value in gains.items():
        set_path(out, path, copy.deepcopy(value))
    return out


def _nominal_run(data: dict, gains: dict, camp, seed: int, horizon: float, step: float):
    """The tuned proposed controller's run on one tuning draw (frozen gains, leader speed)."""
    from fodesign.scenario.load import scenario_from_data
    from fodesign.simulation import simulate
    from fodesign.sweep.draw import apply, case_at

    case = case_at(camp, seed)
    sc = scenario_from_data(apply(_apply(data, gains), case.assignments))
    return simulate(sc, controller=PROPOSED, faults=True, t_end=horizon, step=step)


def _scenario_tune(scenario: str, opts: FairOptions, tuning: list[int],
                   evaluation: list[int], client, loaded: dict, out: Path | None,
                   bar: PlannedProgress, fixed: dict, optimiser_seed: int | None,
                   command: str) -> dict:  # fmt: skip
    """The scenario's campaign data and every controller's tuned gains: ``loaded``, or tuned
    here (each tuning waits for its own simulations; all of them run before any evaluation is
    submitted, so a tuning never queues behind evaluations)."""
    from fodesign.sweep.draw import parsed_base

    base = draws_campaign(scenario, t_end=opts.horizon, step=opts.step)
    raw = copy.deepcopy(parsed_base(base.base_text))
    n = int(raw.get("n_state", len(raw["followers"][0]["initial"])))
    data = _ablation_data(raw)
    for ctrl in compared():
        data = explicit_defaults(data, TUNABLES.get(ctrl)(n), n)
    tuned, results = {}, {}
    name = Path(scenario).stem
    rule = opts.rule()
    for ctrl in compared():
        src = loaded.get((scenario, ctrl))
        if src is None:
            lo, hi = fixed.get((name, ctrl), (rule.min_budget, rule.max_budget))
            done0 = bar.done

            def progress(sims: int, budget: int, best: float, _c=ctrl, _d=done0) -> None:
                bar.done = _d + sims
                bar.line(f"fair comparison: tuning {_c} on {name}: {sims // len(tuning)}/"
                         f"{budget // len(tuning)} candidates (max), best {best:.4g}")  # fmt: skip

            bar.line(f"fair comparison: tuning {ctrl} on {name} ({lo}..{hi} simulations)",
                     force=True)  # fmt: skip
            res = tune(scenario, controller=ctrl, min_budget=lo, max_budget=hi, rtol=opts.rtol,
                       window=opts.window, tuning_seeds=tuning, t_end=opts.horizon,
                       step=opts.step, optimiser_seed=optimiser_seed, client=client,
                       progress=progress, command=command)  # fmt: skip
            bar.done = done0 + hi  # the plan counted the maximum
            record = tuned_record(res, "tuned", tune_file_name(scenario, ctrl))
            if out is not None:
                write_json(out / record.file, json_ready(record.to_json()))
        else:
            res = src["content"]
            record = tuned_record(res, src["source"], src["file"])
        if set(res.tuning_seeds) & set(evaluation):
            raise AssertionError(f"{ctrl}: tuned on an evaluation seed")
        tuned[ctrl], results[ctrl] = record, res
    return {"name": name, "data": data, "tuned": tuned, "results": results}


def _scenario_submit(scenario: str, prep: dict, opts: FairOptions, tuning: list[int],
                     evaluation: list[int], client) -> dict:  # fmt: skip
    """Submit the held-out evaluation of every controller and the ablations without waiting
    (:func:`fodesign.sweep.runner.submit_variants`; :func:`_scenario_collect` waits): the
    workers run one arm while this prepares the next (its campaign, the ablations' nominal
    run), and compile one arm's loop while the other worker compiles another's."""
    from fodesign.simulation import adaptive_final
    from fodesign.sweep.runner import submit_variants

    name, data, tuned, results = prep["name"], prep["data"], prep["tuned"], prep["results"]
    pending = {}
    for ctrl in compared():
        camp = draws_campaign(scenario, controller=ctrl, t_end=opts.horizon, step=opts.step,
                              data=data)  # fmt: skip
        pending[ctrl] = submit_variants(camp, [results[ctrl].variant], cases=evaluation,
                                        client=client)  # fmt: skip
    gains = results[PROPOSED].variant
    camp = draws_campaign(scenario, controller=PROPOSED, t_end=opts.horizon, step=opts.step,
                          data=data)  # fmt: skip
    nominal = _nominal_run(data, gains, camp, tuning[0], opts.horizon, opts.step)
    frozen = adaptive_final(nominal) if nominal.blowup is None else {}
    variants = _variants(gains, frozen)
    pending["ablations"] = submit_variants(camp, list(variants.values()), cases=evaluation,
                                           client=client)  # fmt: skip
    return {"name": name, "tuned": tuned, "pending": pending, "variants": variants,
            "nominal": nominal}  # fmt: skip


def _scenario_collect(sub: dict, opts: FairOptions, evaluation: list[int],
                      bar: PlannedProgress) -> dict:  # fmt: skip
    """Wait for what :func:`_scenario_submit` submitted: the rows of every arm."""
    from fodesign.metrics import leader_speed

    name, pending, variants, nominal = sub["name"], sub["pending"], sub["variants"], sub["nominal"]
    rows = {}
    for ctrl in compared():
        bar.line(f"fair comparison: evaluating {ctrl} on {len(evaluation)} held-out seeds of "
                 f"{name}", force=True)  # fmt: skip
        df = pending[ctrl].result(progress=bar.cases(f"fair comparison: evaluating {ctrl} on "
                                                     f"{name}"))  # fmt: skip
        bar.done = bar.base + len(evaluation)
        rows[ctrl] = df.to_dict("records")
    bar.line(f"fair comparison: {len(variants)} ablations on {len(evaluation)} held-out seeds "
             f"of {name}", force=True)  # fmt: skip
    df = pending["ablations"].result(progress=bar.cases(f"fair comparison: ablations on {name}"))
    bar.done = bar.base + len(variants) * len(evaluation)
    abl = {"full": rows[PROPOSED]}
    for k, variant in enumerate(variants):
        abl[variant] = df[df["variant"] == k].to_dict("records")
    speed = (leader_speed(nominal.t, nominal.leaders, (min(TRANSIENT, opts.horizon / 2),
                                                        opts.horizon)))  # fmt: skip
    return {"tuned": sub["tuned"], "rows": rows, "ablations": abl, "leader_speed": speed}


def fair_comparison(
    scenarios: Sequence[str],
    *,
    options: FairOptions = QUICK,
    out: str | Path | None = None,
    tuned_files: dict | None = None,
    shipped: bool = False,
    fixed_budgets: dict | None = None,
    optimiser_seed: int | None = None,
    stability: dict | None = None,
    solver_sensitivity: dict | None = None,
    command: str | None = None,
    client=None,
    workers: int | None = None,
    scheduler: str | None = None,
    say: Callable[[str], object] = lambda s: None,
) -> FairComparison:
    """Tune, evaluate on held-out seeds and ablate, on each scenario (module docstring).

    Parameters
    ----------
    scenarios : sequence of str
        Built-in scenario names or scenario files.
    options : FairOptions
        :data:`QUICK` or :data:`FULL` (or your own).
    out : path, optional
        Folder for the tune files (``<scenario>-<controller>.json``), cited by the report.
    tuned_files : dict, optional
        ``{(scenario, controller id): tune file}`` to evaluate instead of tuning (checked by
        :func:`check_tune_files`: a formulation hash that does not match is an error).
    shipped : bool
        ``tuned_files`` are the shipped ones (:func:`shipped_files`): ``source: "shipped"``.
    fixed_budgets : dict, optional
        ``{(scenario stem, controller id): (min_budget, max_budget)}`` overriding the options'
        limits for that tuning (``benchmarks/fair_stability.py``: twice the converged budget).
    optimiser_seed : int, optional
        Seed of the tuner's Latin hypercube (:data:`fodesign.tune.OPTIMISER_SEED`).
    stability : dict, optional
        What ``benchmarks/fair_stability.py`` found, recorded as ``stability``.
    solver_sensitivity : dict, optional
        What ``benchmarks/bench_fair.py --ship`` found (:func:`shipped_solver_sensitivity`),
        recorded as ``solver_sensitivity``.
    command : str, optional
        The command recorded in the provenance of the tune files made here.
    client, workers, scheduler
        The Dask cluster, as for :func:`fodesign.sweep.run`.
    say : callable
        Progress lines (simulations done of the planned upper bound, ETA).

    Returns
    -------
    FairComparison
        Frozen; :meth:`~fodesign.compare.result.FairComparison.to_json` is the
        ``fair_comparison`` record of metrics.json.
    """
    from fodesign.sweep import close_client as _close
    from fodesign.sweep import dask_client as _client

    t0 = time.perf_counter()
    tuning, evaluation = seed_sets(options)
    out = None if out is None else Path(out)
    field = None if shipped else "--tuned"
    contents = check_tune_files(tuned_files or {}, options, field)
    loaded = {key: {"content": contents[key], "source": "shipped" if shipped else "tuned",
                    "file": display_path(path)}
              for key, path in (tuned_files or {}).items()}  # fmt: skip
    fixed = dict(fixed_budgets or {})
    rule = options.rule()
    planned = 0
    for sc in scenarios:
        for ctrl in compared():
            if (sc, ctrl) not in loaded:
                planned += fixed.get((Path(sc).stem, ctrl), (0, rule.max_budget))[1]
        planned += (len(compared()) + len(VARIANTS) - 1) * len(evaluation)
    bar = PlannedProgress(planned, say)
    owned = False
    if client is None:
        client, owned = _client(scheduler, workers)
    subs: dict = {}
    try:
        # every tuning first, then every scenario's arms submitted before the first is awaited
        prep = {sc: _scenario_tune(sc, options, tuning, evaluation, client, loaded, out, bar,
                                   fixed, optimiser_seed, command or
                                   "fodesign.compare.fair.fair_comparison")
                for sc in scenarios}  # fmt: skip
        for sc in scenarios:
            subs[sc] = _scenario_submit(sc, prep[sc], options, tuning, evaluation, client)
        parts = {sc: _scenario_collect(subs[sc], options, evaluation, bar) for sc in scenarios}
    finally:
        for sub in subs.values():  # an error or Ctrl-C: nothing left running on the cluster
            for p in sub["pending"].values():
                p.cancel()
        if owned:
            _close(client)
    source = "shipped" if shipped else ("tuned files" if tuned_files else "tuned")
    fc = _assemble(scenarios, parts, options, evaluation, source, stability,
                   time.perf_counter() - t0)  # fmt: skip
    return dataclasses.replace(fc, solver_sensitivity=solver_sensitivity)


def _assemble(scenarios: Sequence[str], parts: dict, options: FairOptions,
              evaluation: list[int], source: str, stability: dict | None,
              wall_time_s: float) -> FairComparison:  # fmt: skip
    """The comparison from every scenario's rows (:func:`_scenario_collect`): summaries, paired
    tests Holm-adjusted within their families, ablations, IT2 verdicts."""
    from fodesign.simulation import CONTROLLERS

    table, tests, ablations, samples, blowups, it2 = [], [], [], {}, {}, {}
    for sc, part in parts.items():
        name = Path(sc).stem
        samples[name], blowups[name] = {}, {}
        for ctrl, rows in part["rows"].items():
            table += [TableRow(name, ctrl, CONTROLLERS.display(ctrl), m, s)
                      for m, s in summaries(rows, METRICS).items()]  # fmt: skip
            samples[name][ctrl] = {m: seed_samples(rows, m) for m in METRICS}
            blowups[name][ctrl] = float(np.mean([r["status"] != "ok" for r in rows]))
        first, *others = part["rows"]
        tests += [{"scenario": name, "controller": first, "against": other,
                   **test_pair(part["rows"][first], part["rows"][other], m)}
                  for other in others for m in METRICS]  # fmt: skip
        full = part["ablations"]["full"]
        entries, abl_tests = [], []
        for variant, rows in part["ablations"].items():
            entry = {"variant": variant, "metrics": summaries(rows, METRICS), "tests": []}
            if variant != "full":
                entry["tests"] = [{"scenario": name, "controller": "full", "against": variant,
                                   **test_pair(full, rows, m)} for m in METRICS]  # fmt: skip
                abl_tests += entry["tests"]
                samples[name][variant] = {m: seed_samples(rows, m) for m in METRICS}
                blowups[name][variant] = float(np.mean([r["status"] != "ok" for r in rows]))
            entries.append(entry)
        # the judge adjusts test records in place (Holm within each family); typed after
        for t in abl_tests:
            t["family"] = family_of(t)
        families(abl_tests, 0.05)
        it2[name] = It2Verdict(**it2_verdict(abl_tests))
        ablations += [Ablation(name, e["variant"], VARIANTS[e["variant"]], e["metrics"],
                               tuple(ComparisonTest.from_json(t) for t in e["tests"]))
                      for e in entries]  # fmt: skip
    for t in tests:
        t["family"] = family_of(t)
    families(tests, 0.05)
    used = sorted({s for p in parts.values() for arm in p["tuned"].values()
                   for s in arm.result.tuning_seeds})  # fmt: skip
    if set(used) & set(evaluation):
        raise AssertionError("tuning and evaluation seeds overlap")
    stems = {sc: Path(sc).stem for sc in scenarios}
    return FairComparison(
        scenarios=tuple(stems.values()), horizon=options.horizon, step=options.step,
        rule=options.rule(), quick=options == QUICK, objective=OBJECTIVE, optimiser=OPTIMISER,
        tuning_seeds=tuple(used), evaluation_seeds=tuple(evaluation), source=source,
        metrics=tuple(METRICS), alpha=0.05, multiplicity=HOLM,
        tuned={stems[sc]: dict(p["tuned"]) for sc, p in parts.items()}, table=tuple(table),
        tests=tuple(ComparisonTest.from_json(t) for t in tests), ablations=tuple(ablations),
        it2_verdict=it2,
        leader_speed={stems[sc]: LeaderSpeed.from_json(p["leader_speed"])
                      for sc, p in parts.items()},
        samples=samples, blowups=blowups, stability=stability, wall_time_s=wall_time_s,
    )  # fmt: skip
