"""The certificates and assumption audit of every scenario (fodesign.check.run_check)."""

from __future__ import annotations

import math

import numpy as np

from fodesign.check import CheckResult
from fodesign.check.result import ACTUATOR_LIMIT
from fodesign.document import (
    Bullets,
    Code,
    Paragraph,
    Section,
    Subsection,
    Table,
    code,
    muted,
    rich,
    status,
)
from fodesign.report.fmt import num
from fodesign.report.sections.registry import SECTIONS

_NOTE = rich("From ", code("fodesign.check.run_check"), ": topology (Assumption 1, Lemma 6), "
             "the Lyapunov certificate of Theorem 1 with an SDP cross-check, rigorous Lipschitz "
             "bounds, the delay assumptions of (5), FOU validity, Matignon's test, conditions "
             "(19) and the ideal gains (18).")  # fmt: skip


def _summary_rows(c: CheckResult) -> list[tuple]:
    an, ly = c.part.analysis, c.part.lyapunov
    missing = "not computable (Assumption 1 fails)"
    rows = [
        (("Assumption 1 (every follower reached from a leader)",),
         (status("holds", True),) if an.reachable else
         (status(f"fails: {', '.join(an.unreachable)}", False),)),
        (("Lemma 6: ξ = −Ω₁⁻¹Ω₂ row-stochastic",),
         (f"deviation {num(an.hull_deviation)}" if an.reachable else missing,)),
        (("Ω_M = λ_max(Ω₁⁻ᵀΩ₁⁻¹)",), (num(an.omega_max) if an.reachable else missing,)),
        (("min Re λ(Ω₁), cond(Ω₁)",), (f"{num(an.min_real_eig)}, {num(an.condition_number)}",)),
    ]  # fmt: skip
    cert = ly.certificate
    if cert is None:
        rows.append((("Lyapunov P (PΩ₁ + Ω₁ᵀP = I)",), (missing,)))
    else:
        rows.append((("Lyapunov P (PΩ₁ + Ω₁ᵀP = I)",),
                     (("certified" if cert.ok else "NOT certified") + f", residual "
                      f"{num(cert.residual)}, λ(P) ∈ [{num(cert.lambda_min)}, "
                      f"{num(cert.lambda_max)}]",)))  # fmt: skip
        sdp = ly.sdp
        text = ("skipped" if sdp is None or sdp.skipped else
                f"{sdp.solver}: relative agreement {num(sdp.agreement)} "
                f"({'ok' if sdp.ok else 'FAIL'})")  # fmt: skip
        rows.append((("SDP cross-check",), (text,)))
    fou = c.fou
    rows.append(
        (
            ("FOU (lower ≤ upper membership)",),
            ("valid" if fou.ok else "INVALID: " + ", ".join(v.name for v in fou.violations),),
        )
    )
    rows.append((("Matignon (open-loop A, informational)",), (", ".join(
        f"{f.name}: {'stable' if f.matignon.stable else 'unstable'} "
        f"({num(math.degrees(f.matignon.min_margin))}°)" for f in c.followers),)))  # fmt: skip
    return rows


def _bounds_table(c: CheckResult) -> Table:
    rows = []
    for f in c.followers:
        notes = "; ".join(f"{k}: {f.bound(k).reason}" for k in ("g_delayed", "g_distributed")
                          if f.bound(k).reason)  # fmt: skip
        rows.append(
            (
                (f.name,),
                (num(f.rho1.upper),),
                (num(f.rho1.lower),),
                (num(f.rho2.upper),),
                (num(f.rho2.lower),),
                (muted(notes),),
            )
        )
    box = c.state_box
    cap = rich("Lipschitz bounds (Assumption 2) on the box "
               f"{num([float(x) for x in box[0]])}^{len(box)}: rigorous upper / attained lower "
               "bound of sup‖J‖")  # fmt: skip
    return Table(
        (
            ("follower",),
            ("ρ₁ upper (g_i1)",),
            ("ρ₁ lower",),
            ("ρ₂ upper (g_i2)",),
            ("ρ₂ lower",),
            ("note",),
        ),
        tuple(rows),
        frozenset({1, 2, 3, 4}),
        cap,
    )


def _rng(r) -> str:
    return f"[{num(r.lower)}, {num(r.upper)}]" + ("" if r.rigorous else " *")


def _delays_table(c: CheckResult) -> Table:
    rows = []
    for f in c.followers:
        d = f.delays
        viol = ", ".join(f"{v.kind} [{v.severity}]" for v in d.violations) or "none"
        rows.append(((f.name,), (d.delay.expression,), (_rng(d.delay),), (_rng(d.delay_rate),),
                     (num(d.d_bar),), (d.window.expression,), (_rng(d.window),),
                     (_rng(d.window_rate),), (num(d.tau_bar),), (muted(viol),)))  # fmt: skip
    cap = ("Delays (eq. (5): 0 < ḋ ≤ d̄ < 1, 0 < τ̇ ≤ τ̄ < 1, 0 < τ ≤ τ̄; * = sampled, not certified)",)
    return Table((("follower",), ("d(t)",), ("d range",), ("ḋ range",), ("d̄",), ("τ(t)",),
                  ("τ range",), ("τ̇ range",), ("τ̄",), ("violations",)), tuple(rows),
                 frozenset({4, 8}), cap)  # fmt: skip


def _conditions_table(c: CheckResult) -> Table:
    rows = []
    for f in c.followers:
        fc, gs = f.conditions, f.synthesis
        if fc is None or gs is None:
            why = f"not computable ({f.not_computable})"
            rows.append(((f.name,), (status(why, False),), ("—",), ("—",), ("—",), ("—",)))
            continue
        margins = ", ".join(f"{it.name} {num(it.margin)}" for it in fc.conditions)
        rows.append(((f.name,), (status("hold" if fc.ok else "fail", fc.ok),), (margins,),
                     (num(fc.beta),), (num(fc.mu),), (num(gs.total),)))  # fmt: skip
    return Table((("follower",), ("(19)",), ("margins",), ("β* (18)",), ("μ* (18)",),
                  ("minimal β+μ",)), tuple(rows), frozenset({3, 4, 5}),
                 ("Conditions (19) and ideal gains (18)",))  # fmt: skip


def _matrix_text(K: np.ndarray) -> str:
    """Rows of K; entries below 1e-6·‖K‖ (solver rounding) shown as 0."""
    tiny = 1e-6 * float(np.abs(K).max() or 1.0)
    return "[" + "; ".join(" ".join("0" if abs(x) < tiny else f"{x:.3g}" for x in row)
                           for row in K) + "]"  # fmt: skip


def feedback_table(chk) -> Table | None:
    rows = []
    for f in chk.followers:
        if f.fo is None:
            continue
        st, fb = f.fo.stability, f.fo.feedback
        verdict = {True: "stable", False: "unstable", None: "undecided"}[st.stable]
        K = "—" if fb.K is None else _matrix_text(fb.K)
        marg = num(math.degrees(fb.margin)) if math.isfinite(fb.margin) else "—"
        rows.append(((f.name,), (verdict,), ("stable" if f.matignon.stable else "unstable",),
                     (status("agree" if st.agrees else "disagree", st.agrees),), (K,),
                     (marg,)))  # fmt: skip
    if not rows:
        return None
    return Table((("follower",), ("A by sector LMI",), ("A by Matignon",), ("cross-check",),
                  ("K (u = Kx, B = I)",), ("sector margin of A + K (°)",)), tuple(rows),
                 frozenset({5}), (code("lmi.fo_stable"), " beside Matignon's test, and ",
                                  code("lmi.fo_state_feedback"), " per follower"))  # fmt: skip


def _audit(name: str, c: CheckResult, primary: bool) -> Subsection:
    v = c.verdict
    blocks: list = [Table((("certificate / assumption",), ("result",)), tuple(_summary_rows(c)))]
    P = c.part.lyapunov.P
    if P is not None:
        blocks.append(Code("\n".join("  ".join(f"{float(x):8.4f}" for x in row) for row in P),
                           label=f"P (ours, {len(P)}×{len(P)})"))  # fmt: skip
    blocks += [_bounds_table(c), _delays_table(c), _conditions_table(c)]
    fb = feedback_table(c)  # issue 15: sector LMI beside Matignon, and a synthesised K
    if fb is not None:
        blocks.append(fb)
    if v.failures:
        blocks += [Paragraph(("Failures",), note=True), Bullets(tuple((x,) for x in v.failures))]
    if v.not_computable:
        blocks.append(Bullets(tuple((n.text,) for n in v.not_computable)))
    if v.warnings:
        blocks.append(
            Subsection(
                (f"{len(v.warnings)} warnings",),
                (Bullets(tuple((x,) for x in v.warnings)),),
                "closed",
            )
        )
    big = max((f.conditions.beta for f in c.followers if f.conditions is not None), default=0.0)
    head = (
        status("certificates pass", True)
        if v.ok
        else status(f"{len(v.failures)} conditions fail", False)
    )
    if v.ok and big > ACTUATOR_LIMIT:  # the certificates hold only with gains no actuator gives
        head = rich(head, f" — ideal gains (18) up to {big:.2g}, beyond any actuator")
    if primary:
        return Subsection(rich(f"{name}: ", head), tuple(blocks))
    return Subsection(rich(f"{name}: ", head, " (full audit)"), tuple(blocks), "closed")


@SECTIONS.decorator("check", display="Certificates")
def check(report) -> Section:
    """Topology, Lyapunov certificate, bounds, delays, (19) and (18) of every scenario."""
    audits = tuple(_audit(name, c, k == 0) for k, (name, c) in enumerate(report.checks.items()))
    return Section("check", "Certificates and assumption audit",
                   (Paragraph(_NOTE, note=True), *audits))  # fmt: skip
