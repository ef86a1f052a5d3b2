"""Assemble a verification report: run everything, measure the claims, render, write.

:func:`build_report` computes (nothing is written), :func:`write_report` writes
``report.html``, ``report.md``, ``metrics.json`` and ``figures/*.png|svg``. The report on the
built-in ``paper`` scenario also simulates the ``repaired`` scenario, because the faithful one
blows up (t ~ 0.33 s); every scenario-dependent claim is then measured on both.
"""

from __future__ import annotations

import datetime as _dt
import math
import os
import platform
import sys
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path

from fodesign.errors import ScenarioError
from fodesign.scenario.model import Scenario

SCHEMA_ID = "fodesign.metrics/1"
#: Horizon of the simulations in --quick mode (s), and the other quick settings.
QUICK = {"t_end": 1.0, "sizes": (2, 4, 8), "sweep_t_end": 0.2, "sweep_repeats": 1,
         "chaos_t_end": 5.0, "chaos_step": 2e-3, "calls": 500}  # fmt: skip
FULL = {"sizes": (5, 10, 20, 40, 80, 160), "sweep_t_end": 1.0, "sweep_repeats": 2,
        "chaos_t_end": 50.0, "integer_t_end": 30.0, "chaos_step": 1e-3, "calls": 5000}  # fmt: skip
COMPANION = "repaired"


@dataclass(frozen=True)
class FigureItem:
    """One figure of the report, rendered (PNG and SVG bytes)."""

    stem: str
    section: str
    title: str
    caption: str
    png: bytes = field(repr=False)
    svg: bytes = field(repr=False)


@dataclass(frozen=True, eq=False)
class Report:
    """Everything the renderers need; ``metrics`` is the content of ``metrics.json``."""

    metrics: dict
    subject: Scenario
    companion: Scenario | None
    checks: dict
    summaries: dict
    facts: dict
    equations: dict
    changes: list | None
    comparison: dict
    definitions: list
    figures: list


def resolve_scenarios(name: str) -> tuple[Scenario, Scenario | None]:
    """The report's scenario and its companion (``repaired`` for the built-in ``paper``)."""
    from fodesign.scenario import load_scenario

    subject = load_scenario(name)
    companion = None
    if subject.name == "paper" and name == "paper":
        companion = load_scenario(COMPANION)
    return subject, companion


def validate_options(*, t_end: float | None) -> None:
    """Reject bad options before anything runs (ScenarioError names the option)."""
    if t_end is not None and not (isinstance(t_end, int | float) and math.isfinite(t_end)
                                  and t_end > 0):  # fmt: skip
        raise ScenarioError("--t-end", f"expected a positive number, got {t_end!r}")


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


def _clean(x):
    """JSON-ready: non-finite floats as "inf"/"-inf"/"nan", tuples as lists, numpy scalars."""
    import numpy as np

    if isinstance(x, dict):
        return {str(k): _clean(v) for k, v in x.items()}
    if isinstance(x, list | tuple):
        return [_clean(v) for v in x]
    if isinstance(x, np.ndarray):
        return _clean(x.tolist())
    if isinstance(x, bool | np.bool_):
        return bool(x)
    if isinstance(x, int | np.integer):
        return int(x)
    if isinstance(x, float | np.floating):
        v = float(x)
        if math.isfinite(v):
            return v
        return "nan" if math.isnan(v) else ("inf" if v > 0 else "-inf")
    return x


def _versions() -> dict:
    import importlib.metadata as md

    from fodesign.simulate import package_versions

    out = dict(package_versions())
    for pkg in ("sympy", "matplotlib", "cvxpy", "python-flint", "jsonschema", "pyyaml"):
        try:
            out[pkg] = md.version(pkg)
        except md.PackageNotFoundError:
            out[pkg] = None
    return out


def _machine() -> dict:
    return {"platform": platform.platform(), "machine": platform.machine(),
            "processor": platform.processor() or None, "cpu_count": os.cpu_count(),
            "python": platform.python_version()}  # fmt: skip


def build_report(
    scenario: str = "paper",
    *,
    t_end: float | None = None,
    quick: bool = False,
    command: str | None = None,
    progress: bool = True,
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
    command : str, optional
        The command line recorded in the reproducibility block.
    progress : bool
        Stage messages and progress bars on stderr.
    """
    import numpy as np

    from fodesign.check import run_check
    from fodesign.report import figures as fg
    from fodesign.report.changes import change_table
    from fodesign.report.chaos import leader_divergence
    from fodesign.report.claims import ClaimInputs, evaluate_claims
    from fodesign.report.run import BAND, execute, plan_runs
    from fodesign.report.tables import (
        TABLE3_COLUMNS,
        comparison_rows,
        metric_definitions,
        scenario_facts,
    )
    from fodesign.report.timing import per_update_time, runtime_scaling
    from fodesign.scenario.load import scenario_text
    from fodesign.simulate import text_progress
    from fodesign.symbolic import latex_equations, model_summary

    validate_options(t_end=t_end)
    stage = _Stage(enabled=progress)
    started = _dt.datetime.now(_dt.UTC).isoformat(timespec="seconds")
    subject, companion = resolve_scenarios(scenario)
    scenarios = [subject] + ([companion] if companion is not None else [])
    cfg = dict(QUICK if quick else FULL)
    horizon = t_end if t_end is not None else (QUICK["t_end"] if quick else None)

    checks, summaries, facts, equations = {}, {}, {}, {}
    for sc in scenarios:
        stage(f"check {sc.name}: certificates and assumption audit")
        checks[sc.name] = run_check(sc)
        summaries[sc.name] = model_summary(sc)
        facts[sc.name] = scenario_facts(sc, summaries[sc.name])
        equations[sc.name] = latex_equations(sc)

    runs = plan_runs(scenarios, t_end=horizon)
    results = []
    for k, spec in enumerate(runs, 1):
        stage(f"simulate {k}/{len(runs)}: {spec.key}, {spec.t_end:g} s")
        res = execute(spec, progress=text_progress() if progress else None)
        if res.traj.blowup is not None:
            stage(f"  {res.traj.blowup.message}")
        results.append(res)
    records = [r.record for r in results]
    by_key = {r.record["key"]: r for r in results}

    chaos = {}
    for sc in scenarios:
        stage(f"leaders of {sc.name}: divergence of nearby trajectories at order "
              f"{sc.leaders[0].order:g}")  # fmt: skip
        frac = leader_divergence(sc, t_end=cfg["chaos_t_end"], step=cfg["chaos_step"])
        integer = None
        if sc is subject:
            stage("  positive control: the same leaders at order 1")
            integer = leader_divergence(sc, alpha=1.0, step=cfg["chaos_step"],
                                        t_end=cfg.get("integer_t_end", cfg["chaos_t_end"]))
        chaos[sc.name] = {"fractional": frac, "integer": integer}

    stage(f"time per controller update ({subject.name})")
    per_update = per_update_time(subject, calls=cfg["calls"], repeats=3 if quick else 5)
    base = companion.name if companion is not None else scenario
    scaling = runtime_scaling(base, cfg["sizes"], t_end=cfg["sweep_t_end"],
                              repeats=cfg["sweep_repeats"], progress=stage)
    step_time = {}
    for sc in scenarios:
        r = by_key.get(f"{sc.name}/proposed/faults")
        if r is not None and r.record["completed"]:  # a short blown-up run is all warm-up
            steps = r.traj.t[-1] / r.record["step"]
            step_time[sc.name] = r.record["wall_time"] / max(steps, 1.0)

    claims = evaluate_claims(ClaimInputs(
        subject=subject, companion=companion, checks=checks, runs={r["key"]: r for r in records},
        chaos=chaos, per_update=per_update, scaling=scaling, step_time=step_time,
    ))  # fmt: skip
    comparison = {sc.name: comparison_rows(records, sc.name) for sc in scenarios}
    changes = None
    if companion is not None or subject.name == COMPANION:
        rep = companion if companion is not None else subject
        changes = change_table(rep.source, scenario_text("paper")[0])

    stage("figures")
    figs: list[FigureItem] = []

    def add(stem, section, title, caption, fig):
        if fig is None:
            return
        png, svg = fg.render_figure(fig)
        figs.append(FigureItem(stem, section, title, caption, png, svg))

    for sc in scenarios:
        rf = by_key[f"{sc.name}/proposed/faults"]
        rn = by_key[f"{sc.name}/proposed/no-faults"]
        both_blow = rf.traj.blowup is not None and rn.traj.blowup is not None
        add(f"{sc.name}_states_faults", sc.name, f"{sc.name}: states with faults",
            "Followers' states (solid) against the leaders (dashed) and the projection of their "
            "hull (band); grey: fault window. Figs. 8-10 of the paper."
            + (" The run stops at the blow-up (red dotted line)." if rf.traj.blowup else ""),
            fg.plot_states_panels(rf.traj))
        if not both_blow:
            add(f"{sc.name}_states_no_faults", sc.name, f"{sc.name}: states without faults",
                "As above, fault-free run. Figs. 5-7 of the paper.",
                fg.plot_states_panels(rn.traj))
            add(f"{sc.name}_controls", sc.name, f"{sc.name}: control inputs",
                "Commanded inputs u_i of (9), with faults (Fig. 11).", fg.plot_controls(rf.traj))
            add(f"{sc.name}_observer_error", sc.name, f"{sc.name}: observer error",
                "Global observer error ||Y~(t)|| of (13), with faults (Fig. 14).",
                fg.plot_observer_error(rf.traj))
            add(f"{sc.name}_adaptive_gains", sc.name, f"{sc.name}: adaptive parameters",
                "Adaptive parameters of (15), with faults.", fg.plot_adaptive_gains(rf.traj))
        pairs = []
        for r in results:
            if r.spec.scenario is sc:
                lab = f"{r.record['controller']}, {'with' if r.spec.faults else 'without'} faults"
                pairs.append((lab, r.traj))
        add(f"{sc.name}_containment", sc.name, f"{sc.name}: proposed vs PID vs type-1",
            "Worst containment error of every run of this scenario (log scale); a cross marks "
            "a blow-up.", fg.plot_containment_errors(pairs, band=BAND))
        rows = comparison[sc.name]
        if any(r["completed"] for r in rows):
            add(f"{sc.name}_metrics", sc.name, f"{sc.name}: metrics beside the paper's",
                "Our metrics (colour) beside Table 3 and section 5.2 (grey), per controller "
                "and fault setting (Fig. 15).",
                fg.plot_metric_bars(rows, TABLE3_COLUMNS, title=f"{sc.name}"))
    for sc in scenarios:
        ch = chaos[sc.name]
        add(f"{sc.name}_leaders_divergence", "leaders", f"{sc.name}: leaders' divergence",
            "Separation of nearby leader trajectories (log scale): growth means sensitive "
            "dependence (chaos), decay means convergence. Left: the scenario's order; right "
            "(when shown): the positive control at order 1.",
            fg.plot_leader_divergence([ch["fractional"], ch["integer"]]))
    add("runtime_scaling", "runtime", "runtime vs number of agents",
        "Solver wall time (model build excluded) of synthetic networks against the number of "
        "followers, with the least-squares line (Figs. 12-13).", fg.plot_runtime_scaling(scaling))

    chaos_doc = {}
    for name, ch in chaos.items():
        chaos_doc[name] = {}
        for order_key, res in ch.items():
            if res is None:
                continue
            chaos_doc[name][order_key] = {
                "alpha": res.alpha, "t_end": res.t_end, "step": res.step, "delta0": res.delta0,
                "largest_exponent": res.largest_exponent, "chaotic": res.chaotic,
                "method": "finite-time exponent: LSQ slope of ln|delta(t)| of nearby "
                          "trajectories in the linear regime, no renormalisation",
                "starts": [{
                    "leader": s.leader, "initial": list(s.initial), "exponent": s.exponent,
                    "fit_window": list(s.fit_window), "ratio": s.ratio, "final": list(s.final),
                    "equilibrium": s.equilibrium, "matignon_margin_deg": s.matignon_margin_deg,
                } for s in res.starts],
            }  # fmt: skip
    check_doc = {name: {"ok": c["verdict"]["ok"], "failures": c["verdict"]["failures"],
                        "warnings": c["verdict"]["warnings"]} for name, c in checks.items()}
    wall = stage.elapsed
    metrics = {
        "schema": SCHEMA_ID,
        "scenario": {"name": subject.name, "hash": subject.hash,
                     "description": subject.description},
        "companion": None if companion is None else {
            "name": companion.name, "hash": companion.hash,
            "reason": "the faithful paper scenario blows up; every simulation and "
                      "scenario-dependent claim is also measured on the repaired scenario",
        },
        "options": {"quick": quick, "t_end": horizon, "band": BAND},
        "claims": [c.as_dict() for c in claims],
        "runs": records,
        "comparison": comparison,
        "check": check_doc,
        "chaos": chaos_doc,
        "per_update": per_update,
        "scaling": scaling,
        "step_time": step_time,
        "metric_definitions": metric_definitions(),
        "changes": changes,
        "figures": [{"stem": f.stem, "section": f.section, "title": f.title} for f in figs],
        "reproducibility": {
            "command": command or f"fodesign report {scenario}",
            "scenario_hash": subject.hash,
            "companion_hash": None if companion is None else companion.hash,
            "versions": _versions(),
            "machine": _machine(),
            "started": started,
            "wall_time": wall,
        },
    }  # fmt: skip
    stage(f"computed in {wall:.1f} s")
    del np
    return Report(metrics=_clean(metrics), subject=subject, companion=companion, checks=checks,
                  summaries=summaries, facts=facts, equations=equations, changes=changes,
                  comparison=comparison, definitions=metric_definitions(), figures=figs)


def write_report(report: Report, out_dir: str | Path) -> list[Path]:
    """Write the report's files into ``out_dir`` (created); returns the paths written.

    Every file goes through a temporary name in the same directory, so an interrupted write
    leaves no half-written file under its final name.
    """
    import json

    from fodesign.report.render_html import render_html
    from fodesign.report.render_md import render_markdown

    out = Path(out_dir)
    figdir = out / "figures"
    figdir.mkdir(parents=True, exist_ok=True)
    written: list[Path] = []

    def put(path: Path, data: bytes) -> None:
        fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
        try:
            with os.fdopen(fd, "wb") as fh:
                fh.write(data)
            os.chmod(tmp, 0o644)  # mkstemp makes 0600; these are documents to share
            os.replace(tmp, path)
        except BaseException:
            Path(tmp).unlink(missing_ok=True)
            raise
        written.append(path)

    for f in report.figures:
        put(figdir / f"{f.stem}.png", f.png)
        put(figdir / f"{f.stem}.svg", f.svg)
    text = json.dumps(report.metrics, indent=2, allow_nan=False, ensure_ascii=False) + "\n"
    put(out / "metrics.json", text.encode("utf-8"))
    put(out / "report.md", render_markdown(report).encode("utf-8"))
    put(out / "report.html", render_html(report).encode("utf-8"))
    return written
