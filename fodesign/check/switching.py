"""Certificates beyond one graph: a common Lyapunov P over switching modes, and the
fractional-order sector LMI with a synthesised state feedback per follower.

Switching (issue 15): with the Laplacian piecewise constant in time, Theorem 1's argument
carries over when one P ≻ 0 makes PΩ₁⁽ᵏ⁾ + Ω₁⁽ᵏ⁾ᵀP ≻ 0 for every mode k (Lemma 6 per mode);
:func:`lmi.common_lyapunov` searches it, names conflicting modes when none exists and gives the
dwell-time fallback (multiple Lyapunov functions, integer order only).

Per follower: :func:`lmi.fo_stable` (the LMI of the sector |arg λ| > απ/2) beside Matignon's
eigenvalue test of the linear part A, and :func:`lmi.fo_state_feedback` for the paper's input
matrix B = I (the control u enters (4) additively), whose K puts A + BK in the sector.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

import lmi
from fodesign.check.json_number import num
from fodesign.graph import Topology, TopologyAnalysis, analyse_topology, build_topology

__all__ = ["FEEDBACK_DECAY", "FoAudit", "ModeAnalysis", "SwitchingPart", "fo_audit",
           "fo_json", "switching_failures", "switching_json", "switching_part"]  # fmt: skip

#: Decay d of fo_state_feedback: |arg(λ + d)| > απ/2 for A + BK (0: the plain sector, strict).
FEEDBACK_DECAY = 0.0


@dataclass(frozen=True)
class ModeAnalysis:
    """One mode of a switching topology: its name, graph and Lemma 6 analysis."""

    name: str
    topology: Topology
    analysis: TopologyAnalysis


@dataclass(frozen=True)
class SwitchingPart:
    """The modes and the common-P search over their Ω₁⁽ᵏ⁾ (``common`` None: not attempted).

    ``switching`` is the scenario's :class:`~fodesign.scenario.model.SwitchingSpec` (None for
    ``fodesign topology --mode``, which has no switching rule); ``skip_reason`` says why
    ``common`` is None.
    """

    modes: tuple[ModeAnalysis, ...]
    common: lmi.CommonLyapunov | None
    switching: object | None = None
    skip_reason: str | None = None

    @property
    def ok(self) -> bool:
        return self.common is not None and self.common.ok

    @property
    def omega_max(self) -> float | None:
        """max over modes of Ω_M (the worst mode for conditions (19)); None if one is
        unreachable."""
        vals = [m.analysis.omega_max for m in self.modes]
        return None if any(v is None for v in vals) else float(max(vals))


def switching_part(
    nodes: Sequence[str], leaders: Sequence[str], modes: Sequence[tuple[str, Sequence]],
    *, switching: object | None = None, sdp: bool = True,
) -> SwitchingPart:  # fmt: skip
    """Analyse every mode ``(name, edges)`` and search one P for all of them (issue 15).

    The search is an SDP; with ``sdp=False`` it is skipped (``skip_reason`` says so).
    """
    out = []
    for k, (name, edges) in enumerate(modes):
        topo = build_topology(nodes, leaders, list(edges), field_prefix=f"topology.modes[{k}].")
        out.append(ModeAnalysis(str(name), topo, analyse_topology(topo)))
    if not sdp:
        return SwitchingPart(tuple(out), None, switching, "skipped on request (--no-sdp)")
    common = lmi.common_lyapunov([m.analysis.omega1 for m in out], names=[m.name for m in out])
    return SwitchingPart(tuple(out), common, switching)


def switching_failures(part: SwitchingPart) -> list[str]:
    """Failures of the switching certificate: unreachable followers per mode, no common P."""
    fails = [f"Assumption 1 in mode {m.name}: followers {', '.join(m.analysis.unreachable)} "
             "are not reached from any leader"
             for m in part.modes if m.analysis.unreachable]  # fmt: skip
    c = part.common
    if c is None or c.ok:
        return fails
    if c.feasible is False:
        who = ", ".join(c.conflicting) or "the modes"
        dt = c.dwell_time
        extra = (
            ""
            if dt is None
            else (f"; dwell-time fallback tau_d > {dt.tau:.4g} s (order 1 only: {dt.note})")
        )
        fails.append(f"switching: no common Lyapunov P over {who} (dual certificate "
                     f"lambda_max {c.certificate_eig:.3g} < 0){extra}")  # fmt: skip
    else:
        fails.append("switching: common Lyapunov P not certified: " + "; ".join(c.reasons))
    return fails


def _dwell_json(dt: lmi.DwellTimeBound | None) -> dict | None:
    if dt is None:
        return None
    return {"tau": num(dt.tau), "mu": num(dt.mu), "rate": num(dt.rate),
            "rates": [num(r) for r in dt.rates], "order": float(dt.order),
            "note": dt.note}  # fmt: skip


def _opt_bool(x) -> bool | None:
    return None if x is None else bool(x)


def _arr(a) -> list | None:
    if a is None:
        return None
    return [[num(v) for v in row] for row in np.atleast_2d(np.asarray(a, dtype=float))]


def switching_json(part: SwitchingPart | None) -> dict | None:
    """The ``switching`` object of ``check.schema.json`` (None for a fixed topology)."""
    if part is None:
        return None
    sw = part.switching
    modes = [{"name": m.name, "edges": [[s, t, w] for s, t, w in m.topology.edges],
              "omega1": _arr(m.analysis.omega1), "unreachable": list(m.analysis.unreachable),
              "omega_max": num(m.analysis.omega_max),
              "min_real_eig": num(m.analysis.min_real_eig)} for m in part.modes]  # fmt: skip
    c = part.common
    common = None if c is None else {
        "ok": bool(c.ok), "feasible": _opt_bool(c.feasible), "P": _arr(c.P), "gamma": num(c.gamma),
        "gamma_upper": num(c.gamma_upper), "margin": num(c.margin),
        "mode_margins": {n: num(v) for n, v in zip(c.names, c.mode_margins, strict=False)},
        "lambda_min_P": num(c.lambda_min_P), "certificate_eig": num(c.certificate_eig),
        "conflicting": list(c.conflicting), "dwell_time": _dwell_json(c.dwell_time),
        "solver": c.solver, "status": c.status, "reasons": list(c.reasons),
        "seconds": num(c.seconds),
    }  # fmt: skip
    rule = None if sw is None else {"dwell": num(sw.dwell), "sequence": sw.sequence,
                                    "seed": int(sw.seed)}  # fmt: skip
    return {"modes": modes, "rule": rule, "common": common, "skip_reason": part.skip_reason}


# ----------------------------------------------------------------------------- per follower
@dataclass(frozen=True)
class FoAudit:
    """The sector LMI of the follower's linear part and the synthesised state feedback."""

    stability: lmi.FoStability
    feedback: lmi.FoStateFeedback


def fo_audit(A: np.ndarray, alpha: float, cache: dict | None = None) -> FoAudit:
    """:func:`lmi.fo_stable` on A and :func:`lmi.fo_state_feedback` on (A, I) at order α.

    ``cache`` maps (A, α) to a result already computed (the example's followers share A).
    """
    key = (np.asarray(A, dtype=float).tobytes(), np.shape(A), float(alpha))
    if cache is not None and key in cache:
        return cache[key]
    n = np.shape(A)[0]
    res = FoAudit(lmi.fo_stable(A, alpha),
                  lmi.fo_state_feedback(A, np.eye(n), alpha, decay=FEEDBACK_DECAY))  # fmt: skip
    if cache is not None:
        cache[key] = res
    return res


def fo_json(audit: FoAudit | None) -> dict | None:
    """One follower's entry of the ``fo_lmi`` object (None when skipped)."""
    if audit is None:
        return None
    s, fb = audit.stability, audit.feedback
    return {
        "stable": _opt_bool(s.stable), "agrees_with_matignon": bool(s.agrees),
        "gamma": num(s.gamma), "gamma_upper": num(s.gamma_upper), "lmi_max_eig": num(s.lmi_max_eig),
        "alpha": float(s.alpha), "solver": s.solver, "reasons": list(s.reasons),
        "feedback": {
            "ok": bool(fb.ok), "feasible": _opt_bool(fb.feasible), "K": _arr(fb.K),
            "margin_deg": num(math.degrees(fb.margin)) if math.isfinite(fb.margin) else num(
                fb.margin), "gain_norm": num(fb.gain_norm), "decay": float(fb.decay),
            "closed_loop_eigenvalues": [[num(z.real), num(z.imag)]
                                        for z in fb.closed_loop_eigenvalues],
            "reasons": list(fb.reasons),
        },
    }  # fmt: skip
