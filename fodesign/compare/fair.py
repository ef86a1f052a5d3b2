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
from fodesign.compare.stats import HOLM, holm, paired_test, summary, verdict
from fodesign.metrics import TRANSIENT
from fodesign.options import integer
from fodesign.tune import (
    EVALUATION_OFFSET,
    HORIZON,
    OBJECTIVE,
    OPTIMISER,
    RTOL,
    STEP,
    TUNABLES,
    WINDOW,
    StoppingRule,
    budget_rule,
    draws_campaign,
    explicit_defaults,
    formulation_sha256,
    json_ready,
    set_path,
    tune,
)

__all__ = [
    "COMPARED", "METRICS", "QUICK", "FULL", "TABLE3_METRICS", "VARIANTS", "FairOptions",
    "fair_comparison", "shipped_files", "tuning_converged",
]  # fmt: skip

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
#: Table 3's four columns: the metrics ``outperforms_baselines`` claims (ITAE and effort are in
#: the tables, but the paper does not claim them); with both baselines, one family of tests.
TABLE3_METRICS = ("rmse_after_transient", "settling_time", "overshoot_percent", "rejection_onset")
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
    """A fair comparison's protocol: seed counts, the tuner's stopping rule and limits
    (simulations per tuned controller; ``budget`` = a fixed budget), horizon and step."""

    tuning_seeds: int
    evaluation_seeds: int
    min_budget: int | None = None
    max_budget: int | None = None
    budget: int | None = None
    rtol: float = RTOL
    window: float = WINDOW
    horizon: float = HORIZON
    step: float = STEP

    def rule(self) -> StoppingRule:
        """The stopping rule every controller is tuned with (:func:`fodesign.tune.budget_rule`)."""
        return budget_rule(budget=self.budget, min_budget=self.min_budget,
                           max_budget=self.max_budget, n_seeds=self.tuning_seeds,
                           rtol=self.rtol, window=self.window)  # fmt: skip


#: ``fodesign report --quick``: >= 3 tuning seeds, >= 10 evaluation seeds, 10..30 candidates.
QUICK = FairOptions(tuning_seeds=3, evaluation_seeds=10, min_budget=3 * 10, max_budget=3 * 30)
#: The full report: >= 8 tuning seeds, >= 30 evaluation seeds, 30..150 candidates.
FULL = FairOptions(tuning_seeds=8, evaluation_seeds=30)


def check_protocol(quick: FairOptions = QUICK, full: FairOptions = FULL) -> None:
    """The issue-21 seed counts: >= 8 tuning seeds in the full comparison and >= 3 with
    ``--quick``, >= 30 and >= 10 held-out seeds (disjointness: :func:`seed_sets`)."""
    if full.tuning_seeds < 8 or quick.tuning_seeds < 3:
        raise AssertionError(f"tuning seeds: expected >= 8 (full) and >= 3 (quick), got "
                             f"{full.tuning_seeds} and {quick.tuning_seeds}")  # fmt: skip
    if full.evaluation_seeds < 30 or quick.evaluation_seeds < 10:
        raise AssertionError(f"evaluation seeds: expected >= 30 (full) and >= 10 (quick), got "
                             f"{full.evaluation_seeds} and {quick.evaluation_seeds}")  # fmt: skip


check_protocol()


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


#: Package folder of the shipped tune files (``<scenario>-<controller>.json``, issue 21).
SHIPPED = "tuned"
#: How to make the shipped files again (their provenance records the exact command).
REGENERATE = "python benchmarks/make_tuned.py"


def shipped_path(scenario: str, controller: str):
    """The shipped tune file of ``scenario`` and ``controller`` (a package resource)."""
    from importlib import resources

    return resources.files("fodesign").joinpath(SHIPPED, f"{Path(scenario).stem}-{controller}.json")


def shipped_files(scenarios: Sequence[str]) -> dict:
    """``{(scenario, controller): path}`` of the shipped tune files (``fodesign/tuned/``); a
    missing one is an error naming ``--retune`` (tune afresh instead)."""
    from fodesign.errors import ScenarioError

    found = {}
    for sc in scenarios:
        for ctrl in compared():
            path = shipped_path(sc, ctrl)
            if not path.is_file():
                raise ScenarioError("--retune", f"expected a shipped tune file fodesign/{SHIPPED}/"
                                    f"{path.name} for {sc}, got none: run with --retune "
                                    f"(or make it: {REGENERATE})")  # fmt: skip
            found[(sc, ctrl)] = str(path)
    return found


#: How a verdict-stability record (``benchmarks/fair_stability.py``) labels
#: ``outperforms_baselines`` read from its tests alone, the convergence gate lifted (a fixed 2B
#: is never "converged" by the stopping rule).
GATE_ASIDE = "tests only, convergence gate aside"


def shipped_stability() -> dict | None:
    """The shipped record of ``benchmarks/fair_stability.py`` (``tuned/stability.json``)."""
    import json
    from importlib import resources

    f = resources.files("fodesign").joinpath(SHIPPED, "stability.json")
    return json.loads(f.read_text(encoding="utf-8")) if f.is_file() else None


def display_path(path: str | Path) -> str:
    """A tune file's path as the report cites it (``fodesign/tuned/...`` for a shipped one)."""
    p = Path(path)
    return f"fodesign/{SHIPPED}/{p.name}" if p.parent.name == SHIPPED and (
        p.parent.parent.name == "fodesign") else str(path)  # fmt: skip


def check_tune_files(files: dict, opts: FairOptions, field: str | None = None) -> dict:
    """Every file of ``{(scenario, controller): path}`` read once and checked before any
    simulation: :func:`fodesign.tune.files.check_tune_file` (size, strict JSON, schema, slot,
    seeds disjoint from ``opts``' evaluation seeds, gains), then the protocol (horizon, step)
    and the formulation hash. Returns ``{(scenario, controller): content}``. An error names
    ``field`` (``--tuned``) or, for a shipped file, the file itself."""
    from fodesign.errors import ScenarioError, echo
    from fodesign.tune import scenario_data
    from fodesign.tune.files import check_tune_file

    _, evaluation = seed_sets(opts)
    n_state: dict[str, int] = {}
    out = {}
    for (sc, ctrl), path in files.items():
        name = field or display_path(path)
        if sc not in n_state:
            data = scenario_data(sc)
            n_state[sc] = int(data.get("n_state", len(data["followers"][0]["initial"])))
        res = check_tune_file(str(path), name, scenario=sc, controller=ctrl,
                              evaluation=evaluation, n_state=n_state[sc])  # fmt: skip
        for key, want in (("horizon", opts.horizon), ("step", opts.step)):
            if res.get(key, want) != want:
                raise ScenarioError(name, f"expected a file tuned with {key} {want:g}, got "
                                          f"{res[key]!r} in {echo(str(path))}")  # fmt: skip
        want = formulation_sha256(sc, ctrl)
        got = (res.get("provenance") or {}).get("formulation_sha256")
        if got != want:
            raise ScenarioError(name, f"expected formulation_sha256 {want[:12]}... of {sc} + "
                                f"{ctrl} in {display_path(path)}, got "
                                f"{(got or 'none')[:12]}...: the scenario or the law "
                                f"changed since it was tuned; run with --retune or "
                                f"{REGENERATE}")  # fmt: skip
        out[(sc, ctrl)] = res
    return out


def tuning_converged(t: dict) -> bool:
    """A tune result counts as converged when it says so and is not provisional."""
    return t.get("converged") is True and not (t.get("provenance") or {}).get("provisional")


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


class _Progress:
    """Progress through the whole comparison: simulations done of the planned upper bound
    (every tuning at its max budget, every evaluation), with an ETA from the rate so far."""

    def __init__(self, planned: int, say: Callable[[str], object], every: float = 10.0) -> None:
        self.planned, self.done, self.say, self.every = max(int(planned), 1), 0, say, every
        self.base = 0
        self.t0 = time.perf_counter()
        self.last = -math.inf

    def eta(self) -> str:
        el = time.perf_counter() - self.t0
        if self.done == 0:
            return "ETA —"
        left = el / self.done * max(self.planned - self.done, 0)
        return f"ETA <= {left / 60:.1f} min" if left >= 60 else f"ETA <= {left:.0f} s"

    def line(self, head: str, *, force: bool = False) -> None:
        now = time.perf_counter()
        if force or now - self.last >= self.every:
            self.last = now
            self.say(f"{head}; {self.done}/{self.planned} simulations, {self.eta()}")

    def add(self, n: int) -> None:
        self.done += int(n)

    def cases(self, head: str) -> Callable[[int, int, dict], None]:
        """A campaign progress callback (``done, total, counts``) feeding this bar."""
        self.base = self.done

        def report(done: int, total: int, counts: dict) -> None:
            self.done = self.base + int(done)
            self.line(f"{head}: {done}/{total} cases")

        return report


def _tuned_record(res: dict, source: str) -> dict:
    """A tune result with the issue-21 keys (an older file: unknown, so not converged)."""
    out = dict(res)
    out["source"] = source
    out.setdefault("converged", False)
    out.setdefault("stop_reason", "unknown (the file predates the stopping rule)")
    out.setdefault("simulations", None)
    out.setdefault("candidates", len(res.get("history") or []) or None)
    out.setdefault("best_so_far", [])
    prov = dict(out.get("provenance") or {})
    prov.setdefault("command", None)
    prov.setdefault("formulation_sha256", None)
    prov.setdefault("versions", {})
    out["provenance"] = prov
    return out


def _scenario_part(scenario: str, opts: FairOptions, tuning: list[int], evaluation: list[int],
                   client, loaded: dict, out: Path | None, bar: _Progress,
                   fixed: dict, optimiser_seed: int | None, command: str) -> dict:  # fmt: skip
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
            res = _tuned_record(res, "tuned") | {"file": tune_file_name(scenario, ctrl)}
            if out is not None:
                write_json(out / res["file"], json_ready(res))
        else:
            res = _tuned_record(src["content"], src["source"]) | {"file": src["file"]}
        if set(res["tuning_seeds"]) & set(evaluation):
            raise AssertionError(f"{ctrl}: tuned on an evaluation seed")
        tuned[ctrl] = res
        camp = draws_campaign(scenario, controller=ctrl, t_end=opts.horizon, step=opts.step,
                              data=data)  # fmt: skip
        bar.line(f"fair comparison: evaluating {ctrl} on {len(evaluation)} held-out seeds of "
                 f"{name}", force=True)  # fmt: skip
        df = run_variants(
            camp,
            [res["gains"]],
            cases=evaluation,
            client=client,
            progress=bar.cases(f"fair comparison: evaluating {ctrl} on {name}"),
        )
        bar.done = bar.base + len(evaluation)
        rows[ctrl] = df.to_dict("records")
    gains = tuned["symbolic"]["gains"]
    camp = draws_campaign(scenario, controller="symbolic", t_end=opts.horizon, step=opts.step,
                          data=data)  # fmt: skip
    nominal = _nominal_run(data, gains, camp, tuning[0], opts.horizon, opts.step)
    frozen = adaptive_final(nominal) if nominal.blowup is None else {}
    variants = _variants(gains, frozen)
    bar.line(f"fair comparison: {len(variants)} ablations on {len(evaluation)} held-out seeds "
             f"of {name}", force=True)  # fmt: skip
    df = run_variants(
        camp,
        list(variants.values()),
        cases=evaluation,
        client=client,
        progress=bar.cases(f"fair comparison: ablations on {name}"),
    )
    bar.done = bar.base + len(variants) * len(evaluation)
    abl = {"full": rows["symbolic"]}
    for k, name in enumerate(variants):
        abl[name] = df[df["variant"] == k].to_dict("records")
    speed = (leader_speed(nominal.t, nominal.leaders, (min(TRANSIENT, opts.horizon / 2),
                                                        opts.horizon)))  # fmt: skip
    return {"tuned": tuned, "rows": rows, "ablations": abl, "leader_speed": speed}


def _families(tests: list[dict], alpha: float) -> None:
    """Holm--Bonferroni within each ``family`` (in place): ``p_holm`` beside ``p_value``, the
    raw verdict kept as ``verdict_raw`` and ``verdict`` read from ``p_holm`` (issue 21)."""
    groups: dict[str, list[dict]] = {}
    for t in tests:
        groups.setdefault(t["family"], []).append(t)
    for members in groups.values():
        for t, adj in zip(members, holm([t.get("p_value") for t in members]), strict=True):
            t["p_holm"] = adj
            t["verdict_raw"] = t.get("verdict")
            t["verdict"] = "undefined" if adj is None else verdict(adj, t.get("effect"),
                                                                    alpha=alpha)  # fmt: skip


def family_of(test: dict) -> str:
    """The family of tests a test belongs to (one claim each): ``outperforms_baselines:<sc>``
    (Table 3's four metrics x the baselines), ``secondary:<sc>`` (the other metrics against the
    baselines, no claim), ``ablation:<sc>:<variant>`` (every metric of one ablation)."""
    sc, against = test["scenario"], test["against"]
    if test.get("controller") == "full":
        return f"ablation:{sc}:{against}"
    return f"{'outperforms_baselines' if test['metric'] in TABLE3_METRICS else 'secondary'}:{sc}"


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
    command: str | None = None,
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
    command : str, optional
        The command recorded in the provenance of the tune files made here.
    client, workers, scheduler
        The Dask cluster, as for :func:`fodesign.sweep.run`.
    say : callable
        Progress lines (simulations done of the planned upper bound, ETA).

    Returns
    -------
    dict
        The ``fair_comparison`` dict (JSON-ready).
    """
    from fodesign.simulation import CONTROLLERS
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
    bar = _Progress(planned, say)
    owned = False
    if client is None:
        client, owned = _client(scheduler, workers)
    try:
        parts = {sc: _scenario_part(sc, options, tuning, evaluation, client, loaded, out, bar,
                                    fixed, optimiser_seed, command or "fodesign.compare.fair."
                                    "fair_comparison") for sc in scenarios}  # fmt: skip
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
        for t in abl_tests:
            t["family"] = family_of(t)
        _families(abl_tests, 0.05)
        part["it2"] = it2_verdict(abl_tests)
    for t in tests:
        t["family"] = family_of(t)
    _families(tests, 0.05)
    used = sorted({s for p in parts.values() for t in p["tuned"].values()
                   for s in t["tuning_seeds"]})  # fmt: skip
    if set(used) & set(evaluation):
        raise AssertionError("tuning and evaluation seeds overlap")
    return json_ready({
        "scenarios": [Path(s).stem for s in scenarios], "horizon": options.horizon,
        "step": options.step, "budget": rule.max_budget, "rule": rule.as_dict(),
        "quick": options == QUICK, "objective": OBJECTIVE, "optimiser": OPTIMISER,
        "tuning_seeds": used, "evaluation_seeds": evaluation,
        "source": "shipped" if shipped else ("tuned files" if tuned_files else "tuned"),
        "metrics": list(METRICS), "alpha": 0.05, "multiplicity": HOLM,
        "tuned": {Path(s).stem: p["tuned"] for s, p in parts.items()},
        "table": table, "tests": tests, "ablations": ablations,
        "it2_verdict": {Path(s).stem: p["it2"] for s, p in parts.items()},
        "leader_speed": {Path(s).stem: p["leader_speed"] for s, p in parts.items()},
        "samples": samples, "blowups": blowups, "stability": stability,
        "wall_time_s": time.perf_counter() - t0,
    })  # fmt: skip
