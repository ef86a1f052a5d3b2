"""Assemble a verification report: run everything, measure the claims, render, write.

:func:`build_report` computes (nothing is written) in stages -- certificates, simulations,
the leaders' chaos test, timing, claims, figures -- and returns a :class:`Report`;
:func:`write_report` renders it (one document model, :mod:`fodesign.report.sections`, two thin
renderers) into ``report.html``, ``report.md``, ``metrics.json`` and ``figures/*.png|svg``.
Which scenarios are reported together comes from the scenario's data (:mod:`fodesign.report.
relations`): the built-in ``paper`` names ``repaired`` as its companion (the faithful one blows
up at t ~ 0.33 s), so every scenario-dependent claim is measured on both.
"""

from __future__ import annotations

import datetime as _dt
import os
import platform
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

from fodesign.check import CheckResult
from fodesign.compare.result import FairComparison
from fodesign.controller_names import PROPOSED
from fodesign.document import Figure
from fodesign.errors import ScenarioError, echo
from fodesign.options import positive_options
from fodesign.report.claims import Claim
from fodesign.report.jsonify import chaos_json, clean
from fodesign.report.tables import ComparisonRow, MetricDefinition
from fodesign.report.timing import QUICK_HORIZON, QUICK_SIZES, SIZES, RuntimeScaling, UpdateTiming
from fodesign.scenario.model import Scenario

SCHEMA_ID = "fodesign.metrics/1"
#: Horizon of the simulations in --quick mode (s), and the other quick settings.
#: The runtime sweep: ``sweep_t_end`` None is :func:`fodesign.report.timing.scaling_horizon`'s
#: default (what fits ``SCALING_BUDGET`` s), unless ``--scaling-horizon`` is given.
QUICK = {"t_end": 1.0, "sizes": QUICK_SIZES, "sweep_t_end": QUICK_HORIZON, "sweep_repeats": 1,
         "sweep_engine": "python", "chaos_t_end": 5.0, "chaos_step": 2e-3,
         "calls": 500}  # fmt: skip
FULL = {"sizes": SIZES, "sweep_t_end": None, "sweep_repeats": 2, "sweep_engine": "c",
        "chaos_t_end": 50.0, "integer_t_end": 30.0, "chaos_step": 1e-3, "calls": 5000}  # fmt: skip
#: Why a companion scenario is measured beside the subject (metrics.json, the report's text).
COMPANION_REASON = ("declared by the subject's report.companions: every simulation and "
                    "scenario-dependent claim is also measured on it")  # fmt: skip

#: A figure of the report and the section it belongs to (a scenario name, "leaders", ...).
FigureItem = tuple[str, Figure]


@dataclass(frozen=True, eq=False)
class Report:
    """Everything the sections need, typed; ``metrics`` is the content of ``metrics.json``."""

    metrics: dict
    subject: Scenario
    companions: tuple[Scenario, ...]
    checks: dict[str, CheckResult]
    claims: tuple[Claim, ...]
    runs: tuple  # fodesign.report.run.RunResult, in plan order
    summaries: dict
    facts: dict
    equations: dict
    changes: dict  # scenario name -> {"derived_from": name, "rows": change_table(...)}
    comparison: dict[str, list[ComparisonRow]]
    definitions: list[MetricDefinition]
    chaos: dict  # scenario name -> {"fractional": DivergenceResult, "integer": ... | None}
    per_update: UpdateTiming
    scaling: RuntimeScaling
    step_time: dict
    figures: tuple[FigureItem, ...]
    quick: bool
    reproducibility: dict = field(default_factory=dict)  # command, versions, machine, times
    fair_comparison: FairComparison | None = None  # issue 13, held out (sections/fair.py)

    @property
    def scenarios(self) -> tuple[Scenario, ...]:
        return (self.subject, *self.companions)


def resolve_scenarios(name: str) -> tuple[Scenario, tuple[Scenario, ...]]:
    """The report's scenario and its companions (declared in its data, see relations)."""
    from fodesign.report.relations import relations
    from fodesign.scenario import load_scenario

    subject = load_scenario(name)
    rel = relations(subject)
    companions: dict[str, Scenario] = {}
    for k, ref in enumerate(rel.companions):  # one level: their own companions are not followed
        try:
            sc = load_scenario(ref)
        except ScenarioError as exc:  # named as the user wrote it, not "scenario"
            inner = "" if exc.field == "scenario" else f"{exc.field}: "
            raise ScenarioError(f"report.companions[{k}]", f"{echo(ref)}: {inner}{exc.message}"
                                ) from None  # fmt: skip
        if sc.name != subject.name:  # results are keyed by scenario name
            companions.setdefault(sc.name, sc)
    return subject, tuple(companions.values())


def validate_options(*, t_end: float | None, scaling_horizon: float | None = None) -> None:
    """Reject bad options before anything runs (ScenarioError names the option)."""
    positive_options(("--t-end", t_end), ("--scaling-horizon", scaling_horizon))


class _Stage:
    """Stage messages on stderr: ``[report   12.3 s] message``."""

    def __init__(self, stream=None, enabled: bool = True) -> None:
        self.stream = sys.stderr if stream is None else stream
        self.t0 = time.perf_counter()
        self.enabled = enabled

    def __call__(self, msg: str) -> None:
        if self.enabled:
            self.stream.write(f"[report {time.perf_counter() - self.t0:7.1f} s] {msg}\n")
            self.stream.flush()

    @property
    def elapsed(self) -> float:
        return time.perf_counter() - self.t0


def _machine() -> dict:
    return {"platform": platform.platform(), "machine": platform.machine(),
            "processor": platform.processor() or None, "cpu_count": os.cpu_count(),
            "python": platform.python_version()}  # fmt: skip


# ----------------------------------------------------------------------------- stages
def _certificates(scenarios, stage) -> tuple[dict, dict, dict, dict]:
    """run_check, model summary, facts and equations of every scenario."""
    from fodesign.check import run_check
    from fodesign.report.tables import scenario_facts
    from fodesign.symbolic import latex_equations, model_summary

    checks, summaries, facts, equations = {}, {}, {}, {}
    for sc in scenarios:
        stage(f"check {sc.name}: certificates and assumption audit")
        checks[sc.name] = run_check(sc)
        summaries[sc.name] = model_summary(sc)
        facts[sc.name] = scenario_facts(sc, summaries[sc.name])
        equations[sc.name] = latex_equations(sc)
    return checks, summaries, facts, equations


def _runs_and_leaders(subject, scenarios, horizon, checks: dict, cfg, *, workers: int,
                      progress: bool, stage, sweep_base: str | None = None
                      ) -> tuple[list, dict]:  # fmt: skip
    """Every planned run (fodesign.report.run.plan_runs), simulated and measured, and the chaos
    test of every scenario's leaders (the order-1 positive control on the subject), as tasks of
    :func:`fodesign.report.pool.run_tasks` on ``workers`` processes. With ``sweep_base`` and
    the compiled sweep, the runtime sweep's loops are compiled there too, last
    (:func:`fodesign.report.timing.prepare_size`): on a machine's first run they were ~25 s of
    compiling inside a stage that runs alone.

    Where Assumption 1 fails, a controller that needs the hull weights ξ (a baseline) cannot
    be built: that run is left out (its claims are then not checkable), the others run.
    """
    from fodesign.errors import ScenarioError
    from fodesign.report.chaos import leader_divergence
    from fodesign.report.pool import Task, run_tasks
    from fodesign.report.run import execute, plan_runs
    from fodesign.simulation import text_progress

    chaos_kw = {"t_end": cfg["chaos_t_end"], "step": cfg["chaos_step"]}
    # started longest first: the proposed law's runs (observers and adaptive laws: the largest
    # state), the chaos tests, then the baselines
    tasks = []
    for sc in scenarios:
        what = f"leaders of {sc.name}: divergence of nearby trajectories"
        tasks.append(Task(f"{what} at order {sc.leaders[0].order:g}", leader_divergence, (sc,),
                          chaos_kw, rank=1))  # fmt: skip
        if sc is subject:
            kw = chaos_kw | {"alpha": 1.0, "t_end": cfg.get("integer_t_end", cfg["chaos_t_end"])}
            tasks.append(Task(f"leaders of {sc.name}: positive control, the same leaders at "
                              "order 1", leader_divergence, (sc,), kw, rank=1))  # fmt: skip
    n_chaos = len(tasks)
    runs = plan_runs(list(scenarios), t_end=horizon)
    bar = text_progress() if progress and workers <= 1 else None  # one run at a time only
    for k, spec in enumerate(runs, 1):
        xi = checks[spec.scenario.name].part.analysis.hull_weights
        tasks.append(Task(f"simulate {k}/{len(runs)}: {spec.key}, {spec.t_end:g} s", execute,
                          (spec,), {"progress": bar, "hull_weights": xi},
                          rank=0 if spec.controller == PROPOSED else 2))  # fmt: skip
    n_runs = len(tasks)
    if sweep_base is not None and cfg["sweep_engine"] == "c" and workers > 1:
        from fodesign.report.timing import prepare_size

        tasks += [Task(f"compile the runtime sweep's loop at Q = {q}", prepare_size,
                       (sweep_base, q), rank=3) for q in cfg["sizes"]]  # fmt: skip
    loops = f", {len(tasks) - n_runs} loops of the runtime sweep" if len(tasks) > n_runs else ""
    stage(f"{len(runs)} simulations and {n_chaos} chaos tests{loops} on {workers} "
          f"process{'es' if workers > 1 else ''}")  # fmt: skip

    def done(out, finished: int) -> None:
        stage(f"done {finished}/{len(tasks)}: {out.task.label}")
        res = out.value
        if out.error is None and getattr(getattr(res, "traj", None), "blowup", None):
            stage(f"  {res.traj.blowup.message}")

    outcomes = run_tasks(tasks, workers=workers, done=done)
    chaos: dict = {sc.name: {"fractional": None, "integer": None} for sc in scenarios}
    k = 0
    for sc in scenarios:
        chaos[sc.name]["fractional"] = _value(outcomes[k])
        k += 1
        if sc is subject:
            chaos[sc.name]["integer"] = _value(outcomes[k])
            k += 1
    results = []
    for spec, out in zip(runs, outcomes[n_chaos:n_runs], strict=True):
        if isinstance(out.error, ScenarioError) and checks[spec.scenario.name].part.unreachable:
            stage(f"  {spec.key} not simulated: {out.error}")
            continue
        results.append(_value(out))
    return results, chaos


def _value(out):
    """The outcome's value; the exception it raised, re-raised here (a bug, or bad input)."""
    if out.error is not None:
        raise out.error
    return out.value


def sweep_plan(scenario: str, *, quick: bool, scaling_horizon: float | None
               ) -> tuple[float, str]:  # fmt: skip
    """Horizon [s] of the report's runtime sweep and how it was chosen, for the command line to
    refuse (:class:`~fodesign.errors.ScenarioError` on ``--scaling-horizon``, exit 2) a horizon
    whose largest network would not fit the memory before any other work."""
    validate_options(t_end=None, scaling_horizon=scaling_horizon)
    _, companions = resolve_scenarios(scenario)
    return _sweep_horizon(_sweep_base(scenario, companions), QUICK if quick else FULL,
                          scaling_horizon)  # fmt: skip


def _sweep_horizon(base: str, cfg, scaling_horizon: float | None) -> tuple[float, str]:
    """The runtime sweep's horizon and how it was chosen; refuses (exit 2, naming
    ``--scaling-horizon``) one whose largest network would not fit the memory."""
    from fodesign.report.timing import check_scaling_horizon
    from fodesign.report.timing import scaling_horizon as default

    if scaling_horizon is not None:
        horizon, rule = float(scaling_horizon), f"--scaling-horizon {scaling_horizon:g}"
    elif cfg["sweep_t_end"] is not None:
        horizon, rule = float(cfg["sweep_t_end"]), "--quick: a fixed short horizon"
    else:
        horizon, rule = default(base, cfg["sizes"])
    check_scaling_horizon(base, cfg["sizes"], horizon)
    return horizon, rule


def _timing(subject, base: str, cfg, sweep: tuple[float, str], *, quick: bool, stage
            ) -> tuple[UpdateTiming, RuntimeScaling]:  # fmt: skip
    """Time per controller update (section 6) and runtime against agents (Fig. 12)."""
    from fodesign.report.timing import per_update_time, runtime_scaling

    stage(f"time per controller update ({subject.name})")
    per_update = per_update_time(subject, calls=cfg["calls"], repeats=3 if quick else 5)
    scaling = runtime_scaling(base, cfg["sizes"], t_end=sweep[0], repeats=cfg["sweep_repeats"],
                              horizon_rule=sweep[1], engine=cfg["sweep_engine"],
                              progress=stage)  # fmt: skip
    return per_update, scaling


def _sweep_base(reference: str, companions) -> str:
    """What the runtime sweep copies: the first companion when it is a built-in (a faithful
    scenario that blows up would end every sweep early), else the subject (name or path)."""
    from fodesign.scenario import list_scenarios

    builtins = set(list_scenarios())
    return next((c.name for c in companions if c.name in builtins), reference)


def _step_time(scenarios, runs: dict) -> dict:
    """Solver seconds per step of each scenario's proposed run with faults (completed only)."""
    out = {}
    for sc in scenarios:
        r = runs.get((sc.name, PROPOSED, True))
        if r is not None and r.record["completed"]:  # a short blown-up run is all warm-up
            steps = r.traj.t[-1] / r.record["step"]
            out[sc.name] = r.record["wall_time"] / max(steps, 1.0)
    return out


def _changes(scenarios) -> dict:
    """The change table of every scenario that declares what it derives from."""
    from fodesign.report.changes import change_table
    from fodesign.report.relations import relations
    from fodesign.scenario import load_scenario

    out = {}
    for sc in scenarios:
        base = relations(sc).derived_from
        if base is not None:
            out[sc.name] = {
                "derived_from": base,
                "rows": change_table(sc.source, load_scenario(base).source),
            }
    return out


def build_report(
    scenario: str = "paper",
    *,
    t_end: float | None = None,
    quick: bool = False,
    scaling_horizon: float | None = None,
    command: str | None = None,
    progress: bool = True,
    fair_comparison: FairComparison | None = None,
    command_started: float | None = None,
    workers: int | None = None,
) -> Report:
    """Run every part of the report and return it (nothing is written).

    Parameters
    ----------
    scenario : str
        Built-in scenario name or YAML path.
    t_end : float, optional
        Horizon of the closed-loop simulations (default: the scenario's; 1 s with ``quick``).
    quick : bool
        Short horizons and few agents (for tests): see :data:`QUICK`.
    scaling_horizon : float, optional
        Horizon [s] of the runtime sweep (Q = 5 ... 1000 followers, ``history="soe"``);
        default: the longest that fits ~1 minute on this machine
        (:func:`fodesign.report.timing.scaling_horizon`), 0.2 s with ``quick``.
    command : str, optional
        The command line recorded in the reproducibility block.
    progress : bool
        Stage messages and progress bars on stderr.
    fair_comparison : FairComparison, optional
        Of :func:`fodesign.compare.fair.fair_comparison` (issue 13): its section and figures,
        metrics.json's ``fair_comparison``, and the Table 3 claims of the scenarios it covers.
    command_started : float, optional
        ``time.perf_counter()`` when the command started: the recorded wall time is then the
        whole command's (the fair comparison included), not only this function's (issue 21).
    workers : int, optional
        Processes for the simulations and chaos tests (:mod:`fodesign.report.pool`); default
        one per core (at most 2), 1 with ``quick``. The timing stages run alone afterwards.
    """
    from fodesign.report.claims import ClaimInputs, evaluate_claims
    from fodesign.report.figures.catalog import report_figures
    from fodesign.report.tables import comparison_rows, metric_definitions

    validate_options(t_end=t_end, scaling_horizon=scaling_horizon)
    stage = _Stage(enabled=progress)
    started = _dt.datetime.now(_dt.UTC).isoformat(timespec="seconds")
    subject, companions = resolve_scenarios(scenario)
    scenarios = (subject, *companions)
    cfg = dict(QUICK if quick else FULL)
    if workers is None:
        from fodesign.report.pool import default_workers

        workers = 1 if quick else default_workers()
    horizon = t_end if t_end is not None else (QUICK["t_end"] if quick else None)
    base = _sweep_base(scenario, companions)
    sweep = _sweep_horizon(base, cfg, scaling_horizon)  # refused before any work

    checks, summaries, facts, equations = _certificates(scenarios, stage)
    results, chaos = _runs_and_leaders(subject, scenarios, horizon, checks, cfg,
                                       workers=workers, progress=progress, stage=stage,
                                       sweep_base=base)  # fmt: skip
    runs = {(r.spec.scenario.name, r.spec.controller, r.spec.faults): r
            for r in results if not r.spec.bias}  # fmt: skip
    records = {k: r.record for k, r in runs.items()}
    bias = {r.spec.scenario.name: r.record for r in results if r.spec.bias}
    per_update, scaling = _timing(subject, base, cfg, sweep, quick=quick, stage=stage)
    step_time = _step_time(scenarios, runs)
    claims = tuple(evaluate_claims(ClaimInputs(
        subject=subject, companions=companions, checks=checks, runs=records, chaos=chaos,
        per_update=per_update, scaling=scaling, step_time=step_time, bias_runs=bias,
        fair_comparison=fair_comparison,
    )))  # fmt: skip
    comparison = {sc.name: comparison_rows(records, sc.name) for sc in scenarios}
    stage("figures")
    figures = tuple(report_figures(scenarios, results, comparison, chaos, scaling))
    if fair_comparison is not None:
        from fodesign.report.figures.fair import fair_figures

        figures += tuple(fair_figures(fair_comparison))
    report = Report(
        metrics={}, subject=subject, companions=companions, checks=checks, claims=claims,
        runs=tuple(results), summaries=summaries, facts=facts, equations=equations,
        changes=_changes(scenarios), comparison=comparison, definitions=metric_definitions(),
        chaos=chaos, per_update=per_update, scaling=scaling, step_time=step_time,
        figures=figures, quick=quick, fair_comparison=fair_comparison,
    )  # fmt: skip
    wall = stage.elapsed
    if command_started is not None:
        wall = time.perf_counter() - command_started
        started = (_dt.datetime.now(_dt.UTC) - _dt.timedelta(seconds=wall)).isoformat(
            timespec="seconds")  # fmt: skip
    repro = {"command": command or f"fodesign report {scenario}", "started": started,
             "wall_time": wall}  # fmt: skip
    stage(f"computed in {wall:.1f} s")
    return _with_metrics(report, repro=repro, horizon=horizon)


def _with_metrics(report: Report, *, repro: dict, horizon: float | None) -> Report:
    """The report with its ``metrics.json`` document (every number of the page)."""
    from dataclasses import asdict, replace

    from fodesign.check import to_json
    from fodesign.metrics import BAND, BANDS
    from fodesign.versions import package_versions

    subject = report.subject
    metrics = {
        "schema": SCHEMA_ID,
        "scenario": {"name": subject.name, "hash": subject.hash,
                     "description": subject.description},
        "companions": [{"name": c.name, "hash": c.hash, "reason": COMPANION_REASON}
                       for c in report.companions],
        "options": {"quick": report.quick, "t_end": horizon,
                    "scaling_horizon": report.scaling.t_end, "band": BAND,
                    "bands": list(BANDS), "full_grid": True},
        "framing": framing(report),
        "claims": [c.as_dict() for c in report.claims],
        "runs": [r.record for r in report.runs],
        "comparison": {n: [r.as_dict() for r in rows] for n, rows in report.comparison.items()},
        "check": {name: to_json(c)["verdict"] for name, c in report.checks.items()},
        "chaos": {name: chaos_json(ch) for name, ch in report.chaos.items()},
        "per_update": asdict(report.per_update),
        "scaling": asdict(report.scaling),
        "step_time": report.step_time,
        "metric_definitions": [asdict(d) for d in report.definitions],
        "changes": report.changes,
        "figures": [{"stem": f.stem, "section": sec, "title": f.title}
                    for sec, f in report.figures],
        "reproducibility": {
            "command": repro["command"], "scenario_hash": subject.hash,
            "companion_hashes": [c.hash for c in report.companions],
            "versions": package_versions(), "machine": _machine(),
            "started": repro["started"], "wall_time": repro["wall_time"],
        },
    }  # fmt: skip
    if report.fair_comparison is not None:
        metrics["fair_comparison"] = report.fair_comparison.to_json()
    metrics = clean(metrics)
    return replace(report, metrics=metrics, reproducibility=metrics["reproducibility"])


def framing(report: Report) -> dict:
    """What problem the verdicts concern: the paper's own example or a modified one.

    ``paper_example``: the subject is the built-in ``paper`` scenario (same hash);
    ``changes``: the key paths its file documents as changed (``# repaired:`` comments), or
    ``["not derived from paper"]`` for another scenario; ``static_hull`` and
    ``leader_speed_max``: the leaders' motion after the transient in the proposed run with
    faults (a hull moving less than one band over that window is static).
    """
    from fodesign.metrics import BAND
    from fodesign.scenario import load_scenario

    subj = report.subject
    paper_example = subj.hash == load_scenario("paper").hash
    rows = report.changes.get(subj.name, {}).get("rows", [])
    changes = [k for r in rows for k in r["keys"] if k not in ("name", "description")]
    if not paper_example and not changes:
        changes = ["not derived from paper: a different problem"]
    run = next((r for r in report.runs if r.spec.scenario is subj and not r.spec.bias
                and r.spec.controller == PROPOSED and r.spec.faults), None)  # fmt: skip
    lm = None if run is None or run.metrics is None else run.metrics.leader_motion
    return {"paper_example": paper_example, "changes": changes,
            "static_hull": None if lm is None else bool(lm.displacement < BAND),
            "leader_speed_max": None if lm is None else lm.speed_max,
            "leader_window": None if lm is None else list(lm.window)}  # fmt: skip


def write_report(report: Report, out_dir: str | Path) -> list[Path]:
    """Write the report's files into ``out_dir``; returns the paths written.

    Everything is written into a temporary sibling of ``out_dir`` first and moved into place
    at the end (:func:`fodesign.atomic.staged_directory`), so a failure leaves nothing behind.
    """
    from fodesign.atomic import staged_directory, write_bytes, write_json
    from fodesign.document.html import render_html
    from fodesign.document.markdown import render_markdown
    from fodesign.report.sections import build_document

    out = Path(out_dir)
    names: list[Path] = []
    doc = build_document(report)
    with staged_directory(out) as tmp:
        for _, f in report.figures:
            for ext, data in (("png", f.png), ("svg", f.svg)):
                write_bytes(tmp / "figures" / f"{f.stem}.{ext}", data)
                names.append(Path("figures") / f"{f.stem}.{ext}")
        write_json(tmp / "metrics.json", report.metrics)
        if report.fair_comparison is not None:  # the tune files the section cites
            from fodesign.compare.fair import write_tune_files

            names += [p.relative_to(tmp) for p in write_tune_files(report.fair_comparison, tmp)]
        write_bytes(tmp / "report.md", render_markdown(doc).encode("utf-8"))
        write_bytes(tmp / "report.html", render_html(doc).encode("utf-8"))
        names += [Path("metrics.json"), Path("report.md"), Path("report.html")]
    return [out / n for n in names]
