"""Tables of the report: Table 3 beside ours, the metric definitions, scenario facts.

Cells are plain values (numbers, strings, None); the renderers format them.
"""

from __future__ import annotations

import inspect

from fodesign import metrics as _metrics
from fodesign.report import paper
from fodesign.report.run import BAND, CONTROLLERS, TRANSIENT

#: Columns of Table 3 (metric key of fodesign.report.run.run_metrics, header, unit).
TABLE3_COLUMNS = (
    ("rmse", "RMSE", ""),
    ("settling_time", "Settling time", "s"),
    ("overshoot_percent", "Overshoot", "%"),
    ("rejection_onset", "Disturbance rejection", "s"),
)


def _paper_row(controller: str, faults: bool) -> dict:
    """The paper's numbers for a row: Table 3; for the proposed method with faults, the
    section 5.2 faulty metrics where it gives them (its rejection time is Table 3's)."""
    row = dict(paper.TABLE3[controller])
    if controller == "proposed" and faults:
        row.update(paper.FAULTY)
    return row


def comparison_rows(records: list[dict], scenario: str) -> list[dict]:
    """Table 3 rows of one scenario: per controller and faults, ours beside the paper's.

    Each row: ``controller``, ``faults``, ``completed``, ``blowup`` (text or None), and per
    column key ``{"ours": value or None, "paper": value}``.
    """
    rows = []
    for ctrl in CONTROLLERS.values():
        for faults in (True, False):
            rec = next((r for r in records if r["scenario"] == scenario
                        and r["controller"] == ctrl and r["faults"] == faults), None)  # fmt: skip
            if rec is None:
                continue
            ref = _paper_row(ctrl, faults)
            row = {"controller": ctrl, "faults": faults, "completed": rec["completed"],
                   "blowup": None if rec["completed"] else
                   f"blow-up at t = {rec['blowup']['t']:.3g} s ({rec['blowup']['name']})",
                   "t_end": rec["t_end"]}  # fmt: skip
            for key, _, _ in TABLE3_COLUMNS:
                ours = rec["metrics"][key] if rec["completed"] else None
                row[key] = {"ours": ours, "paper": ref[key]}
            rows.append(row)
    return rows


def _first_paragraph(obj) -> str:
    doc = inspect.getdoc(obj) or ""
    return " ".join(doc.split("\n\n")[0].split())


def metric_definitions() -> list[dict]:
    """Each metric with the one-sentence definition quoted from its docstring in
    :mod:`fodesign.metrics`, and how the report applies it."""
    band, tr = f"{BAND:g}", f"{TRANSIENT:g}"
    items = [
        ("containment error", _metrics.hull_distance,
         "dist(s_i(t), Co{v_k(t)}) per follower; metrics use all followers (RMSE) or the worst "
         "follower max_i dist (settling, overshoot, rejection)."),
        ("RMSE", _metrics.rmse,
         f"Over all followers and the whole record; also reported from t >= {tr} s "
         "('after transient')."),
        ("settling time", _metrics.settling_time,
         f"On max_i dist with band {band}; in a faulty run on the record before the first "
         "fault onset (the fault is a second event)."),
        ("overshoot", _metrics.error_overshoot,
         f"On max_i dist with band {band} (the paper's 'peak overshoot' of a tracking error)."),
        ("disturbance-rejection time", _metrics.rejection_time,
         f"On max_i dist with band {band}, event = the fault onset, record cut at the "
         "clearance; the time after the clearance is reported beside it."),
        ("observer convergence", _metrics.settling_time,
         f"Settling time of ||Y~(t)|| of (13) into {band}."),
        ("control effort", _metrics.control_effort, "All followers' u_i of (9)."),
    ]
    return [{"name": name, "function": f"fodesign.metrics.{fn.__name__}",
             "definition": _first_paragraph(fn), "applied": how}
            for name, fn, how in items]  # fmt: skip


def scenario_facts(scenario, summary: dict) -> list[tuple[str, str]]:
    """Key facts of a scenario for the summary table (label, value)."""
    sim = scenario.simulation
    edges = ", ".join(f"{s}→{t}" + ("" if w == 1 else f" ({w:g})") for s, t, w in scenario.edges)
    faults = sorted({(w.start, w.end, w.effectiveness) for f in scenario.followers
                     for w in f.faults})  # fmt: skip
    fault_txt = "; ".join(f"[{a:g}, {b:g}] s, effectiveness {e:g}" for a, b, e in faults) or "none"
    ctrl = scenario.controller
    fnames = ", ".join(f.name for f in scenario.followers)
    lnames = ", ".join(a.name for a in scenario.leaders)
    gains = ctrl.gamma[:, 2:].ravel()
    return [
        ("description", scenario.description),
        ("agents", f"{scenario.n_followers} followers ({fnames}), {scenario.n_leaders} leaders "
                   f"({lnames}), {scenario.n_state} states each"),
        ("fractional order", ", ".join(sorted({f"{a.order:g}" for a in scenario.leaders}
                                              | {f"{f.order:g}" for f in scenario.followers}))),
        ("topology (source→target)", edges),
        ("fuzzy system", f"{summary['n_rules']} rules ({summary['rule_base']}), "
                         f"{summary['n_sets']} sets per component, basis rank "
                         f"{summary['fuzzy']['rank_lower']}/{summary['fuzzy']['rank_upper']}"),
        ("closed-loop states", f"{summary['total_states']} ({summary['states_per_follower']} per "
                               "follower: plant, observer, adaptive)"),
        ("adaptation gains γ3..γ8", ", ".join(sorted({f"{g:g}" for g in gains}))),
        ("sgn approximation", f"{ctrl.sign}(k x), k = {ctrl.sign_k:g}"),
        ("actuator faults", fault_txt),
        ("simulation", f"T = {sim.t_end:g} s, h = {sim.step:g} s, {sim.method}, "
                       f"window policy {sim.window_policy}"),
        ("state box", f"{scenario.state_box.tolist()}"),
        ("hash (SHA-256)", scenario.hash),
    ]  # fmt: skip
