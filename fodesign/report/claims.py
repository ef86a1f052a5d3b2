"""Every numerical claim of the paper, with our measurement and a verdict.

Verdicts
--------
``holds``
    The measurement supports the claim (rule per claim below).
``refuted``
    A measurement contradicts the claim itself: a certified bound or a concrete witness
    (e.g. a Lipschitz *lower* bound above the claimed constant, a delay that is negative).
``not reproduced``
    Our runs do not show it: the faithful scenario blows up, or our value is worse than the
    paper's. Simulation results depend on choices the paper does not give (initial states,
    adaptation gains: NOTATION 9-10), so a worse number is never called ``refuted``.
``not checkable``
    The report has nothing to measure it on (e.g. the horizon ends before the fault).

Performance numbers (RMSE, settling, overshoot, rejection and convergence times) are read as
levels attained: ``holds`` iff our value <= the paper's x (1 + :data:`TOLERANCE`).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from fodesign.report import paper
from fodesign.report.run import fault_window
from fodesign.scenario.model import Scenario

VERDICTS = ("holds", "refuted", "not reproduced", "not checkable")
#: Relative slack of the "at most" rule for performance numbers.
TOLERANCE = 0.10
#: Linear-scaling rule: R^2 of the linear fit at least this, log-log exponent at most SUPERLINEAR.
MIN_R2 = 0.95
SUPERLINEAR = 1.2


@dataclass(frozen=True)
class Outcome:
    """A measurement of one claim on one scenario."""

    measured: float | str | None
    verdict: str
    evidence: str

    def __post_init__(self) -> None:
        if self.verdict not in VERDICTS:
            raise ValueError(f"verdict: expected one of {VERDICTS}, got {self.verdict!r}")


@dataclass(frozen=True)
class Claim:
    """One claim: the paper's statement and value, our measurement, the verdict."""

    id: str
    section: str
    claim: str
    paper: float | str
    unit: str
    rule: str
    measured: float | str | None
    verdict: str
    evidence: str
    scenario: str
    repaired: dict | None = None

    def as_dict(self) -> dict:
        return {
            "id": self.id, "section": self.section, "claim": self.claim, "paper": self.paper,
            "unit": self.unit, "rule": self.rule, "measured": self.measured,
            "verdict": self.verdict, "evidence": self.evidence, "scenario": self.scenario,
            "repaired": self.repaired,
        }  # fmt: skip


@dataclass(frozen=True, eq=False)
class ClaimInputs:
    """Everything the claims are measured on."""

    subject: Scenario
    companion: Scenario | None
    checks: dict  # scenario name -> run_check result
    runs: dict  # RunSpec.key -> run record (fodesign.report.run.execute)
    chaos: dict  # scenario name -> {"fractional": DivergenceResult, "integer": ... | None}
    per_update: dict | None
    scaling: dict | None
    step_time: dict = field(default_factory=dict)  # scenario name -> solver s per step


# ----------------------------------------------------------------------------- helpers
def _f(x: float) -> str:
    if x is None:
        return "—"
    if isinstance(x, str):
        return x
    if not math.isfinite(x):
        return "∞" if x > 0 else ("−∞" if x < 0 else "nan")
    return f"{x:.3g}"


def _num(x) -> float:
    """A check-result number (may be the strings "inf", "nan") as a float."""
    if x is None:
        return math.nan
    return float(x)


def at_most(value: float, claimed: float) -> bool:
    """The "level attained" rule: ``value <= claimed * (1 + TOLERANCE)``."""
    return bool(value <= claimed * (1.0 + TOLERANCE) + 1e-12)


def _run(inp: ClaimInputs, scenario: str, controller: str, faults: bool) -> dict | None:
    return inp.runs.get(f"{scenario}/{controller}/{'faults' if faults else 'no-faults'}")


def _blowup_text(rec: dict) -> str:
    b = rec["blowup"]
    return f"blow-up at t = {b['t']:.3g} s ({b['name']})"


# ----------------------------------------------------------------------------- evaluators
def _p_claim(sc: Scenario, inp: ClaimInputs) -> Outcome:
    lyap = inp.checks[sc.name]["lyapunov"]
    ours = lyap.get("P")
    want = np.asarray(paper.P)
    if ours is None or np.asarray(ours).shape != want.shape:
        return Outcome(
            None,
            "not checkable",
            f"no {want.shape[0]}x{want.shape[0]} Lyapunov P for this topology",
        )
    ours = np.asarray(ours, dtype=float)
    om1 = np.asarray(inp.checks[sc.name]["topology"]["omega1"], dtype=float)
    dev = float(np.max(np.abs(ours - want)))
    res = float(np.max(np.abs(want @ om1 + om1.T @ want - np.eye(len(want)))))
    tol = 0.5 * 10.0**-paper.P_DECIMALS
    sdp = lyap.get("sdp", {})
    cross = (f"; SDP cross-check agrees to {_f(_num(sdp.get('agreement')))}"
             if sdp and not sdp.get("skipped") else "")  # fmt: skip
    ev = (f"P solved from Omega1 (residual {_f(_num(lyap['residual']))}){cross}; "
          f"max |P_paper - P| = {dev:.3g} <= {tol:g} = half a unit of the 4th printed decimal; "
          f"the printed P leaves residual {res:.2g}")  # fmt: skip
    return Outcome(dev, "holds" if dev <= tol + 1e-12 else "refuted", ev)


def _rho_claim(key: str, claimed: float) -> Callable[[Scenario, ClaimInputs], Outcome]:
    def evaluate(sc: Scenario, inp: ClaimInputs) -> Outcome:
        chk = inp.checks[sc.name]["bounds"]
        box = chk["state_box"]
        lips = chk["lipschitz"]
        lowers = {f: _num(v[key]["lower"]) for f, v in lips.items()}
        uppers = {f: _num(v[key]["upper"]) for f, v in lips.items()}
        worst = max(lowers, key=lambda f: lowers[f] if math.isfinite(lowers[f]) else -1.0)
        lo = lowers[worst]
        hi = max(uppers.values())
        slack = 0.5 * 10.0**-paper.RHO_DECIMALS
        not_lip = [f for f, u in uppers.items() if not math.isfinite(u)]
        lo_box, hi_box = box[0][0], box[0][1]
        where = f"[{_f(lo_box)}, {_f(hi_box)}]^{len(box)}"
        extra = ""
        if not_lip:
            reasons = {lips[f][key]["reason"] for f in not_lip if lips[f][key]["reason"]}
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
    """(certified/ sampled extreme over followers, sampled extreme, all rigorous)."""
    d = inp.checks[sc.name]["delays"]
    pick = min if end == "lower" else max
    vals = [_num(v[part][end]) for v in d.values()]
    samp = [_num(v[part][f"sampled_{end}"]) for v in d.values()]
    rig = all(bool(v[part]["rigorous"]) for v in d.values())
    return pick(vals), pick(samp), rig


def _rate_lower(part: str, sym: str) -> Callable[[Scenario, ClaimInputs], Outcome]:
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


def _rate_upper(part: str, sym: str, bar: str) -> Callable[[Scenario, ClaimInputs], Outcome]:
    def evaluate(sc: Scenario, inp: ClaimInputs) -> Outcome:
        hi, samp, rig = _delay_values(inp, sc, part, "upper")
        how = "interval bound" if rig else "sampled on [0, 100] s, not certified"
        ev = (f"sup over t >= 0 and followers of {sym} = {_f(hi)} ({how}): {bar} = {_f(hi)} "
              "< 1 is what the proof of Theorem 1 uses")  # fmt: skip
        if samp >= 1.0:
            return Outcome(hi, "refuted", ev.replace("< 1", ">= 1"))
        return Outcome(hi, "holds" if hi < 1.0 else "not reproduced", ev)

    return evaluate


def _window_positive(sc: Scenario, inp: ClaimInputs) -> Outcome:
    lo, samp, rig = _delay_values(inp, sc, "window", "lower")
    d = inp.checks[sc.name]["delays"]
    neg = [f for f, v in d.items() if _num(v["window"]["sampled_lower"]) < 0]
    ev = f"inf of τᵢ(t) over t ≥ 0 and followers = {_f(lo)}"
    if neg:
        return Outcome(
            lo,
            "refuted",
            ev + f"; negative for {', '.join(neg)}: the window "
            "[t - tau, t] reaches into the future",
        )
    if lo > 0:
        return Outcome(lo, "holds", ev)
    return Outcome(
        lo,
        "holds",
        ev + "; tau >= 0, = 0 only at isolated times or as t -> inf "
        "(a window of zero length, harmless)",
    )


def _table2_claim(sc: Scenario, inp: ClaimInputs) -> Outcome:
    dev = 0.0
    mism = 0
    fz = sc.fuzzy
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


def _chaos_claim(sc: Scenario, inp: ClaimInputs) -> Outcome:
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


def _perf(controller: str, faults: bool, metric: str, claimed: float, how: str):
    def evaluate(sc: Scenario, inp: ClaimInputs) -> Outcome:
        rec = _run(inp, sc.name, controller, faults)
        if rec is None:
            return Outcome(None, "not checkable", "not simulated")
        tag = f"{controller}, {'with' if faults else 'without'} faults, 0-{rec['t_end']:g} s"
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
        ev = f"{tag}: {how.format(**_fmt_metrics(m))}"
        if not math.isfinite(value):
            return Outcome("inf", "not reproduced", ev + "; never settles in the record")
        return Outcome(value, "holds" if at_most(value, claimed) else "not reproduced", ev)

    return evaluate


_HOW = {
    "rmse": "RMSE of dist(s_i, Co{{v_k}}) over all followers and the whole record "
            "(t >= {transient} s: {rmse_after_transient})",
    "settling_time": "max_i dist stays within {band} after this time (record "
                     "[{settling_segment[0]}, {settling_segment[1]}] s)",
    "overshoot_percent": "largest return above the {band} band after first entry, % of the "
                         "initial error",
    "rejection_onset": "back within {band} for good after the fault onset (after the "
                       "clearance: {rejection_clearance} s)",
    "observer_convergence": "||Y~(t)|| of (13) stays below {band} after this time",
}  # fmt: skip


def _fmt_metrics(m: dict) -> dict:
    return {k: [_f(x) for x in v] if isinstance(v, list) else _f(v) for k, v in m.items()}


def _degradation(sc: Scenario, inp: ClaimInputs) -> Outcome:
    a, b = _run(inp, sc.name, "proposed", False), _run(inp, sc.name, "proposed", True)
    if a is None or b is None:
        return Outcome(None, "not checkable", "not simulated")
    if not (a["completed"] and b["completed"]):
        bad = a if not a["completed"] else b
        return Outcome(_blowup_text(bad), "not reproduced", "the proposed run blows up")
    if b["metrics"]["fault_window"] is None:
        return Outcome(None, "not checkable", "the horizon ends before the fault onset")
    ma, mb = a["metrics"], b["metrics"]
    parts, worse = [], 0
    for key, label in (("rmse", "RMSE"), ("settling_time", "settling"),
                       ("overshoot_percent", "overshoot")):  # fmt: skip
        va, vb = ma[key], mb[key]
        parts.append(f"{label} {_f(va)} -> {_f(vb)}")
        worse += bool(vb > va * (1 + 1e-3) + 1e-9)
    ev = ("proposed without -> with faults: " + ", ".join(parts)
          + f" (faults act on [{mb['fault_window'][0]:g}, {mb['fault_window'][1]:g}] s; settling "
          "and overshoot are measured before the onset)")  # fmt: skip
    measured = f"{worse} of 3 increase"
    return Outcome(measured, "holds" if worse == 3 else "not reproduced", ev)


def _outperforms(sc: Scenario, inp: ClaimInputs) -> Outcome:
    prop = _run(inp, sc.name, "proposed", True)
    if prop is None:
        return Outcome(None, "not checkable", "not simulated")
    if not prop["completed"]:
        return Outcome(_blowup_text(prop), "not reproduced", "the proposed run blows up")
    keys = ("rmse", "settling_time", "overshoot_percent", "rejection_onset")
    parts, ok = [], True
    for ctrl in ("PID", "type-1 fuzzy"):
        rec = _run(inp, sc.name, ctrl, True)
        if rec is None:
            ok = False
            parts.append(f"{ctrl}: not simulated")
        elif not rec["completed"]:
            parts.append(f"{ctrl}: {_blowup_text(rec)}")
        else:
            better = [k for k in keys
                      if prop["metrics"][k] is not None and rec["metrics"][k] is not None
                      and prop["metrics"][k] <= rec["metrics"][k]]  # fmt: skip
            ok &= len(better) == len(keys)
            parts.append(f"{ctrl}: proposed better on {len(better)}/{len(keys)}")
    ev = "with faults, same plants, delays and faults; " + "; ".join(parts)
    return Outcome("; ".join(parts), "holds" if ok else "not reproduced", ev)


def _per_update(sc: Scenario, inp: ClaimInputs) -> Outcome:
    pu = inp.per_update
    if pu is None:
        return Outcome(None, "not checkable", "not timed")
    per = pu["per_follower"]
    mean = float(np.mean(list(per.values())))
    ev = (
        f"{pu['backend']} controller: {mean * 1e6:.2f} us per follower call, "
        f"{pu['per_update'] * 1e6:.2f} us per update of all {len(per)} followers ({pu['how']})"
    )
    if inp.step_time:
        ev += (
            "; whole simulator step (Python solver + fractional memory), completed runs: "
            + ", ".join(f"{k} {v * 1e3:.3g} ms" for k, v in inp.step_time.items())
        )
    return Outcome(pu["per_update"], "holds" if pu["per_update"] < paper.PER_UPDATE else
                   "not reproduced", ev)  # fmt: skip


def _linear(sc: Scenario, inp: ClaimInputs) -> Outcome:
    sw = inp.scaling
    if sw is None or len(sw["followers"]) < 3:
        return Outcome(None, "not checkable", "fewer than 3 network sizes timed")
    fit = sw["fit"]
    q = sw["followers"]
    ev = (
        f"solver wall time of {sw['base']} copies, Q = {q[0]}..{q[-1]} followers, "
        f"{sw['t_end']:g} s horizon: {fit['slope'] * 1e3:.3g} ms per follower + "
        f"{fit['intercept']:.3g} s, R^2 = {fit['r2']:.4f}, log-log exponent "
        f"{fit['exponent']:.2f} (rule: R^2 >= {MIN_R2}, exponent <= {SUPERLINEAR})"
    )
    if not all(sw["completed"]):
        return Outcome(fit["r2"], "not checkable", ev + "; some sizes blew up")
    ok = fit["r2"] >= MIN_R2 and fit["exponent"] <= SUPERLINEAR
    return Outcome(fit["r2"], "holds" if ok else "not reproduced", ev)


# ----------------------------------------------------------------------------- the claim list
#: (id, section, statement, paper value, unit, rule, evaluator, depends on the scenario)
def _specs() -> list[tuple]:
    t3 = paper.TABLE3
    ff, fy = paper.FAULT_FREE, paper.FAULTY
    specs = [
        ("P", "5.1", "P solves PΩ₁ + Ω₁ᵀP = I (printed to 4 decimals)",
         "printed 5x5 P", "", "max |P_paper - P| <= 5e-5", _p_claim, True),
        ("rho1", "5.1", "Lipschitz constant of g_i1 on [−65, 65]³: ρ₁ ≈ 122.4",
         paper.RHO1, "", "refuted if a lower bound > claim", _rho_claim("g_delayed", paper.RHO1),
         True),
        ("rho2", "5.1", "Lipschitz constant of g_i2 on [−65, 65]³: ρ₂ ≈ 148.7",
         paper.RHO2, "", "refuted if a lower bound > claim",
         _rho_claim("g_distributed", paper.RHO2), True),
        ("delay_rate_lower", "3, eq. (5)", "0 < ḋᵢ(t): the discrete delays increase",
         "> 0", "1", "refuted if a sampled value <= 0", _rate_lower("delay_rate", "ḋᵢ"), True),
        ("delay_rate_upper", "3, eq. (5)", "ḋᵢ(t) ≤ d̄ᵢ < 1", "< 1", "1",
         "holds if sup < 1", _rate_upper("delay_rate", "ḋᵢ", "d̄"), True),
        ("window_rate_lower", "3, eq. (5)", "0 < τ̇ᵢ(t): the distributed-delay windows grow",
         "> 0", "1", "refuted if a sampled value <= 0", _rate_lower("window_rate", "τ̇ᵢ"),
         True),
        ("window_rate_upper", "3, eq. (5)", "τ̇ᵢ(t) ≤ τ̄ᵢ < 1", "< 1", "1",
         "holds if sup < 1", _rate_upper("window_rate", "τ̇ᵢ", "τ̄"), True),
        ("window_positive", "3, eq. (5)", "0 < τᵢ(t) ≤ τ̄ᵢ", "> 0", "s",
         "refuted if tau < 0 somewhere", _window_positive, True),
        ("leaders_chaotic", "5.1, eq. (40)",
         "the fractional Lorenz leaders at order 0.85 are chaotic", "chaotic", "1/s",
         "holds if largest exponent > 0.01, refuted if < 0", _chaos_claim, True),
        ("table2_ranges", "5.1, Table 2",
         "ranges [a − 3σ, a + 3σ] of the sets, within [−65, 65]", "Table 2", "",
         "exact arithmetic, sets as in section 5.1", _table2_claim, True),
    ]  # fmt: skip
    # the proposed method's performance claims: (id, section, statement, faults, metric, value)
    perf = [
        ("rmse_fault_free", "5.2", "fault-free RMSE", False, "rmse", ff),
        ("settling_fault_free", "5.2", "fault-free settling time", False, "settling_time", ff),
        ("overshoot_fault_free", "5.2", "fault-free peak overshoot", False,
         "overshoot_percent", ff),
        ("rmse_faulty", "5.2", "RMSE under faults, delays, nonlinearities", True, "rmse", fy),
        ("settling_faulty", "5.2", "settling time under faults", True, "settling_time", fy),
        ("overshoot_faulty", "5.2", "peak overshoot under faults", True, "overshoot_percent", fy),
        ("rejection_time", "abstract, Table 3", "disturbance rejection within", True,
         "rejection_onset", t3["proposed"]),
        ("observer_convergence", "5.2, Fig. 14", "observer error converges within ≈", True,
         "observer_convergence", {"observer_convergence": paper.OBSERVER_CONVERGENCE}),
    ]  # fmt: skip
    units = {"rmse": "", "overshoot_percent": "%"}
    for cid, section, text, faults, metric, source in perf:
        value, unit = source[metric], units.get(metric, "s")
        specs.append((
            cid, section, f"{text} {value:g}{unit and ' ' + unit}", value, unit, "at most x1.1",
            _perf("proposed", faults, metric, value, _HOW[metric]), True,
        ))  # fmt: skip
    specs.append((
        "fault_degradation", "5.2", "faults raise RMSE, settling time and overshoot",
        "3 of 3 increase", "", "all three increase", _degradation, True,
    ))  # fmt: skip
    for ctrl, tag in (("PID", "pid"), ("type-1 fuzzy", "type1")):
        for metric, label, unit in (("rmse", "RMSE", ""), ("settling_time", "settling time", "s"),
                                    ("overshoot_percent", "overshoot", "%"),
                                    ("rejection_onset", "rejection time", "s")):  # fmt: skip
            short = {
                "rmse": "rmse",
                "settling_time": "settling",
                "overshoot_percent": "overshoot",
                "rejection_onset": "rejection",
            }[metric]
            value = t3[ctrl][metric]
            specs.append((
                f"{tag}_{short}", "5.2, Table 3", f"{ctrl} {label} {value:g}{unit and ' ' + unit}",
                value, unit, "at most x1.1", _perf(ctrl, True, metric, value, _HOW[metric]), True,
            ))  # fmt: skip
    specs += [
        ("outperforms_baselines", "5.2, Table 3",
         "the proposed method beats PID and type-1 on every metric", "better on 4/4", "",
         "proposed <= baseline on all four (a blow-up counts as worse)", _outperforms, True),
        ("per_update_time", "6", "computation time per update < 1 ms (MATLAB)",
         paper.PER_UPDATE, "s", "< 1 ms", _per_update, False),
        ("runtime_linear", "5.2, Fig. 12",
         "total runtime grows nearly linearly with agents (measured: R² of the linear fit)",
         "near-linear", "", f"R^2 >= {MIN_R2}, log-log exponent <= {SUPERLINEAR}", _linear,
         False),
    ]  # fmt: skip
    return specs


CLAIM_IDS = tuple(s[0] for s in _specs())


def evaluate_claims(inp: ClaimInputs) -> list[Claim]:
    """Measure every claim on the subject scenario (and on the companion, when there is one)."""
    out = []
    for cid, sec, text, pval, unit, rule, fn, per_scenario in _specs():
        main = fn(inp.subject, inp)
        rep = None
        if inp.companion is not None and per_scenario:
            o = fn(inp.companion, inp)
            rep = {"scenario": inp.companion.name, "measured": o.measured, "verdict": o.verdict,
                   "evidence": o.evidence}  # fmt: skip
        out.append(Claim(id=cid, section=sec, claim=text, paper=pval, unit=unit, rule=rule,
                         measured=main.measured, verdict=main.verdict, evidence=main.evidence,
                         scenario=inp.subject.name, repaired=rep))  # fmt: skip
    return out
