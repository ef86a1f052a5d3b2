"""The typed result tree of :func:`fodesign.check.run_check` and its one JSON serialisation.

The tree holds :mod:`lmi`'s own result objects (``LyapunovCertificate``, ``SdpCrossCheck``,
``LipschitzBound``, ``DelayCheck``, ``FollowerConditions``, ``GainSynthesis``,
``MatignonReport``, ``FouReport``) and the topology analysis of :mod:`fodesign.graph`.
:func:`to_json` is the only place that turns it into the document of
``fodesign/schemas/check.schema.json``; non-finite numbers become ``"inf"``, ``"-inf"``,
``"nan"``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

import lmi
from fodesign.check.json_number import num
from fodesign.graph import Topology, TopologyAnalysis

if TYPE_CHECKING:  # the types are for readers
    from fodesign.check.switching import FoAudit, SwitchingPart

SCHEMA_ID = "fodesign.check/1"
#: The certificates that need Assumption 1 (Ω₁ nonsingular), in the order they are listed.
#: Gains above this are beyond any actuator: the verdict says so beside the ideal gains (18).
ACTUATOR_LIMIT = 1e6

NEEDS_ASSUMPTION1 = ("P", "Omega_M", "xi", "conditions (19)", "ideal gains (18)",
                     "minimal gains")  # fmt: skip


@dataclass(frozen=True)
class NotComputable:
    """A certificate that cannot be computed, and why (e.g. ``"Assumption 1 fails"``)."""

    item: str
    reason: str

    @property
    def text(self) -> str:
        return f"{self.item}: not computable ({self.reason})"


@dataclass(frozen=True)
class Verdict:
    """``ok`` iff no failure; warnings are informational."""

    failures: tuple[str, ...]
    warnings: tuple[str, ...]
    not_computable: tuple[NotComputable, ...] = ()

    @property
    def ok(self) -> bool:
        return not self.failures


@dataclass(frozen=True)
class LyapunovPart:
    """Theorem 1's P (``certificate``; None when Assumption 1 fails) and its SDP cross-check.

    ``sdp`` is None when the cross-check was not run; ``sdp_skip_reason`` then says why.
    """

    certificate: lmi.LyapunovCertificate | None
    sdp: lmi.SdpCrossCheck | None
    sdp_skip_reason: str | None = None
    not_attempted: str | None = None

    @property
    def ok(self) -> bool:
        return self.certificate is not None and self.certificate.ok

    @property
    def P(self) -> np.ndarray | None:  # noqa: N802 - the paper's name
        return None if self.certificate is None else self.certificate.P

    @property
    def reasons(self) -> tuple[str, ...]:
        if self.certificate is None:
            return (self.not_attempted,) if self.not_attempted else ()
        return tuple(self.certificate.reasons)

    @property
    def sdp_agreement(self) -> float | None:
        return None if self.sdp is None else self.sdp.agreement


@dataclass(frozen=True)
class TopologyPart:
    """Lemma 6 / Assumption 1 (``analysis``) and the Lyapunov certificate of Theorem 1."""

    topology: Topology
    analysis: TopologyAnalysis
    lyapunov: LyapunovPart

    @property
    def unreachable(self) -> tuple[str, ...]:
        return tuple(self.analysis.unreachable)


@dataclass(frozen=True)
class FollowerAudit:
    """Every per-follower certificate: Assumption 2 bounds, delays (5), (19), (18), Matignon.

    ``conditions``, ``synthesis`` are None when they cannot be computed (``not_computable``
    says why: Assumption 1 fails, or an unbounded d̄ / τ̄).
    """

    name: str
    rho1: lmi.LipschitzBound  # g_delayed
    rho2: lmi.LipschitzBound  # g_distributed
    delays: lmi.DelayCheck
    a_norm: float
    matignon: lmi.MatignonReport
    conditions: lmi.FollowerConditions | None
    synthesis: lmi.GainSynthesis | None
    not_computable: str | None = None
    #: Sector LMI of A and the synthesised state feedback (None: skipped with --no-sdp).
    fo: FoAudit | None = None

    def bound(self, key: str) -> lmi.LipschitzBound:
        """The bound of ``"g_delayed"`` (ρ₁) or ``"g_distributed"`` (ρ₂)."""
        return {"g_delayed": self.rho1, "g_distributed": self.rho2}[key]


@dataclass(frozen=True)
class TopologyResult:
    """What ``fodesign topology`` computes: the topology part and a verdict."""

    part: TopologyPart
    verdict: Verdict
    #: The common P over several edge lists (``--mode``; None for one list).
    switching: SwitchingPart | None = None


@dataclass(frozen=True)
class CheckResult:
    """What ``fodesign check`` computes for a scenario (see :func:`fodesign.check.run_check`)."""

    scenario_name: str
    scenario_hash: str
    part: TopologyPart
    state_box: np.ndarray
    t_range: tuple[float, float]
    followers: tuple[FollowerAudit, ...]
    fou: lmi.FouReport
    verdict: Verdict
    #: Modes and the common P of a switching topology (None for a fixed graph).
    switching: SwitchingPart | None = None

    def __repr__(self) -> str:
        v = self.verdict
        head = "conditions hold" if v.ok else f"{len(v.failures)} failing"
        return (f"CheckResult({self.scenario_name!r}: {head}, {len(v.warnings)} warnings, "
                f"{len(v.not_computable)} not computable)")  # fmt: skip

    def _repr_html_(self) -> str:
        """A small table for a notebook: the verdict and each failure (at most 10 listed)."""
        from fodesign.document.html import html_table

        v = self.verdict
        rows: list[tuple[str, object]] = [
            ("scenario", self.scenario_name),
            ("verdict", "conditions hold" if v.ok else f"{len(v.failures)} failing"),
        ]
        rows += [("failure", f) for f in v.failures[:10]]
        if len(v.failures) > 10:
            rows.append(("failure", f"... and {len(v.failures) - 10} more"))
        rows += [("warnings", len(v.warnings)),
                 ("not computable", ", ".join(n.item for n in v.not_computable) or "none"),
                 ("followers audited", len(self.followers))]  # fmt: skip
        return html_table(f"CheckResult {self.scenario_name}", rows)

    def follower(self, name: str) -> FollowerAudit:
        """The audit of follower ``name`` (KeyError if there is none)."""
        for f in self.followers:
            if f.name == name:
                return f
        raise KeyError(name)


# ----------------------------------------------------------------------------- JSON
def _arr(a: np.ndarray | None) -> list | None:
    if a is None:
        return None
    return [[num(v) for v in row] for row in np.atleast_2d(np.asarray(a, dtype=float))]


def _topology_json(part: TopologyPart) -> dict:
    topo, an = part.topology, part.analysis
    return {
        "followers": list(topo.followers), "leaders": list(topo.leaders),
        "omega1": _arr(an.omega1), "omega2": _arr(an.omega2), "unreachable": list(an.unreachable),
        "hull_weights": _arr(an.hull_weights), "hull_deviation": num(an.hull_deviation),
        "hull_ok": an.hull_ok, "omega_max": num(an.omega_max),
        "min_real_eig": num(an.min_real_eig), "condition_number": num(an.condition_number),
        "warning": an.warning,
    }  # fmt: skip


def _sdp_json(ly: LyapunovPart) -> dict:
    x = ly.sdp
    if x is None:
        return {"ok": False, "skipped": True, "agreement": None, "reasons": [ly.sdp_skip_reason]}
    return {
        "ok": x.ok, "skipped": x.skipped, "solver": x.solver, "status": x.status,
        "residual": num(x.residual), "lambda_min": num(x.lambda_min),
        "agreement": num(x.agreement), "seconds": x.seconds, "reasons": list(x.reasons),
    }  # fmt: skip


def _lyapunov_json(ly: LyapunovPart) -> dict:
    c = ly.certificate
    if c is None:
        return {"ok": False, "P": None, "residual": None, "reasons": list(ly.reasons),
                "sdp": _sdp_json(ly)}  # fmt: skip
    return {
        "ok": c.ok, "P": _arr(c.P), "residual": num(c.residual), "asymmetry": num(c.asymmetry),
        "lambda_min": num(c.lambda_min), "lambda_max": num(c.lambda_max),
        "cholesky_ok": c.cholesky_ok, "reasons": list(c.reasons), "sdp": _sdp_json(ly),
    }  # fmt: skip


def _range(r: lmi.Range) -> dict:
    return {
        "lower": num(r.lower), "upper": num(r.upper),
        "sampled_lower": num(r.sampled_lower), "sampled_upper": num(r.sampled_upper),
        "rigorous": r.rigorous, "method": r.method, "expression": r.expression,
    }  # fmt: skip


def _bound_json(b: lmi.LipschitzBound) -> dict:
    return {"upper": num(b.upper), "lower": num(b.lower), "converged": b.converged,
            "reason": b.reason, "argmax": [num(v) for v in b.argmax]}  # fmt: skip


def _delays_json(dc: lmi.DelayCheck) -> dict:
    return {
        "delay": _range(dc.delay), "delay_rate": _range(dc.delay_rate),
        "window": _range(dc.window), "window_rate": _range(dc.window_rate),
        "d_bar": num(dc.d_bar), "tau_bar": num(dc.tau_bar), "rigorous": dc.rigorous,
        "violations": [{"kind": v.kind, "quantity": v.quantity, "severity": v.severity,
                        "message": v.message, "value": num(v.value)} for v in dc.violations],
    }  # fmt: skip


def _conditions_json(f: FollowerAudit) -> dict:
    fc = f.conditions
    if fc is None:
        return {"ok": False, "feasible": False, "computable": False,
                "reasons": [f"not computable ({f.not_computable})"], "items": []}  # fmt: skip
    return {
        "ok": fc.ok, "feasible": fc.feasible, "reasons": list(fc.reasons),
        "items": [{"name": c.name, "text": c.text, "lhs": num(c.lhs), "rhs": num(c.rhs),
                   "margin": num(c.margin), "ok": c.ok} for c in fc.conditions],
    }  # fmt: skip


def _synthesis_json(f: FollowerAudit) -> dict:
    gs = f.synthesis
    if gs is None:
        return {"feasible": False, "computable": False,
                "reasons": [f"not computable ({f.not_computable})"]}  # fmt: skip
    return {
        "kappa": [num(v) for v in gs.kappa], "gamma": [num(v) for v in gs.gamma],
        "beta": num(gs.beta), "mu": num(gs.mu), "total": num(gs.total), "feasible": gs.feasible,
        "attained": gs.attained, "method": gs.method, "reasons": list(gs.reasons),
    }  # fmt: skip


def _verdict_json(v: Verdict) -> dict:
    out: dict = {"ok": v.ok, "failures": list(v.failures), "warnings": list(v.warnings)}
    if v.not_computable:
        out["not_computable"] = [{"item": n.item, "reason": n.reason} for n in v.not_computable]
    return out


def to_json(result: CheckResult | TopologyResult) -> dict:
    """The JSON document of a check or topology result (``check.schema.json``)."""
    from fodesign.check.switching import fo_json, switching_json  # it builds on this module

    head = {"schema": SCHEMA_ID}
    body = {"topology": _topology_json(result.part), "lyapunov": _lyapunov_json(
        result.part.lyapunov), "switching": switching_json(result.switching)}  # fmt: skip
    if isinstance(result, TopologyResult):
        return {**head, **body, "verdict": _verdict_json(result.verdict)}
    fol = result.followers
    return {
        **head,
        "scenario": {"name": result.scenario_name, "hash": result.scenario_hash},
        **body,
        "bounds": {
            "state_box": _arr(result.state_box),
            "t_range": list(result.t_range),
            "lipschitz": {
                f.name: {"g_delayed": _bound_json(f.rho1), "g_distributed": _bound_json(f.rho2)}
                for f in fol
            },
        },  # fmt: skip
        "delays": {f.name: _delays_json(f.delays) for f in fol},
        "fou": {
            "ok": result.fou.ok,
            "violations": [
                {"name": v.name, "reason": v.reason, "worst": num(v.worst), "at": num(v.at)}
                for v in result.fou.violations
            ],
        },  # fmt: skip
        "matignon": {
            f.name: {
                "stable": f.matignon.stable,
                "min_margin_deg": num(math.degrees(f.matignon.min_margin)),
                "eigenvalues": [[num(z.real), num(z.imag)] for z in f.matignon.eigenvalues],
            }
            for f in fol
        },  # fmt: skip
        "conditions": {f.name: _conditions_json(f) for f in fol},
        "ideal_gains": {
            f.name: {
                "beta": None if f.conditions is None else num(f.conditions.beta),
                "mu": None if f.conditions is None else num(f.conditions.mu),
                "a_norm": f.a_norm,
            }
            for f in fol
        },  # fmt: skip
        "synthesis": {f.name: _synthesis_json(f) for f in fol},
        "fo_lmi": {f.name: fo_json(f.fo) for f in fol},
        "verdict": _verdict_json(result.verdict),
    }
