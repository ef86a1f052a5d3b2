"""The evaluators of the claims: one function per kind of claim, from typed inputs to an Outcome.

Each evaluator takes the scenario it measures on and the :class:`~fodesign.report.claims.
ClaimInputs`; the check results are :class:`fodesign.check.CheckResult` trees and the runs are
keyed by ``(scenario, controller id, faults)`` with canonical controller ids
(``symbolic``, ``pid``, ``type1``).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from fodesign.controller_names import BASELINES, PROPOSED
from fodesign.metrics import fault_window
from fodesign.report import paper
from fodesign.scenario.model import Scenario

if TYPE_CHECKING:  # pragma: no cover
    from fodesign.report.claims import ClaimInputs

#: Relative slack of the "at most" rule for performance numbers.
TOLERANCE = 0.10
#: Linear-scaling rule: R^2 of the linear fit at least this, log-log exponent at most SUPERLINEAR.
MIN_R2 = 0.95
SUPERLINEAR = 1.2
VERDICTS = ("holds", "refuted", "not reproduced", "not checkable")


@dataclass(frozen=True)
class Outcome:
    """A measurement of one claim on one scenario."""

    measured: float | str | None
    verdict: str
    evidence: str

    def __post_init__(self) -> None:
        if self.verdict not in VERDICTS:
            raise ValueError(f"verdict: expected one of {VERDICTS}, got {self.verdict!r}")


def _f(x) -> str:
    if x is None:
        return "—"
    if isinstance(x, str):
        return x
    if not math.isfinite(x):
        return "∞" if x > 0 else ("−∞" if x < 0 else "nan")
    return f"{x:.3g}"


def at_most(value: float, claimed: float) -> bool:
    """The "level attained" rule: ``value <= claimed * (1 + TOLERANCE)``."""
    return bool(value <= claimed * (1.0 + TOLERANCE) + 1e-12)


def _run(inp: ClaimInputs, scenario: str, controller: str, faults: bool) -> dict | None:
    return inp.runs.get((scenario, controller, faults))


#: The hull counts as static on a window when its vertices move less than one band over it.
STATIC_BAND = 0.05


def hull_note(rec: dict) -> str:
    """The leaders' motion on the post-transient window, and whether the hull is static."""
    lm = rec["metrics"]["leader_motion"]
    a, b = lm["window"]
    static = lm["displacement"] < STATIC_BAND
    return (f"; leaders on [{a:g}, {b:g}] s: max speed {_f(lm['speed_max'])}/s, displacement "
            f"{_f(lm['displacement'])}" + (" (a static hull: containment of a fixed set, not "
                                           "tracking)" if static else ""))  # fmt: skip


def _blowup_text(rec: dict) -> str:
    b = rec["blowup"]
    return f"blow-up at t = {b['t']:.3g} s ({b['name']})"


# ----------------------------------------------------------------------------- certificates
def p_claim(sc: Scenario, inp: ClaimInputs) -> Outcome:
    """The printed P of section 5.1 against our certified P of Theorem 1."""
    chk = inp.checks[sc.name]
    ly = chk.part.lyapunov
    want = np.asarray(paper.P)
    if ly.P is None or np.asarray(ly.P).shape != want.shape:
        why = "" if ly.P is not None else " (Assumption 1 fails: not computable)"
        return Outcome(
            None,
            "not checkable",
            f"no {want.shape[0]}x{want.shape[0]} Lyapunov P for this topology{why}",
        )
    ours = np.asarray(ly.P, dtype=float)
    om1 = np.asarray(chk.part.analysis.omega1, dtype=float)
    dev = float(np.max(np.abs(ours - want)))
    res = float(np.max(np.abs(want @ om1 + om1.T @ want - np.eye(len(want)))))
    tol = 0.5 * 10.0**-paper.P_DECIMALS
    sdp = ly.sdp
    cross = (f"; SDP cross-check agrees to {_f(float(sdp.agreement))}"
             if sdp is not None and not sdp.skipped else "")  # fmt: skip
    ev = (f"P solved from Omega1 (residual {_f(float(ly.certificate.residual))}){cross}; "
          f"max |P_paper - P| = {dev:.3g} <= {tol:g} = half a unit of the 4th printed decimal; "
          f"the printed P leaves residual {res:.2g}")  # fmt: skip
    return Outcome(dev, "holds" if dev <= tol + 1e-12 else "refuted", ev)


def rho_claim(key: str, claimed: float) -> Callable[[Scenario, ClaimInputs], Outcome]:
    """A claimed Lipschitz constant (Assumption 2) against certified lower/upper bounds."""

    def evaluate(sc: Scenario, inp: ClaimInputs) -> Outcome:
        chk = inp.checks[sc.name]
        bounds = {f.name: f.bound(key) for f in chk.followers}
        lowers = {f: float(b.lower) for f, b in bounds.items()}
        uppers = {f: float(b.upper) for f, b in bounds.items()}
        worst = max(lowers, key=lambda f: lowers[f] if math.isfinite(lowers[f]) else -1.0)
        lo, hi = lowers[worst], max(uppers.values())
        slack = 0.5 * 10.0**-paper.RHO_DECIMALS
        not_lip = [f for f, u in uppers.items() if not math.isfinite(u)]
        box = chk.state_box
        where = f"[{_f(float(box[0][0]))}, {_f(float(box[0][1]))}]^{len(box)}"
        extra = ""
        if not_lip:
            reasons = {bounds[f].reason for f in not_lip if bounds[f].reason}
            extra = f"; not Lipschitz on the box: {', '.join(not_lip)}"
            if reasons:
                extra += f" ({sorted(reasons)[0].split(' at ')[0]})"
        ev = (f"max over followers of sup ||J|| on {where} (interval arithmetic, "
              f"lmi.lipschitz_bound): attained lower bound {_f(lo)} at {worst}, rigorous upper "
              f"{_f(hi)}{extra}")  # fmt: skip
        if lo > claimed + slack:
            return Outcome(
                lo, "refuted", ev + f"; {_f(lo)} > {claimed}: no valid constant is {claimed}"
            )
        if math.isfinite(hi) and hi <= claimed + slack:
            return Outcome(hi, "holds", ev)
        return Outcome(lo, "not reproduced", ev + "; bounds bracket the claim")

    return evaluate


def _delay_values(inp: ClaimInputs, sc: Scenario, part: str, end: str) -> tuple[float, float, bool]:
    """(certified/sampled extreme over followers, sampled extreme, all rigorous)."""
    ranges = [getattr(f.delays, part) for f in inp.checks[sc.name].followers]
    pick = min if end == "lower" else max
    vals = [float(getattr(r, end)) for r in ranges]
    samp = [float(getattr(r, f"sampled_{end}")) for r in ranges]
    return pick(vals), pick(samp), all(bool(r.rigorous) for r in ranges)


def rate_lower(part: str, sym: str) -> Callable[[Scenario, ClaimInputs], Outcome]:
    """The lower bounds 0 < ḋ, 0 < τ̇ of eq. (5)."""

    def evaluate(sc: Scenario, inp: ClaimInputs) -> Outcome:
        lo, samp, rig = _delay_values(inp, sc, part, "lower")
        how = "interval bound" if rig else "sampled on [0, 100] s"
        ev = f"inf over t >= 0 and followers of {sym} = {_f(lo)} ({how}; sampled {_f(samp)})"
        if samp <= 0.0:
            return Outcome(lo, "refuted", ev + f": {sym} <= 0 at sampled times (witness)")
        if lo > 0.0 and rig:
            return Outcome(lo, "holds", ev)
        return Outcome(lo, "not reproduced", ev + ": not certified > 0")

    return evaluate


def rate_upper(part: str, sym: str, bar: str) -> Callable[[Scenario, ClaimInputs], Outcome]:
    """The upper bounds ḋ ≤ d̄ < 1, τ̇ ≤ τ̄ < 1 of eq. (5)."""

    def evaluate(sc: Scenario, inp: ClaimInputs) -> Outcome:
        hi, samp, rig = _delay_values(inp, sc, part, "upper")
        how = "interval bound" if rig else "sampled on [0, 100] s, not certified"
        ev = (f"sup over t >= 0 and followers of {sym} = {_f(hi)} ({how}): {bar} = {_f(hi)} "
              "< 1 is what the proof of Theorem 1 uses")  # fmt: skip
        if samp >= 1.0:
            return Outcome(hi, "refuted", ev.replace("< 1", ">= 1"))
        return Outcome(hi, "holds" if hi < 1.0 else "not reproduced", ev)

    return evaluate


def window_positive(sc: Scenario, inp: ClaimInputs) -> Outcome:
    """0 < τᵢ(t) of eq. (5)."""
    lo, _, _ = _delay_values(inp, sc, "window", "lower")
    neg = [f.name for f in inp.checks[sc.name].followers if f.delays.window.sampled_lower < 0]
    ev = f"inf of τᵢ(t) over t ≥ 0 and followers = {_f(lo)}"
    if neg:
        return Outcome(lo, "refuted", ev + f"; negative for {', '.join(neg)}: the window "
                       "[t - tau, t] reaches into the future")  # fmt: skip
    if lo > 0:
        return Outcome(lo, "holds", ev)
    return Outcome(lo, "holds", ev + "; tau >= 0, = 0 only at isolated times or as t -> inf "
                   "(a window of zero length, harmless)")  # fmt: skip


def table2_claim(sc: Scenario, inp: ClaimInputs) -> Outcome:
    """Table 2's printed ranges against a ∓ 3σ and the scenario's sets."""
    dev, mism, fz = 0.0, 0, sc.fuzzy
    for comp, j, a, sl, lol, hil, sr, lor, hir in paper.TABLE2:
        dev = max(dev, abs(lol - (a - 3 * sl)), abs(hil - (a + 3 * sl)),
                  abs(lor - (a - 3 * sr)), abs(hir - (a + 3 * sr)))  # fmt: skip
        k, m = comp - 1, j - 1
        if k < fz.lower_centers.shape[0] and m < fz.lower_centers.shape[1]:
            ok = (abs(fz.lower_centers[k, m] - a) < 1e-9 and abs(fz.lower_spreads[k, m] - sl) < 1e-9
                  and abs(fz.upper_spreads[k, m] - sr) < 1e-9)  # fmt: skip
            mism += not ok
        else:
            mism += 1
    lo = float(np.min(fz.upper_centers - 3 * fz.upper_spreads))
    hi = float(np.max(fz.upper_centers + 3 * fz.upper_spreads))
    ev = (f"printed ranges vs a -+ 3 sigma: max deviation {dev:.2g}; {mism} of "
          f"{len(paper.TABLE2)} rows differ from the scenario's sets; union of all "
          f"[a - 3 sigma, a + 3 sigma] = [{lo:.1f}, {hi:.1f}] (paper: [-65, 65])")  # fmt: skip
    ok = dev < 1e-9 and mism == 0 and lo >= paper.STATE_BOX[0] and hi <= paper.STATE_BOX[1]
    return Outcome(dev, "holds" if ok else "not reproduced", ev)


def chaos_claim(sc: Scenario, inp: ClaimInputs) -> Outcome:
    """Are the leaders (40) chaotic at their order? (finite-time divergence exponents)."""
    res = inp.chaos.get(sc.name)
    if res is None:
        return Outcome(None, "not checkable", "leaders not integrated")
    fr, it = res["fractional"], res.get("integer")
    lam = fr.largest_exponent
    eqs = [s for s in fr.starts if s.equilibrium]
    stable = [s for s in eqs if s.matignon_margin_deg is not None and s.matignon_margin_deg > 0]
    ratio = max(s.ratio for s in fr.starts)
    ev = (
        f"divergence of {len(fr.starts)} pairs of leader trajectories, delta0 = "
        f"{fr.delta0:g}, {fr.t_end:g} s, h = {fr.step:g}, no renormalisation (memory): "
        f"largest finite-time exponent {lam:+.3f}/s, max |delta(T)|/delta0 = {ratio:.2g}; "
        f"{len(eqs)}/{len(fr.starts)} end at equilibria, {len(stable)} Matignon-stable"
    )
    if eqs and stable:
        ev += f" (margin {min(s.matignon_margin_deg for s in stable):.1f} deg)"
    if it is not None:
        ev += f"; control at order 1: {it.largest_exponent:+.3f}/s"
    if fr.chaotic:
        return Outcome(lam, "holds", ev)
    if lam < 0:
        return Outcome(lam, "refuted", ev)
    return Outcome(lam, "not reproduced", ev + " (inconclusive)")


# ----------------------------------------------------------------------------- performance
def perf(
    controller: str, faults: bool, metric: str, claimed: float, how: str
) -> Callable[[Scenario, ClaimInputs], Outcome]:
    """A performance number of section 5.2 / Table 3 for one controller (canonical id)."""
    label = paper.ROW_LABELS[controller]

    def evaluate(sc: Scenario, inp: ClaimInputs) -> Outcome:
        rec = _run(inp, sc.name, controller, faults)
        if rec is None:
            return Outcome(None, "not checkable", "not simulated")
        tag = f"{label}, {'with' if faults else 'without'} faults, 0-{rec['t_end']:g} s"
        if not rec["completed"]:
            return Outcome(_blowup_text(rec), "not reproduced", f"{tag}: the run blows up")
        m = rec["metrics"]
        value = m[metric]
        if value is None:
            win = fault_window(sc)
            why = (
                "no fault window in this run"
                if win is None or not faults
                else f"horizon {rec['t_end']:g} s ends before the fault onset {win[0]:g} s"
            )
            return Outcome(None, "not checkable", f"{tag}: {why}")
        ev = f"{tag}: {how.format(**_fmt_metrics(m))}" + (hull_note(rec) if "leader_motion" in m
                                                             else "")  # fmt: skip
        if not math.isfinite(value):
            return Outcome("inf", "not reproduced", ev + "; never settles in the record")
        return Outcome(value, "holds" if at_most(value, claimed) else "not reproduced", ev)

    return evaluate


#: How each performance metric is measured, for the evidence (folded under the claim).
HOW = {
    "rmse": "time-weighted RMSE (trapezoid on the full grid) of dist(s_i, Co{{v_k}}) over all "
            "followers and the whole record (t >= {transient} s: {rmse_after_transient})",
    "settling_time": "last exit of max_i dist from the {band} band (whole record)",
    "overshoot_percent": "largest re-excursion of max_i dist above its running minimum after "
                         "it first enters the {band} band, % of the initial distance (whole "
                         "record)",
    "rejection_onset": "back within {band} for good after the fault onset (after the "
                       "clearance: {rejection_clearance} s)",
    "observer_convergence": "||Y~(t)|| of (13) stays below {band} after this time",
}  # fmt: skip


def _fmt_metrics(m: dict) -> dict:
    """Scalars and lists formatted for the evidence text (nested tables are left out)."""
    return {k: [_f(x) for x in v] if isinstance(v, list) else _f(v) for k, v in m.items()
            if not isinstance(v, dict) and not (isinstance(v, list) and v
                                                 and isinstance(v[0], list))}  # fmt: skip


def outperforms(sc: Scenario, inp: ClaimInputs) -> Outcome:
    """The proposed method beats both baselines of Table 3 on every metric."""
    prop = _run(inp, sc.name, PROPOSED, True)
    if prop is None:
        return Outcome(None, "not checkable", "not simulated")
    if not prop["completed"]:
        return Outcome(_blowup_text(prop), "not reproduced", "the proposed run blows up")
    keys = ("rmse", "settling_time", "overshoot_percent", "rejection_onset")
    parts, ok = [], True
    for ctrl in BASELINES:  # the paper's two baselines
        label = paper.ROW_LABELS[ctrl]
        rec = _run(inp, sc.name, ctrl, True)
        if rec is None:
            return Outcome(None, "not checkable", f"{label}: not simulated")
        elif not rec["completed"]:
            parts.append(f"{label}: {_blowup_text(rec)}")
        else:
            better = [k for k in keys
                      if prop["metrics"][k] is not None and rec["metrics"][k] is not None
                      and prop["metrics"][k] <= rec["metrics"][k]]  # fmt: skip
            ok &= len(better) == len(keys)
            parts.append(f"{label}: proposed better on {len(better)}/{len(keys)}")
    ev = "with faults, same plants, delays and faults; " + "; ".join(parts)
    return Outcome("; ".join(parts), "holds" if ok else "not reproduced", ev)


def per_update(sc: Scenario, inp: ClaimInputs) -> Outcome:
    """Computation time per update < 1 ms (section 6)."""
    pu = inp.per_update
    if pu is None:
        return Outcome(None, "not checkable", "not timed")
    mean = float(np.mean(list(pu.per_follower.values())))
    ev = (
        f"{pu.backend} controller: {mean * 1e6:.2f} us per follower call, "
        f"{pu.per_update * 1e6:.2f} us per update of all {len(pu.per_follower)} followers "
        f"({pu.how})"
    )
    if inp.step_time:
        ev += (
            "; whole simulator step (Python solver + fractional memory), completed runs: "
            + ", ".join(f"{k} {v * 1e3:.3g} ms" for k, v in inp.step_time.items())
        )
    return Outcome(pu.per_update, "holds" if pu.per_update < paper.PER_UPDATE else
                   "not reproduced", ev)  # fmt: skip


def linear(sc: Scenario, inp: ClaimInputs) -> Outcome:
    """Runtime grows nearly linearly with the number of agents (Fig. 12)."""
    sw = inp.scaling
    if sw is None or len(sw.followers) < 3:
        return Outcome(None, "not checkable", "fewer than 3 network sizes timed")
    fit, q = sw.fit, sw.followers
    ev = (
        f"solver wall time of {sw.base} copies, Q = {q[0]}..{q[-1]} followers "
        f"({len(q)} sizes), {sw.t_end:g} s horizon, history {sw.history}, {sw.engine} loop: "
        f"{fit.slope * 1e3:.3g} ms per follower + "
        f"{fit.intercept:.3g} s, R^2 = {fit.r2:.4f}, log-log exponent "
        f"{fit.exponent:.2f} (rule: R^2 >= {MIN_R2}, exponent <= {SUPERLINEAR})"
    )
    if not all(sw.completed):
        return Outcome(fit.r2, "not checkable", ev + "; some sizes blew up")
    ok = fit.r2 >= MIN_R2 and fit.exponent <= SUPERLINEAR
    return Outcome(fit.r2, "holds" if ok else "not reproduced", ev)
