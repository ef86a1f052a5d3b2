"""The fair comparison: tuned controllers and ablations judged on held-out seeds (issue 13).

Per scenario, on the draws of :func:`fodesign.tune.draws_campaign` (random starts and fault
draws, horizon :data:`fodesign.tune.HORIZON`):

1. **Tune** the proposed controller, PID and type-1 with the same optimiser, objective and
   budget on the *tuning seeds* (:func:`fodesign.tune.tune`); each result is a tune file.
2. **Evaluate** each tuned controller on the *evaluation seeds* (draws from
   :data:`fodesign.tune.EVALUATION_OFFSET`, disjoint from the tuning seeds: asserted).
3. **Ablate** the tuned proposed law on the same seeds (:data:`VARIANTS`): type-1 basis instead
   of IT2 (1)-(3), (10); no fuzzy term (gamma5 = gamma6 = 0, Xi = 0); ideal leader information
   instead of the observers (6)-(7); the adaptive gains frozen at their final values of the
   tuned run on the first tuning seed (gamma3..gamma8 = 0); no sign terms (gamma3 = gamma4 = 0,
   N = M = 0).
4. **Judge** with :mod:`fodesign.compare.stats`: per metric a summary per controller and a
   paired Wilcoxon test of the proposed controller against each tuned baseline (and of each
   ablation against the full law), a blow-up ranked worst. "outperforms" only where p < 0.05 in
   the claimed direction.

:func:`fair_comparison` returns the JSON-ready ``fair_comparison`` dict of metrics.json
(``notes`` of the lead: /work/notes_lead/fair_contract.md describes its shape; the report's
"Fair comparison" section renders it).
"""

from __future__ import annotations

import copy
import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from fodesign.atomic import write_json
from fodesign.compare.stats import paired_test, summary
from fodesign.metrics import TRANSIENT
from fodesign.options import integer
from fodesign.tune import (
    EVALUATION_OFFSET,
    HORIZON,
    OBJECTIVE,
    OPTIMISER,
    STEP,
    TUNABLES,
    draws_campaign,
    explicit_defaults,
    json_ready,
    set_path,
    tune,
)

__all__ = ["COMPARED", "METRICS", "QUICK", "FULL", "VARIANTS", "FairOptions", "fair_comparison"]

#: Controllers compared (registry ids); the first is the method under test.
COMPARED = ("symbolic", "pid", "type1")


def compared() -> tuple[str, ...]:
    """The proposed controller first, then every other tunable controller
    (:data:`fodesign.tune.TUNABLES`, read now: a baseline registered later takes part)."""
    return ("symbolic", *(c for c in TUNABLES.names() if c != "symbolic"))


#: Metrics compared, all lower-is-better: Table 3's RMSE (after the transient, so the random
#: start does not dominate), settling time, overshoot and rejection time, plus the tuning
#: objective's ITAE and the control effort.
METRICS = ("rmse_after_transient", "itae", "settling_time", "overshoot_percent",
           "rejection_onset", "control_effort")  # fmt: skip
#: The ablation variants of the proposed law: name -> description.
VARIANTS = {
    "full": "the tuned proposed law (IT2 basis, observers, adaptive gains, sign terms)",
    "type1_basis": "type-1 basis of the principal membership functions instead of IT2",
    "no_fuzzy": "no fuzzy term: gamma5 = gamma6 = 0 and Xi = 0",
    "ideal_leaders": "ideal leader information r_i = sum_k xi_ik v_k instead of observers",
    "frozen_gains": "adaptive gains frozen at their final tuned values (gamma3..gamma8 = 0)",
    "no_sign": "no sign terms: gamma3 = gamma4 = 0 and N = M = 0",
}
#: Ablation verdict on the IT2 basis reads these metrics.
PRIMARY = ("rmse_after_transient", "itae")
#: Smallest difference (share of the median) the IT2 verdict calls measurable.
MIN_RELATIVE = 0.01


@dataclass(frozen=True)
class FairOptions:
    """Budgets of a fair comparison: simulations per tuned controller, seed counts, horizon."""

    budget: int
    tuning_seeds: int
    evaluation_seeds: int
    horizon: float = HORIZON
    step: float = STEP


#: ``fodesign report --quick``: >= 10 evaluation seeds.
QUICK = FairOptions(budget=16, tuning_seeds=2, evaluation_seeds=10)
#: The full report: >= 30 evaluation seeds.
FULL = FairOptions(budget=48, tuning_seeds=3, evaluation_seeds=30)


def seed_sets(opts: FairOptions) -> tuple[list[int], list[int]]:
    """``(tuning, evaluation)`` draw indices; disjoint by construction, and asserted."""
    tuning = list(range(integer(opts.tuning_seeds, "tuning_seeds", lo=1,
                                hi=EVALUATION_OFFSET)))  # fmt: skip
    evaluation = list(range(EVALUATION_OFFSET, EVALUATION_OFFSET
                            + integer(opts.evaluation_seeds, "evaluation_seeds", lo=2,
                                      hi=EVALUATION_OFFSET)))  # fmt: skip
    if set(tuning) & set(evaluation):  # the protocol's one invariant: never tune on a verdict
        raise AssertionError("tuning and evaluation seeds overlap")
    return tuning, evaluation


def fair_scenarios(scenario: str) -> list[str]:
    """The scenarios of a report's fair comparison: its file's ``report.fair``, else the
    scenario itself and its companions."""
    from fodesign.scenario import load_scenario

    spec = load_scenario(scenario).report
    return list(spec.fair) if spec.fair is not None else [scenario, *spec.companions]


def tuned_from(folder: str | Path, scenarios: Sequence[str]) -> dict:
    """``{(scenario, controller): file}`` of the tune files a report wrote (``tuned/``), to
    evaluate them again without tuning; a missing file is an error naming ``--tuned``."""
    from fodesign.errors import ScenarioError

    base = Path(folder)
    found = {}
    for sc in scenarios:
        for ctrl in compared():
            path = base / Path(tune_file_name(sc, ctrl)).name
            if not path.is_file():
                path = base / tune_file_name(sc, ctrl)
            if not path.is_file():
                msg = f"expected a folder with {path.name} (a report's tuned/), got {str(folder)!r}"
                raise ScenarioError("--tuned", msg)
            found[(sc, ctrl)] = str(path)
    return found


def tune_file_name(scenario: str, controller: str) -> str:
    """``tuned/<scenario>-<controller>.json``: where a report keeps its tune files."""
    return f"tuned/{Path(scenario).stem}-{controller}.json"


def write_tune_files(fc: dict, folder: str | Path) -> list[Path]:
    """Write the tune files of a ``fair_comparison`` dict under ``folder`` (their ``file``)."""
    written = []
    for per in fc["tuned"].values():
        for res in per.values():
            if not str(res.get("file", "")).startswith("tuned/"):
                continue  # a reused file stays where it is
            path = Path(folder) / res["file"]
            write_json(path, json_ready({k: v for k, v in res.items() if k != "file"}))
            written.append(path)
    return written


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
    return simulate(sc, controller="symbolic", faults=True, t_end=horizon, step=step)


def _per_seed(rows, metric: str) -> tuple[list, list]:
    """``(values, blowup)`` in evaluation-seed order; an error row is a bug, not a result.

    A metric that is undefined because the run never entered the band (the overshoot of an
    error that never settles) is ``+inf``: worse than any value, like the settling time.
    """
    vals, blow = [], []
    for r in rows:
        if r["status"] == "error":
            raise RuntimeError(f"evaluation case {r['case']} failed: {r['message']}")
        b = r["status"] != "ok"
        v = r.get(metric)
        if not b and (v is None or math.isnan(float(v))) and _never_settled(r):
            v = math.inf
        vals.append(None if b or v is None or math.isnan(float(v)) else float(v))
        blow.append(b)
    return vals, blow


def _samples(rows, metric: str) -> list:
    """Per-seed values for the figures: null = blow-up, ``"inf"`` = never in the band."""
    return ["inf" if v is not None and math.isinf(v) else v for v in _per_seed(rows, metric)[0]]


def _never_settled(row: dict) -> bool:
    s = row.get("settling_time")
    return s is not None and math.isinf(float(s))


def _test(a_rows, b_rows, metric: str) -> dict:
    """Paired test of a against b on ``metric``, pairs where a value is undefined dropped."""
    a, ba = _per_seed(a_rows, metric)
    b, bb = _per_seed(b_rows, metric)
    keep = [i for i in range(len(a)) if (a[i] is not None or ba[i])
            and (b[i] is not None or bb[i])]  # fmt: skip
    if len(keep) < 2:
        return {"metric": metric, "p_value": None, "effect": None, "verdict": "undefined",
                "n": len(keep)}  # fmt: skip
    res = paired_test([a[i] for i in keep], [b[i] for i in keep],
                      blowup_a=[ba[i] for i in keep], blowup_b=[bb[i] for i in keep])  # fmt: skip
    ref = [b[i] for i in keep if b[i] is not None and math.isfinite(b[i])]
    hl, med = res.get("median_difference"), float(np.median(ref)) if ref else None
    rel = hl / abs(med) if hl is not None and med not in (None, 0.0) else None
    return {"metric": metric, **res, "relative_difference": rel}


def _summaries(rows, metrics) -> dict:
    out = {}
    for m in metrics:
        vals, blow = _per_seed(rows, m)
        defined = [v is not None or b for v, b in zip(vals, blow, strict=True)]
        out[m] = summary(
            [v for v, d in zip(vals, defined, strict=True) if d],
            blowup=[b for b, d in zip(blow, defined, strict=True) if d],
        )
    return out


def _material(t: dict) -> bool:
    """A significant difference that is also at least :data:`MIN_RELATIVE` of the median."""
    r = t.get("relative_difference")
    return r is not None and abs(r) >= MIN_RELATIVE


def it2_verdict(tests: list[dict]) -> dict:
    """Does the IT2 basis measurably help? From the full law's tests against the type-1 basis
    and no-fuzzy variants on :data:`PRIMARY` metrics: "measurably" means significant (p < 0.05)
    *and* a Hodges--Lehmann difference of at least :data:`MIN_RELATIVE` of the variant's median
    (a consistent 1e-5 difference is significant on 10 seeds but helps nobody)."""
    rel = [t for t in tests if t["against"] in ("type1_basis", "no_fuzzy")
           and t["metric"] in PRIMARY]  # fmt: skip
    better = [t for t in rel if t["verdict"] == "outperforms" and _material(t)]
    worse = [t for t in rel if t["verdict"] == "worse" and _material(t)]

    def size(t: dict) -> str:
        r = t.get("relative_difference")
        return "" if r is None else f", difference {100 * r:+.2g} % of the variant's median"

    detail = "; ".join(f"{t['metric']} vs {t['against']}: p = {t['p_value']:.3g}, effect "
                       f"{t['effect']:+.2f}{size(t)} ({t['verdict']})"
                       for t in rel if t.get("p_value") is not None)  # fmt: skip
    if worse:
        verdict = "the IT2 term measurably hurts"
    elif any(t["against"] == "type1_basis" for t in better):
        verdict = "the IT2 basis measurably helps"
    elif better:
        verdict = "a fuzzy term helps, but IT2 is not measurably better than type-1"
    else:
        verdict = "no measurable benefit of the IT2 term"
    return {"verdict": verdict, "detail": detail}


def _read_tune_file(path: str | Path, opts: FairOptions) -> dict:
    """A tune file to evaluate again; one of another protocol (horizon, step) is refused."""
    import json

    from fodesign.errors import ScenarioError, echo

    try:
        res = json.loads(Path(path).read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise ScenarioError("--tuned", f"expected a tune file (JSON), got {echo(str(path))} "
                                       f"({type(exc).__name__})") from None  # fmt: skip
    if not isinstance(res, dict) or not {"gains", "tuning_seeds"} <= set(res):
        raise ScenarioError("--tuned", f"expected a tune file with gains and tuning_seeds, got "
                                       f"{echo(str(path))}")  # fmt: skip
    for key, want in (("horizon", opts.horizon), ("step", opts.step)):
        if res.get(key, want) != want:
            raise ScenarioError("--tuned", f"expected a file tuned with {key} {want:g}, got "
                                           f"{res[key]!r} in {echo(str(path))}")  # fmt: skip
    return res


def _scenario_part(scenario: str, opts: FairOptions, tuning: list[int], evaluation: list[int],
                   client, tuned_files: dict, out: Path | None,
                   say: Callable[[str], object]) -> dict:  # fmt: skip
    from fodesign.metrics import leader_speed
    from fodesign.simulation import adaptive_final
    from fodesign.sweep.draw import parsed_base
    from fodesign.sweep.runner import run_variants

    base = draws_campaign(scenario, t_end=opts.horizon, step=opts.step)
    raw = copy.deepcopy(parsed_base(base.base_text))
    n = int(raw.get("n_state", len(raw["followers"][0]["initial"])))
    data = _ablation_data(raw)
    for ctrl in compared():
        data = explicit_defaults(data, TUNABLES.get(ctrl)(n), n)
    tuned, rows = {}, {}
    for ctrl in compared():
        src = tuned_files.get((scenario, ctrl))
        if src is None:
            say(f"fair comparison: tuning {ctrl} on {scenario} ({opts.budget} simulations)")
            res = tune(scenario, controller=ctrl, budget=opts.budget, tuning_seeds=tuning,
                       t_end=opts.horizon, step=opts.step, client=client)  # fmt: skip
            res["file"] = tune_file_name(scenario, ctrl)
            if out is not None:
                write_json(out / res["file"], json_ready(res))
        else:
            res = _read_tune_file(src, opts) | {"file": str(src)}
        if set(res["tuning_seeds"]) & set(evaluation):
            raise AssertionError(f"{ctrl}: tuned on an evaluation seed")
        tuned[ctrl] = res
        camp = draws_campaign(scenario, controller=ctrl, t_end=opts.horizon, step=opts.step,
                              data=data)  # fmt: skip
        say(f"fair comparison: evaluating {ctrl} on {len(evaluation)} held-out seeds")
        df = run_variants(camp, [res["gains"]], cases=evaluation, client=client)
        rows[ctrl] = df.to_dict("records")
    gains = tuned["symbolic"]["gains"]
    camp = draws_campaign(scenario, controller="symbolic", t_end=opts.horizon, step=opts.step,
                          data=data)  # fmt: skip
    nominal = _nominal_run(data, gains, camp, tuning[0], opts.horizon, opts.step)
    frozen = adaptive_final(nominal) if nominal.blowup is None else {}
    variants = _variants(gains, frozen)
    say(f"fair comparison: {len(variants)} ablations on {len(evaluation)} held-out seeds")
    df = run_variants(camp, list(variants.values()), cases=evaluation, client=client)
    abl = {"full": rows["symbolic"]}
    for k, name in enumerate(variants):
        abl[name] = df[df["variant"] == k].to_dict("records")
    speed = (leader_speed(nominal.t, nominal.leaders, (min(TRANSIENT, opts.horizon / 2),
                                                        opts.horizon)))  # fmt: skip
    return {"tuned": tuned, "rows": rows, "ablations": abl, "leader_speed": speed}


def fair_comparison(
    scenarios: Sequence[str],
    *,
    options: FairOptions = QUICK,
    out: str | Path | None = None,
    tuned_files: dict | None = None,
    client=None,
    workers: int | None = None,
    scheduler: str | None = None,
    say: Callable[[str], object] = lambda s: None,
) -> dict:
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
        ``{(scenario, controller id): tune file}`` to reuse instead of tuning.
    client, workers, scheduler
        The Dask cluster, as for :func:`fodesign.sweep.run`.
    say : callable
        Progress lines.

    Returns
    -------
    dict
        The ``fair_comparison`` dict (JSON-ready).
    """
    from fodesign.simulation import CONTROLLERS
    from fodesign.sweep.runner import _client, _close

    t0 = time.perf_counter()
    tuning, evaluation = seed_sets(options)
    out = None if out is None else Path(out)
    owned = False
    if client is None:
        client, owned = _client(scheduler, workers)
    try:
        parts = {sc: _scenario_part(sc, options, tuning, evaluation, client, tuned_files or {},
                                    out, say) for sc in scenarios}  # fmt: skip
    finally:
        if owned:
            _close(client)
    table, tests, ablations, samples, blowups = [], [], [], {}, {}
    for sc, part in parts.items():
        name = Path(sc).stem
        samples[name], blowups[name] = {}, {}
        for ctrl, rows in part["rows"].items():
            for m, s in _summaries(rows, METRICS).items():
                table.append(
                    {
                        "scenario": name,
                        "controller": ctrl,
                        "display": CONTROLLERS.display(ctrl),
                        "metric": m,
                        **s,
                    }
                )
            samples[name][ctrl] = {m: _samples(rows, m) for m in METRICS}
            blowups[name][ctrl] = float(np.mean([r["status"] != "ok" for r in rows]))
        first, *others = part["rows"]
        for other in others:
            for m in METRICS:
                tests.append(
                    {
                        "scenario": name,
                        "controller": first,
                        "against": other,
                        **_test(part["rows"][first], part["rows"][other], m),
                    }
                )
        full = part["ablations"]["full"]
        abl_tests = []
        for variant, rows in part["ablations"].items():
            entry = {"scenario": name, "variant": variant, "description": VARIANTS[variant],
                     "metrics": _summaries(rows, METRICS), "tests": []}  # fmt: skip
            if variant != "full":
                entry["tests"] = [{"scenario": name, "controller": "full", "against": variant,
                                   **_test(full, rows, m)} for m in METRICS]  # fmt: skip
                abl_tests += entry["tests"]
                samples[name][variant] = {m: _samples(rows, m) for m in METRICS}
                blowups[name][variant] = float(np.mean([r["status"] != "ok" for r in rows]))
            ablations.append(entry)
        part["it2"] = it2_verdict(abl_tests)
    return json_ready({
        "scenarios": [Path(s).stem for s in scenarios], "horizon": options.horizon,
        "step": options.step, "budget": options.budget, "quick": options == QUICK,
        "objective": OBJECTIVE, "optimiser": OPTIMISER, "tuning_seeds": tuning,
        "evaluation_seeds": evaluation,
        "metrics": list(METRICS), "alpha": 0.05,
        "tuned": {Path(s).stem: p["tuned"] for s, p in parts.items()},
        "table": table, "tests": tests, "ablations": ablations,
        "it2_verdict": {Path(s).stem: p["it2"] for s, p in parts.items()},
        "leader_speed": {Path(s).stem: p["leader_speed"] for s, p in parts.items()},
        "samples": samples, "blowups": blowups, "wall_time_s": time.perf_counter() - t0,
    })  # fmt: skip
