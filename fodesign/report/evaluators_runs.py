"""Evaluators of the claims measured on simulations, with stated windows, bands and rules.

Every performance verdict here follows the project's verification rules: metrics are taken on
the solver's full grid (:func:`fodesign.report.run.execute`); a verdict that moves with the
settling band is computed for every band of :data:`fodesign.metrics.BANDS` and is ``holds``
(or ``not reproduced``) only when all bands agree, else ``not checkable`` with the
sensitivity; a claim whose number a scenario parameter was tuned on is ``not checkable`` on
that scenario (:data:`TUNED_ON`); the leaders' hull being near static over the measuring
window is said beside each claim measured on it.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import TYPE_CHECKING

from fodesign.controller_names import PROPOSED
from fodesign.metrics import BANDS, TAIL
from fodesign.report import paper
from fodesign.report.evaluators import Outcome, _blowup_text, _f, at_most, hull_note
from fodesign.scenario.model import Scenario

if TYPE_CHECKING:  # pragma: no cover
    from fodesign.report.claims import ClaimInputs

#: Claims a scenario's parameters were tuned on: scenario -> {claim id: what was tuned how}.
#: Such a claim is "not checkable" on that scenario (a tuned number verifies nothing). Empty
#: since issue 11: ``repaired``'s sign_k and gammas are tuned on a fault-free ITAE over tuning
#: seeds (fodesign/scenario/builtin/repaired.yaml), which no claim of the report measures.
TUNED_ON: dict[str, dict[str, str]] = {}
#: Chatter index (fodesign.metrics.chatter_index) above which an input is not smooth.
CHATTER_LIMIT = 0.5
#: The containment claim is judged on the last fraction of the record.
FINAL_FRACTION = TAIL


def _bands(values: dict, ok: Callable[[float], bool]) -> str:
    """``holds`` if ``ok`` for every band, ``not reproduced`` if for none, else not checkable."""
    good = [ok(v) for v in values.values() if v is not None]
    if good and all(good):
        return "holds"
    return "not reproduced" if not any(good) else "not checkable"


def _sens(values: dict, unit: str = " s") -> str:
    return ", ".join(f"band {b}: {_f(v)}{unit}" for b, v in values.items())


def _proposed(inp, sc: Scenario, faults: bool) -> tuple[dict | None, Outcome | None]:
    rec = inp.runs.get((sc.name, PROPOSED, faults))
    if rec is None:
        return None, Outcome(None, "not checkable", "not simulated")
    if not rec["completed"]:
        return None, Outcome(_blowup_text(rec), "not reproduced", "the proposed run blows up")
    return rec, None


def _tag(rec: dict) -> str:
    f = "with faults" if rec["faults"] else "without faults"
    return f"proposed, {f}, 0-{rec['t_end']:g} s, full grid h = {rec['step']:g}"


def _tuned(sc: Scenario, claim: str) -> Outcome | None:
    why = TUNED_ON.get(sc.name, {}).get(claim)
    return None if why is None else Outcome(None, "not checkable", f"{why}; a parameter tuned "
                                            "on a claim's number may not verify it")  # fmt: skip


def band_claim(faults: bool, metric: str, claimed: float, what: str):
    """A time claim (settling) read at every band: holds iff <= claim x 1.1 at all bands."""

    def evaluate(sc: Scenario, inp: ClaimInputs) -> Outcome:
        rec, bad = _proposed(inp, sc, faults)
        if bad is not None:
            return bad
        sens = rec["metrics"][metric]
        verdict = _bands(sens, lambda v: math.isfinite(v) and at_most(v, claimed))
        main = sens.get("0.05")
        ev = (f"{_tag(rec)}: {what} (whole record) at {_sens(sens)}; rule: <= {claimed:g} x 1.1 "
              f"at every band {', '.join(f'{b:g}' for b in BANDS)}" + hull_note(rec))  # fmt: skip
        return Outcome(main if main is None or math.isfinite(main) else "inf", verdict, ev)

    return evaluate


def recovery_claim(claim: str, *, bias: bool):
    """Back in band after the fault onset within the abstract's 0.8 s, at every band."""
    claimed = paper.TABLE3[PROPOSED]["rejection_onset"]

    def evaluate(sc: Scenario, inp: ClaimInputs) -> Outcome:
        if not bias and (t := _tuned(sc, claim)) is not None:
            return t
        rec = inp.bias_runs.get(sc.name) if bias else inp.runs.get((sc.name, PROPOSED, True))
        if rec is None:
            return Outcome(None, "not checkable", "not simulated (no fault schedule)")
        if not rec["completed"]:
            return Outcome(_blowup_text(rec), "not reproduced", "the run blows up")
        m = rec["metrics"]
        if m["fault_window"] is None:
            return Outcome(None, "not checkable", f"horizon {rec['t_end']:g} s ends before the "
                           "fault onset")  # fmt: skip
        sens = m["recovery_band_sensitivity"]
        verdict = _bands(sens, lambda v: math.isfinite(v) and at_most(v, claimed))
        a, b = m["fault_window"]
        ev = (f"proposed, fault {rec['fault_model']} on [{a:g}, {b:g}] s: last exit of max_i "
              f"dist from the band at or after the onset, minus the onset: {_sens(sens)}; peak "
              f"excursion on the fault window {_f(m['peak_excursion'])}; rule: <= {claimed:g} x "
              "1.1 at every band" + hull_note(rec))  # fmt: skip
        v = sens.get("0.05")
        return Outcome(v if math.isfinite(v) else "inf", verdict, ev)

    return evaluate


def rejection_time(sc: Scenario, inp: ClaimInputs) -> Outcome:
    """Table 3's rejection time (0.8 s) on the printed fault: as recovery, unless tuned on."""
    if (t := _tuned(sc, "rejection_time")) is not None:
        return t
    return recovery_claim("rejection_time", bias=False)(sc, inp)


def containment(sc: Scenario, inp: ClaimInputs) -> Outcome:
    """Theorem 1: the followers reach the leaders' hull (ultimately bounded error)."""
    rec, bad = _proposed(inp, sc, True)
    if bad is not None:
        return bad
    m = rec["metrics"]
    tail = m["tail_max_error"]
    verdict = _bands({f"{b:g}": b for b in BANDS}, lambda b: tail <= b)
    a, b = m["tail_window"]
    ev = (
        f"{_tag(rec)}: max over followers and t in [{a:g}, {b:g}] s (the last "
        f"{FINAL_FRACTION:.0%} of the record) of dist(s_i, Co{{v_k}}) = {_f(tail)}, final "
        f"{_f(m['final_error'])}; rule: <= band for every band "
        f"{', '.join(f'{x:g}' for x in BANDS)} (mixed: not checkable)" + hull_note(rec)
    )
    return Outcome(tail, verdict, ev)


def observer_exponential(sc: Scenario, inp: ClaimInputs) -> Outcome:
    """Section 5.2: the observer error decays "practically exponentially" (Fig. 14)."""
    rec, bad = _proposed(inp, sc, True)
    if bad is not None:
        return bad
    fit = rec["metrics"]["observer_decay"]
    if fit is None or fit["exp_r2"] is None:
        return Outcome(None, "not checkable", "too few samples to fit")
    a, b = fit["window"]
    ev = (f"{_tag(rec)}: fit of ln||Y~(t)|| (13) on [{a:g}, {b:g}] s: exponential rate "
          f"{_f(fit['exp_rate'])}/s (R² {fit['exp_r2']:.3f}), power law t^-"
          f"{_f(fit['power_exponent'])} (R² {fit['power_r2']:.3f}): {fit['law']}; rule: holds "
          "iff the exponential fits better with R² >= 0.9")  # fmt: skip
    verdict = "holds" if fit["law"] == "exponential" else "not reproduced"
    return Outcome(fit["law"], verdict, ev)


def observer_convergence(sc: Scenario, inp: ClaimInputs) -> Outcome:
    """Fig. 14: observer error within ~1.9 s, for Y~ and the true error, at every band."""
    rec, bad = _proposed(inp, sc, True)
    if bad is not None:
        return bad
    m, claimed = rec["metrics"], paper.OBSERVER_CONVERGENCE
    sens = {f"Y~ {k}": v for k, v in m["observer_band_sensitivity"].items()}
    true = m["observer_true_band_sensitivity"] or {}
    sens.update({f"true {k}": v for k, v in true.items()})
    verdict = _bands(sens, lambda v: math.isfinite(v) and at_most(v, claimed))
    ev = (f"{_tag(rec)}: settling into the band of the disagreement ||Y~|| of (13) and of the "
          f"true error ||Upsilon - xi v|| (up to {_f(m['observer_error_ratio'])} x ||Y~||): "
          + ", ".join(f"{k}: {_f(v)} s" for k, v in sens.items())
          + f"; rule: <= {claimed:g} x 1.1 for both errors at every band")  # fmt: skip
    v = m["observer_convergence"]
    return Outcome(v if math.isfinite(v) else "inf", verdict, ev)


def smooth_control(sc: Scenario, inp: ClaimInputs) -> Outcome:
    """Table 4: the proposed control signals are "smooth"."""
    rec, bad = _proposed(inp, sc, True)
    if bad is not None:
        return bad
    m = rec["metrics"]
    ch = m["chatter_index"]
    verdict = _bands(ch, lambda v: v <= CHATTER_LIMIT)
    if None in ch.values():  # one window only (a record that ends by the transient)
        verdict = "not checkable"
    ev = (f"{_tag(rec)}: chatter index max|Δ²u|/max|Δu| on the grid: whole record "
          f"{_f(ch['whole'])}, after {m['transient']:g} s {_f(ch['after_transient'])}; max|u| "
          f"{_f(m['max_abs_u'])} (after {m['transient']:g} s: "
          f"{_f(m['max_abs_u_after_transient'])}); rule: chatter <= {CHATTER_LIMIT:g} on both "
          "windows (only one: not checkable)")  # fmt: skip
    return Outcome(ch["whole"], verdict, ev)


def degradation(sc: Scenario, inp: ClaimInputs) -> Outcome:
    """Faults raise RMSE, settling time and overshoot (section 5.2), on the whole record."""
    a, bad = _proposed(inp, sc, False)
    b, bad2 = _proposed(inp, sc, True)
    if bad is not None or bad2 is not None:
        return bad or bad2
    if b["metrics"]["fault_window"] is None:
        return Outcome(None, "not checkable", "the horizon ends before the fault onset")
    ma, mb = a["metrics"], b["metrics"]
    parts, worse = [], 0
    for key, label in (("rmse", "RMSE"), ("settling_time", "settling"),
                       ("overshoot_percent", "overshoot")):  # fmt: skip
        va, vb = ma[key], mb[key]
        parts.append(f"{label} {_f(va)} -> {_f(vb)}")
        worse += bool(vb > va * (1 + 1e-3) + 1e-9)
    fa, fb = ma["rmse_windows"]["fault"], mb["rmse_windows"]["fault"]
    ev = ("proposed without -> with faults, whole record: " + ", ".join(parts)
          + f"; RMSE on the fault window {_f(fa)} -> {_f(fb)}; peak excursion "
          f"{_f(mb['peak_excursion'])}" + hull_note(b))  # fmt: skip
    return Outcome(f"{worse} of 3 increase", "holds" if worse == 3 else "not reproduced", ev)


def rmse_claim(faults: bool, claimed: float):
    """An RMSE level of section 5.2, read on the whole record and after the transient.

    The whole-record figure is set by the initial distance (the initial states are not in the
    paper), so the verdict is ``holds`` / ``not reproduced`` only when both windows agree.
    """

    def evaluate(sc: Scenario, inp: ClaimInputs) -> Outcome:
        rec, bad = _proposed(inp, sc, faults)
        if bad is not None:
            return bad
        m = rec["metrics"]
        vals = {"whole": m["rmse"], "after_transient": m["rmse_after_transient"]}
        verdict = _bands(vals, lambda v: at_most(v, claimed))
        if None in vals.values():  # a record that ends by the transient: no second window
            verdict = "not checkable"
        wins = ", ".join(f"{k} {_f(v)}" for k, v in m["rmse_windows"].items() if v is not None)
        ev = (f"{_tag(rec)}: time-weighted RMSE (trapezoid) of dist(s_i, Co{{v_k}}) over all "
              f"followers: whole record {_f(m['rmse'])}, t >= {m['transient']:g} s "
              f"{_f(m['rmse_after_transient'])}; windows: {wins}; the whole-record value is set "
              f"by the initial states (not in the paper); rule: <= {claimed:g} x 1.1 on both "
              "(they disagree: not checkable)" + hull_note(rec))  # fmt: skip
        return Outcome(m["rmse"], verdict, ev)

    return evaluate
