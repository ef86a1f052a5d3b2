"""Evaluators of the theory's hypotheses on the example: Lemma 6 / Assumption 1, P > 0,
Assumption 2, and the gains of (18) (with the constants of the region the run visits)."""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np

import lmi
from fodesign.check.result import ACTUATOR_LIMIT
from fodesign.controller_names import PROPOSED
from fodesign.report import paper
from fodesign.report.evaluators import Outcome, _f
from fodesign.scenario.model import Scenario

if TYPE_CHECKING:  # pragma: no cover
    from fodesign.report.claims import ClaimInputs


def lemma6(sc: Scenario, inp: ClaimInputs) -> Outcome:
    """Assumption 1 (every follower reached from a leader) and Lemma 6: Omega1 nonsingular with
    eigenvalues of positive real part, xi = -Omega1^-1 Omega2 row-stochastic and >= 0."""
    an = inp.checks[sc.name].part.analysis
    if an.unreachable:
        return Outcome(len(an.unreachable), "refuted", "Assumption 1 fails: followers "
                       f"{', '.join(an.unreachable)} have no path from a leader")  # fmt: skip
    ev = (f"Assumption 1 holds (every follower reached); min Re λ(Ω₁) = {_f(an.min_real_eig)}, "
          f"cond₂(Ω₁) = {_f(an.condition_number)}; ξ = −Ω₁⁻¹Ω₂ deviates from row-stochastic "
          f"and non-negative by {_f(an.hull_deviation)}")  # fmt: skip
    ok = bool(an.hull_ok) and an.min_real_eig > 0
    return Outcome(an.hull_deviation, "holds" if ok else "refuted", ev)


def p_positive(sc: Scenario, inp: ClaimInputs) -> Outcome:
    """P > 0 (Theorem 1's Lyapunov matrix): the printed P and ours are positive definite."""
    ly = inp.checks[sc.name].part.lyapunov
    printed = float(np.linalg.eigvalsh(np.asarray(paper.P)).min())
    ev = f"min eigenvalue of the printed P = {printed:.4g}"
    if ly.P is None:
        return Outcome(printed, "holds" if printed > 0 else "refuted",
                       ev + "; ours not computable (Assumption 1 fails)")  # fmt: skip
    ours = float(np.linalg.eigvalsh(np.asarray(ly.P, dtype=float)).min())
    ev += f", of our P solving PΩ₁ + Ω₁ᵀP = I = {ours:.4g}"
    return Outcome(min(printed, ours), "holds" if min(printed, ours) > 0 else "refuted", ev)


def assumption2(sc: Scenario, inp: ClaimInputs) -> Outcome:
    """Assumption 2: g_i1, g_i2 Lipschitz on the state box (rigorous upper bounds finite)."""
    chk = inp.checks[sc.name]
    ups = {(f.name, k): float(f.bound(k).upper) for f in chk.followers
           for k in ("g_delayed", "g_distributed")}  # fmt: skip
    lows = {(f.name, k): float(f.bound(k).lower) for f in chk.followers
            for k in ("g_delayed", "g_distributed")}  # fmt: skip
    box = chk.state_box
    where = f"[{_f(float(box[0][0]))}, {_f(float(box[0][1]))}]^{len(box)}"
    bad = [f"{n}.{k}" for (n, k), u in ups.items() if not math.isfinite(u)]
    worst = max(ups.values())
    ev = (f"interval upper bounds of sup ||J|| on {where}: largest {_f(worst)}"
          + (f"; not finite for {', '.join(bad)}" if bad else ""))  # fmt: skip
    if any(math.isinf(v) for v in lows.values()):
        return Outcome("inf", "refuted", ev + "; a sampled Jacobian is unbounded (witness)")
    if bad:
        return Outcome("inf", "not reproduced", ev + ": Lipschitz not certified on the box")
    return Outcome(worst, "holds", ev + " (finite: Lipschitz, however large)")


def _region_rho(sc: Scenario, i: int, region) -> tuple[float, float]:
    """Rigorous rho1, rho2 of follower i on the box the run visited (Assumption 2)."""
    import sympy as sp

    from fodesign.scenario.expr import state_symbols, t

    f = sc.followers[i]
    S = state_symbols("s", sc.n_state)
    parts = {p.constant: p for p in f.plant.lipschitz_parts()}
    out = []
    for const in ("rho1", "rho2"):
        part = parts.get(const)
        exprs = (sp.Integer(0),) * sc.n_state if part is None else part.expressions
        b = lmi.lipschitz_bound(exprs, S, [tuple(r) for r in region],
                                params={t: (0.0, float(sc.simulation.t_end))})  # fmt: skip
        out.append(float(b.upper))
    return out[0], out[1]


def ideal_gains(sc: Scenario, inp: ClaimInputs) -> Outcome:
    """The gains beta_i, mu_i of (18): with the certified rho on the state box and with the rho
    of the region the proposed run visits, against the gains the run used (beta-hat(T))."""
    chk = inp.checks[sc.name]
    fol = [f for f in chk.followers if f.conditions is not None]
    if not fol:
        return Outcome(None, "not checkable", "(18) not computable (Assumption 1 fails or an "
                       "unbounded delay rate)")  # fmt: skip
    box_beta = max(f.conditions.beta for f in fol)
    rec = inp.runs.get((sc.name, PROPOSED, True))
    ev = f"(18) with the certified ρ on the state box: max_i β_i = {_f(box_beta)}"
    if rec is None or not rec["completed"]:
        return Outcome(box_beta, "not reproduced" if box_beta > ACTUATOR_LIMIT else "holds",
                       ev + "; no completed run to compare with")  # fmt: skip
    m, ctrl, om = rec["metrics"], sc.controller, chk.part.analysis.omega_max
    region_beta, used = [], m.get("beta_final") or []
    for i, f in enumerate(chk.followers):
        r1, r2 = _region_rho(sc, i, m["state_range"])
        b, _ = lmi.ideal_gains(
            a_norm=f.a_norm,
            rho1=r1,
            rho2=r2,
            tau_bar=f.delays.tau_bar,
            omega_max=om,
            eps1=float(ctrl.eps1[i]),
            eps2=float(ctrl.eps2[i]),
            kappa=ctrl.kappa[i].tolist(),
            gamma=ctrl.gamma[i, :2].tolist(),
        )
        region_beta.append(b)
    rb = max(region_beta)
    ok = bool(used) and all(u >= b for u, b in zip(used, region_beta, strict=True))
    ev += (f"; with ρ on the visited region {m['state_range']}: max_i β_i = {_f(rb)}; the run's "
           f"β̂_i(T) = {', '.join(_f(u) for u in used)}: (18) "
           + ("satisfied" if ok else "not satisfied") + " by the used gains"
           + (f"; {_f(box_beta)} is beyond any actuator (> {ACTUATOR_LIMIT:g})"
              if box_beta > ACTUATOR_LIMIT else "") + "; rule: holds iff β̂_i(T) >= β_i for "
           "every follower with the visited-region ρ")  # fmt: skip
    return Outcome(rb, "holds" if ok else "not reproduced", ev)
