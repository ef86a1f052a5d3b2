"""Tables of the report: Table 3 beside ours, the metric definitions, scenario facts.

Rows are frozen dataclasses (:class:`ComparisonRow`, :class:`MetricDefinition`); the report's
sections turn them into document tables.
"""

from __future__ import annotations

import inspect
from collections.abc import Mapping
from dataclasses import dataclass

from fodesign import metrics as _metrics
from fodesign.controller_names import PROPOSED
from fodesign.metrics import BAND, TRANSIENT
from fodesign.report import paper

#: Columns of Table 3 (key of RunMetrics.as_dict(), header, unit).
TABLE3_COLUMNS = (
    ("rmse", "RMSE", ""),
    ("settling_time", "Settling time", "s"),
    ("overshoot_percent", "Overshoot", "%"),
    ("rejection_onset", "Disturbance rejection", "s"),
)


def _paper_row(controller: str, faults: bool) -> dict | None:
    """The paper's numbers for a row (canonical controller id): Table 3; for the proposed
    method with faults, the section 5.2 faulty metrics where it gives them (its rejection time
    is Table 3's). None for a controller the paper does not compare."""
    if controller not in paper.TABLE3:
        return None
    row = dict(paper.TABLE3[controller])
    if controller == PROPOSED and faults:
        row.update(paper.FAULTY)
    return row


@dataclass(frozen=True)
class Cell:
    """One Table 3 cell: our value (None: not measured, e.g. a blow-up) beside the paper's."""

    ours: float | None
    paper: float | None


@dataclass(frozen=True)
class ComparisonRow:
    """One Table 3 row: a controller (canonical id and display name), faults on/off, cells by
    :data:`TABLE3_COLUMNS` key."""

    controller: str
    controller_id: str
    faults: bool
    completed: bool
    blowup: str | None
    t_end: float
    cells: dict[str, Cell]

    def as_dict(self) -> dict:
        out = {"controller": self.controller, "controller_id": self.controller_id,
               "faults": self.faults, "completed": self.completed, "blowup": self.blowup,
               "t_end": self.t_end}  # fmt: skip
        out.update({k: {"ours": c.ours, "paper": c.paper} for k, c in self.cells.items()})
        return out


def comparison_rows(
    runs: Mapping[tuple[str, str, bool], dict], scenario: str
) -> list[ComparisonRow]:
    """Table 3 rows of one scenario: per controller and faults, ours beside the paper's.

    ``runs`` maps ``(scenario, controller id, faults)`` to a run record.
    """
    rows = []
    for ctrl in dict.fromkeys(c for s, c, _ in runs if s == scenario):
        for faults in (True, False):
            rec = runs.get((scenario, ctrl, faults))
            if rec is None:
                continue
            ref = _paper_row(ctrl, faults) or {}
            blowup = (
                None
                if rec["completed"]
                else f"blow-up at t = {rec['blowup']['t']:.3g} s ({rec['blowup']['name']})"
            )
            cells = {key: Cell(rec["metrics"][key] if rec["completed"] else None, ref.get(key))
                     for key, _, _ in TABLE3_COLUMNS}  # fmt: skip
            rows.append(ComparisonRow(rec["controller"], ctrl, faults, rec["completed"], blowup,
                                      rec["t_end"], cells))  # fmt: skip
    return rows


def _first_paragraph(obj) -> str:
    doc = inspect.getdoc(obj) or ""
    return " ".join(doc.split("\n\n")[0].split())


@dataclass(frozen=True)
class MetricDefinition:
    """A metric: its name, the function computing it, the definition quoted from that
    function's docstring, and how the report applies it."""

    name: str
    function: str
    definition: str
    applied: str


def metric_definitions() -> list[MetricDefinition]:
    """Each metric with the one-sentence definition quoted from its docstring in
    :mod:`fodesign.metrics`, and how the report applies it."""
    band, tr = f"{BAND:g}", f"{TRANSIENT:g}"
    bands = ", ".join(f"{x:g}" for x in _metrics.BANDS)
    items = [
        ("containment error", _metrics.hull_distance,
         "dist(s_i(t), Co{v_k(t)}) per follower on the solver's full grid (every step); metrics "
         "use all followers (RMSE) or the worst follower max_i dist (settling, overshoot, "
         "recovery)."),
        ("windows", _metrics.named_windows,
         f"transient = [0, {tr}] s; pre_fault, fault, post_fault from the scenario's fault "
         "schedule, the same for the runs with and without faults."),
        ("RMSE", _metrics.rmse,
         f"Over all followers, whole record and per window (rmse_windows); also from t >= {tr} s "
         "('after transient')."),
        ("settling time", _metrics.settling_time,
         f"On max_i dist with band {band}, whole record; also at every band {bands} "
         "(settling_band_sensitivity)."),
        ("overshoot", _metrics.error_overshoot,
         f"On max_i dist, whole record, first entry into the {band} band."),
        ("recovery time", _metrics.recovery_time,
         f"On max_i dist from the fault onset, bands {bands}; 0 in a run without faults."),
        ("peak excursion", _metrics.peak_excursion,
         "max_i dist over the fault window; 0 in a run without faults."),
        ("observer convergence", _metrics.settling_time,
         f"Settling of ||Y~(t)|| of (13) and of the true error into each band {bands}."),
        ("observer true error", _metrics.observer_true_error, "With ξ of the check."),
        ("observer decay law", _metrics.decay_fit,
         f"||Y~(t)|| on [min({_metrics.OBSERVER_FIT_START:g} s, T/2), T]."),
        ("chatter index", _metrics.chatter_index, f"All u_i; whole record and t >= {tr} s."),
        ("leaders' motion", _metrics.leader_motion,
         f"On [{tr} s, T]: a hull moving less than one band is called static."),
        ("control effort", _metrics.control_effort, "All followers' u_i of (9), full grid."),
    ]  # fmt: skip
    return [
        MetricDefinition(name, f"fodesign.metrics.{fn.__name__}", _first_paragraph(fn), how)
        for name, fn, how in items
    ]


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
