"""The report's figures, made once from the runs (each a PNG and an SVG, with its caption).

:func:`report_figures` returns ``(section, Figure)`` pairs; the section is a scenario name,
``"leaders"`` or ``"runtime"``, where the report's sections place them.
"""

from __future__ import annotations

from fodesign.controller_names import PROPOSED
from fodesign.document import Figure
from fodesign.report.figures import helpers as hp
from fodesign.report.figures import runs as fg


def _make(stem: str, title: str, caption: str, fig) -> Figure | None:
    if fig is None:
        return None
    png, svg = hp.render_figure(fig)
    return Figure(stem, title, caption, png, svg)


def states_caption(traj, figs: str) -> str:
    """The caption of a states figure, promising only what the plotted record shows: the grey
    fault window where the record reaches it (else when the fault would start), the red line
    of a blow-up."""
    text = ("Followers' states (solid) against the leaders (black, one dash pattern each) and "
            "the projection of their hull (band)")  # fmt: skip
    shown = fg.shown_fault_windows(traj)
    sc = traj.scenario
    planned = sorted({(w.start, w.end) for f in sc.followers for w in f.faults}) if sc else []
    if shown:
        text += "; grey: fault window " + ", ".join(f"[{a:.3g}, {b:.3g}] s" for a, b in shown)
    elif planned and traj.faults is not False:
        a, b = planned[0]
        text += (f"; no fault window is shaded: the fault on [{a:g}, {b:g}] s starts after "
                 f"this record ends (t = {float(traj.t[-1]):.3g} s)")  # fmt: skip
    text += f". {figs} of the paper."
    if traj.blowup is not None:
        text += f" The run stops at the blow-up at t = {traj.blowup.t:.3g} s (red dotted line)."
    return text


def _run_figures(sc, results, rows) -> list[Figure | None]:
    """States, controls, observer, adaptive gains, containment and metric bars of a scenario."""
    from fodesign.metrics import BAND
    from fodesign.report.tables import TABLE3_COLUMNS

    mine = [r for r in results if r.spec.scenario is sc]
    rf = next((r for r in mine if r.spec.controller == PROPOSED and r.spec.faults), None)
    rn = next((r for r in mine if r.spec.controller == PROPOSED and not r.spec.faults), None)
    n = sc.name
    if rf is None or rn is None:
        return []
    out = [
        _make(
            f"{n}_states_faults",
            f"{n}: states with faults",
            states_caption(rf.traj, "Figs. 8-10"),
            fg.plot_states_panels(rf.traj),
        )
    ]
    if rf.traj.blowup is None or rn.traj.blowup is None:
        out += [
            _make(f"{n}_states_no_faults", f"{n}: states without faults",
                  states_caption(rn.traj, "Figs. 5-7"),
                  fg.plot_states_panels(rn.traj)),
            _make(f"{n}_controls", f"{n}: control inputs",
                  "Commanded inputs u_i of (9), with faults (Fig. 11).", fg.plot_controls(rf.traj)),
            _make(f"{n}_observer_error", f"{n}: observer error",
                  "Global observer error ||Y~(t)|| of (13), with faults (Fig. 14).",
                  fg.plot_observer_error(rf.traj)),
            _make(f"{n}_adaptive_gains", f"{n}: adaptive parameters",
                  "Adaptive parameters of (15), with faults.", fg.plot_adaptive_gains(rf.traj)),
        ]  # fmt: skip
    lines = [(f"{r.record['controller']}, {'with' if r.spec.faults else 'without'} faults",
              r.traj, r.spec.controller) for r in mine]  # fmt: skip
    out.append(
        _make(
            f"{n}_containment",
            f"{n}: proposed vs PID vs type-1",
            "Worst containment error of every run of this scenario (log scale); a "
            "cross marks a blow-up.",
            fg.plot_containment_errors(lines, band=BAND),
        )
    )
    if any(r.completed for r in rows):
        out.append(_make(f"{n}_metrics", f"{n}: metrics beside the paper's",
                         "Our metrics (colour) beside Table 3 and section 5.2 (grey), per "
                         "controller and fault setting (Fig. 15).",
                         fg.plot_metric_bars(rows, TABLE3_COLUMNS, title=n)))  # fmt: skip
    return out


def report_figures(
    scenarios, results, comparison: dict, chaos: dict, scaling: dict
) -> list[tuple[str, Figure]]:
    """Every figure of the report as ``(section, Figure)``, in page order."""
    out: list[tuple[str, Figure]] = []
    for sc in scenarios:
        out += [(sc.name, f) for f in _run_figures(sc, results, comparison[sc.name]) if f]
    for sc in scenarios:
        ch = chaos[sc.name]
        f = _make(
            f"{sc.name}_leaders_divergence",
            f"{sc.name}: leaders' divergence",
            "Separation of nearby leader trajectories (log scale): growth means sensitive "
            "dependence (chaos), decay means convergence. Left: the scenario's order; "
            "right (when shown): the positive control at order 1.",
            fg.plot_leader_divergence([ch["fractional"], ch["integer"]]),
        )
        out.append(("leaders", f))
    f = _make(
        "runtime_scaling",
        "runtime and containment vs number of agents",
        "Solver wall time (model build excluded) of synthetic networks against the number "
        "of followers, with the least-squares line (Figs. 12-13), and the RMSE of the "
        "containment error of the same runs on every solver step (its window in the title).",
        fg.plot_runtime_scaling(scaling),
    )
    out.append(("runtime", f))
    return out
