"""Simulation, Table 3 comparison, metric definitions, leaders' chaos test and cost sections."""

from __future__ import annotations

import re

from fodesign.document import (
    Paragraph,
    Section,
    Span,
    Subsection,
    Table,
    code,
    rich,
    status,
)
from fodesign.report.fmt import num, seconds
from fodesign.report.sections.registry import SECTIONS
from fodesign.report.tables import TABLE3_COLUMNS

#: The solver's time loop of the runtime sweep (RuntimeScaling.engine), as the report says it.
_LOOPS = {"c": "compiled C time loop", "python": "Python time loop"}


def _figures(report, section: str) -> tuple:
    return tuple(f for sec, f in report.figures if sec == section)


@SECTIONS.decorator("simulation", display="Simulations")
def simulation(report) -> Section:
    """Every run of every scenario, with its figures."""
    subs = []
    for sc in report.scenarios:
        rows = []
        for r in report.runs:
            if r.spec.scenario.name != sc.name:  # the bias-fault run is a copy of sc
                continue
            rec, m = r.record, r.record["metrics"] or {}
            st = (
                status("completed", True)
                if rec["completed"]
                else Span(rec["blowup"]["message"], "blow")
            )
            fl = "u_s = cos 2.5t" if r.spec.bias else ("with" if rec["faults"] else "without")
            rows.append(((rec["controller"],), (fl,),
                         (f"{rec['t_end']:g} s, h = {rec['step']:g}, {rec['method']}, "
                          f"{rec.get('history', 'fft')}/{rec.get('engine', 'python')}",), (st,),
                         (num(m.get("final_error")),), (num(m.get("max_abs_u")),),
                         (seconds(rec["wall_time"]),)))  # fmt: skip
        table = Table(
            (
                ("controller",),
                ("faults",),
                ("run",),
                ("status",),
                ("final max dist",),
                ("max |u|",),
                ("solver time",),
            ),
            tuple(rows),
            frozenset({4, 5, 6}),
        )
        subs.append(Subsection((sc.name,), (table, *_figures(report, sc.name))))
    return Section("simulation", "Simulations", tuple(subs))


_T3_NOTE = ("Each cell: ours, then the paper's value (Table 3; for the proposed method with "
            "faults, the section 5.2 faulty numbers, with Table 3's rejection time). The paper "
            "does not say whether Table 3 was measured with faults: its proposed row equals the "
            "fault-free numbers of section 5.2 yet has a disturbance-rejection time, so both "
            "settings are shown.",)  # fmt: skip


@SECTIONS.decorator("comparison", display="Table 3")
def comparison(report) -> Section:
    """Ours beside the paper's Table 3, per controller and fault setting."""
    head = (("controller",), ("faults",), *((h + (f" [{u}]" if u else ""),)
                                            for _, h, u in TABLE3_COLUMNS))  # fmt: skip
    subs = []
    for name, rows in report.comparison.items():
        out = []
        for r in rows:
            cells = [(r.controller,), ("with" if r.faults else "without",)]
            for key, _, _ in TABLE3_COLUMNS:
                ours = (
                    num(r.cells[key].ours)
                    if r.completed
                    else Span(r.blowup if key == "rmse" else "—", "blow")
                )
                cells.append(rich(ours, " ", Span(f"(paper {num(r.cells[key].paper)})", "muted")))
            out.append(tuple(cells))
        subs.append(Subsection((name,), (Table(head, tuple(out), frozenset({2, 3, 4, 5})),)))
    return Section("comparison", "Proposed vs PID vs type-1 (Table 3)",
                   (Paragraph(_T3_NOTE, note=True), *subs))  # fmt: skip


def _literal(text: str) -> tuple:
    """Docstring ````literal```` markup as code spans."""
    parts = re.split(r"``(.+?)``", text)
    return tuple(code(p) if k % 2 else p for k, p in enumerate(parts) if p)


@SECTIONS.decorator("definitions", display="Metrics")
def definitions(report) -> Section:
    """Each metric's definition, quoted from the docstring of the function computing it."""
    rows = tuple(((d.name,), rich("“", _literal(d.definition), "”"), (code(d.function),),
                  (Span(d.applied, "small"),)) for d in report.definitions)  # fmt: skip
    note = (
        "The paper does not define its metrics (NOTATION 18). Each definition is quoted from "
        "the docstring of the function that computes it.",
    )
    return Section(
        "definitions",
        "Metric definitions",
        (
            Paragraph(note, note=True),
            Table((("metric",), ("definition",), ("function",), ("as applied here",)), rows),
        ),
    )


_CHAOS_NOTE = ("Method: pairs of leader trajectories started δ₀ apart, integrated by the Caputo "
               "solver; the finite-time exponent is the slope of ln|δ(t)| in the linear regime "
               "(no renormalisation: a fractional system remembers its history). Chaos needs a "
               "positive largest exponent. The same measurement at order 1 is the positive "
               "control (the classical Lorenz exponent is ≈ 0.906/s). Where a trajectory ends at "
               "an equilibrium, Matignon's test says whether that equilibrium is stable at the "
               "order (|arg λ| > απ/2).",)  # fmt: skip


@SECTIONS.decorator("leaders", display="Leaders")
def leaders(report) -> Section:
    """Are the leaders chaotic? Divergence exponents per start, with the order-1 control."""
    subs = []
    for name, ch in report.chaos.items():
        rows = []
        for res in (r for r in ch.values() if r is not None):
            for k, s in enumerate(res.starts):
                rows.append(((f"{res.alpha:g}",), (f"{s.leader} #{k + 1}",), (num(s.initial),),
                             (f"{s.exponent:+.3f}",), (num(s.ratio),), (num(s.final),),
                             ("yes" if s.equilibrium else "no",),
                             (num(s.matignon_margin_deg),)))  # fmt: skip
        subs.append(Subsection((name,), (Table(
            (("order",), ("start",), ("v(0)",), ("exponent [1/s]",), ("|δ(T)|/δ₀",), ("v(T)",),
             ("equilibrium",), ("Matignon margin [°]",)), tuple(rows),
            frozenset({3, 4, 7})),)))  # fmt: skip
    return Section(
        "leaders",
        "Are the leaders chaotic?",
        (Paragraph(_CHAOS_NOTE, note=True), *subs, *_figures(report, "leaders")),
    )


def _rmse_header(sw) -> str:
    a, b = sw.rmse_window
    return (f"RMSE after transient (t ≥ {num(a)} s)" if sw.after_transient
            else f"RMSE, last 20 % of horizon ({num(a)}-{num(b)} s)")  # fmt: skip


def _quality_text(sw) -> str:
    """Does the method still contain at scale? The sweep's RMSE, its window, the answer."""
    from fodesign.metrics import BAND

    done = [(q, r) for q, r in zip(sw.followers, sw.rmse, strict=True) if r is not None]
    a, b = sw.rmse_window
    if sw.after_transient:
        where = f"after the transient (t ≥ {num(a)} s)"
    else:
        where = (f"over the last 20 % of the horizon ({num(a)}-{num(b)} s) -- the horizon is "
                 f"shorter than the {num(sw.transient)} s transient, so the RMSE after the "
                 f"transient is undefined; this window still lies in the transient")  # fmt: skip
    text = (f"Containment quality of the same runs: RMSE of the containment error "
            f"dist(s_i, Co{{v_k}}) (eqs. (11)-(12)) on the full solver grid (every step, "
            f"{sw.grid_points[0] if sw.grid_points else 0} samples per run) {where}.")  # fmt: skip
    if not done:
        return text + " Every run blew up: no RMSE."
    inside = [q for q, r in done if r <= BAND]
    lost = [q for q, c in zip(sw.followers, sw.completed, strict=True) if not c]
    text += (f" It is {num(done[0][1])} at Q = {done[0][0]} and {num(done[-1][1])} at "
             f"Q = {done[-1][0]} (band {num(BAND)}); within the band at "
             f"{len(inside)} of {len(sw.followers)} sizes")  # fmt: skip
    text += f"; blew up at Q = {', '.join(map(str, lost))}." if lost else "."
    return text


@SECTIONS.decorator("runtime", display="Cost")
def runtime(report) -> Section:
    """Runtime against the number of agents (Fig. 12) and time per update (section 6)."""
    sw, pu = report.scaling, report.per_update
    fit = sw.fit
    rows = tuple(((str(q),), (str(a),), (seconds(w),), (seconds(b),), ("yes" if c else "no",),
                  ("-" if r is None else num(r),), (str(g),))
                 for q, a, w, b, c, r, g in zip(sw.followers, sw.agents, sw.wall_time,
                                                sw.build_time, sw.completed, sw.rmse,
                                                sw.grid_points, strict=True))  # fmt: skip
    blocks = [
        Paragraph(rich("Runtime sweep on synthetic copies of ", code(sw.base),
                       f" (random topology, seed {sw.seed}), {num(sw.t_end)} s horizon "
                       f"({sw.horizon_rule}), h = {num(sw.step)} s, short-memory history "
                       f"{sw.history}, the {_LOOPS.get(sw.engine, sw.engine)} at every size: "
                       f"linear fit {num(fit.slope * 1e3)} ms per "
                       f"follower + {num(fit.intercept)} s, R² = {fit.r2:.4f}, log-log "
                       f"exponent {num(fit.exponent)}.")),
        Paragraph((_quality_text(sw),)),
        Table((("followers Q",), ("agents",), ("solver wall time",),
               ("model build, loop compile + post-processing",), ("completed",),
               (_rmse_header(sw),),
               ("grid samples",)), rows, frozenset({0, 1, 2, 3, 5, 6})),
        Paragraph((f"Time per controller update: {pu.how}.",)),
        Table((("follower",), ("time per call",)),
              tuple(((f,), (seconds(s),)) for f, s in pu.per_follower.items())
              + ((rich(Span("one update of all followers", "b")),
                  rich(Span(seconds(pu.per_update), "b"))),), frozenset({1})),
    ]  # fmt: skip
    if pu.fallback_reason:
        blocks.append(Paragraph((f"Fallback: {pu.fallback_reason}",), note=True))
    if report.step_time:
        steps = ", ".join(f"{k} {seconds(v)}" for k, v in report.step_time.items())
        text = "Whole simulator step (Python solver, fractional memory, delays, one CasADi call): "
        blocks.append(Paragraph((text + steps + ".",)))
    blocks += _figures(report, "runtime")
    return Section("runtime", "Computational cost", tuple(blocks))
