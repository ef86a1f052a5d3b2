"""The switching-topology section: the modes, their common Lyapunov P (or why none exists),
the closed loop under switching, and per follower the sector LMI and synthesised K (issue 15).

It applies to the report's scenarios whose ``topology`` lists several modes and is built from
what the report already holds: the check result (:func:`fodesign.check.run_check` carries the
common-P part and the per-follower LMIs) and the proposed controller's run of the scenario
(whose record says which mode was active when, :mod:`fodesign.simulation.switching`).
"""

from __future__ import annotations

import math

import numpy as np

from fodesign.controller_names import PROPOSED
from fodesign.document import (
    Bullets,
    Code,
    Paragraph,
    Section,
    Subsection,
    Table,
    b,
    code,
    rich,
    status,
)
from fodesign.metrics import hull_distance
from fodesign.report.fmt import num
from fodesign.report.sections.registry import SECTIONS

#: Most dwell intervals listed in the closed-loop table (the rest are summarised).
MAX_INTERVALS = 12

_NOTE = rich(
    "Theorem 1's Lyapunov argument carries over to a Laplacian that switches between modes k "
    "when one P ≻ 0 makes PΩ₁⁽ᵏ⁾ + Ω₁⁽ᵏ⁾ᵀP ≻ 0 for every mode (Lemma 6 in each mode); ",
    code("lmi.common_lyapunov"),
    " searches it by SDP and checks it in numpy, or names the "
    "modes that conflict and gives a dwell-time bound (multiple Lyapunov functions, order 1 "
    "only). The simulator switches the graph seen by the observers (6)-(7) and the law (9) on "
    "grid points.",
)


def _edge_diff(first: tuple, edges: tuple) -> str:
    a = {(s, t): w for s, t, w in first}
    c = {(s, t): w for s, t, w in edges}
    out = [f"−{s}→{t}" for (s, t) in a if (s, t) not in c]
    out += [f"+{s}→{t}" for (s, t) in c if (s, t) not in a]
    return ", ".join(out) or "—"


def _modes_table(sw) -> Table:
    first = sw.modes[0].topology.edges
    c = sw.common
    margins = {} if c is None else dict(zip(c.names, c.mode_margins, strict=False))
    rows = []
    for m in sw.modes:
        an = m.analysis
        reach = (status("holds", True) if an.reachable else
                 status(f"fails: {', '.join(an.unreachable)}", False))  # fmt: skip
        rows.append(((m.name,), (_edge_diff(first, m.topology.edges),), (reach,),
                     (num(an.omega_max),), (num(an.min_real_eig),),
                     (num(margins.get(m.name)),)))  # fmt: skip
    return Table((("mode",), ("edges vs the first mode",), ("Assumption 1",), ("Ω_M",),
                  ("min Re λ(Ω₁)",), ("λ_min(PΩ₁ + Ω₁ᵀP)",)), tuple(rows),
                 frozenset({3, 4, 5}),
                 ("Modes of the switching topology (margins for the common P, tr P = Q)",),
                 )  # fmt: skip


def _common_blocks(sw) -> list:
    c = sw.common
    if c is None:
        return [Paragraph(("Common P not attempted: ", sw.skip_reason or "—"))]
    if c.ok:
        out = [Paragraph(rich(status("one Lyapunov P for every mode", True),
                              f": worst-mode margin γ ∈ [{num(c.gamma)}, {num(c.gamma_upper)}], "
                              f"λ_min(P) = {num(c.lambda_min_P)} ({c.solver})."))]  # fmt: skip
        if c.P is not None:
            out.append(Code("\n".join("  ".join(f"{float(x):8.4f}" for x in row) for row in c.P),
                            label=f"common P ({len(c.P)}×{len(c.P)}, tr P = Q)"))  # fmt: skip
        return out
    who = ", ".join(c.conflicting) or "—"
    out = [Paragraph(rich(status("no common Lyapunov P", False), ": the modes ", b(who),
                          " conflict (dual certificate λ_max = "
                          f"{num(c.certificate_eig)} < 0)."))]  # fmt: skip
    dt = c.dwell_time
    if dt is not None:
        out.append(Paragraph((f"Dwell-time fallback: switching no faster than τ_d > "
                              f"{num(dt.tau)} s keeps the order-1 system stable (μ = "
                              f"{num(dt.mu)}, λ = {num(dt.rate)}); {dt.note}",)))  # fmt: skip
    if c.reasons:
        out.append(Bullets(tuple((r,) for r in c.reasons)))
    return out


def _run_of(report, name: str):
    for r in report.runs:
        if (r.spec.scenario.name == name and r.spec.controller == PROPOSED
                and r.spec.faults and r.traj is not None):  # fmt: skip
            return r
    return None


def _closed_loop(report, sc) -> list:
    run = _run_of(report, sc.name)
    rec = None if run is None else run.traj.options.switching
    if rec is None:
        return [Paragraph(("No run of the proposed controller on this scenario.",), note=True)]
    traj, lay = run.traj, run.traj.layout
    T, n = len(traj.t), lay.n_state
    V = traj.y[:, lay.leader_offset : lay.observer_offset].reshape(T, lay.n_leaders, n)
    err = np.max(
        [hull_distance(traj.y[:, lay.plant(i)], V) for i in range(lay.n_followers)], axis=0
    )
    dwell, seq = float(rec["dwell"]), list(rec["first_modes"])
    rows = []
    n_int = int(math.ceil(traj.t[-1] / dwell - 1e-9)) or 1
    for j in range(min(n_int, MAX_INTERVALS)):
        t0, t1 = j * dwell, min((j + 1) * dwell, float(traj.t[-1]))
        sel = (traj.t >= t0 - 1e-12) & (traj.t <= t1 + 1e-12)
        mode = seq[j] if j < len(seq) else "—"
        rows.append(((f"[{num(t0)}, {num(t1)}]",), (mode,), (num(float(err[sel].max())),),
                     (num(float(err[sel][-1])),)))  # fmt: skip
    more = n_int - len(rows)
    cap = (f"Closed loop under switching ({traj.controller}, faults on, {rec['sequence']}, "
           f"dwell {num(dwell)} s = {rec['dwell_steps']} steps): containment error "
           "max_i dist(s_i, Co{v_k})" + (f"; {more} more intervals not listed" if more > 0
                                        else ""),)  # fmt: skip
    m = run.metrics
    return [Table((("interval (s)",), ("active mode",), ("max error",), ("error at end",)),
                  tuple(rows), frozenset({2, 3}), cap),
            Paragraph((f"Over the run (t ≤ {num(float(traj.t[-1]))} s): final error "
                       f"{num(None if m is None else m.final_error)}, RMSE "
                       f"{num(None if m is None else m.rmse)}, max |u| "
                       f"{num(None if m is None else m.max_abs_u)}.",), note=True)]  # fmt: skip


@SECTIONS.decorator("switching", display="Switching topology")
def switching(report) -> Section | None:
    """Modes, common P or conflict, closed loop under switching, sector LMI and K."""
    subs = []
    for sc in (report.subject, *report.companions):
        spec = getattr(sc, "topology", None)
        chk = report.checks.get(sc.name)
        if spec is None or not spec.switches or chk is None or chk.switching is None:
            continue
        sw, rule = chk.switching, spec.switching
        head = Paragraph(rich(f"{len(sw.modes)} modes, switched every {num(rule.dwell)} s "
                              f"({rule.sequence}", f", seed {rule.seed}" if rule.sequence ==
                              "random" else "", ")."))  # fmt: skip
        blocks = [head, _modes_table(sw), *_common_blocks(sw), *_closed_loop(report, sc)]
        subs.append(Subsection((sc.name,), tuple(blocks)))
    if not subs:
        return None
    return Section("switching", "Switching topology", (Paragraph(_NOTE, note=True), *subs))
