"""What the report simulates, and the metrics of each run.

A report compares the proposed controller (observer (6), law (9), adaptive laws (15)-(17)) with
the PID and type-1 baselines of section 5.2, each with and without the actuator faults, on the
report's scenario and -- when that is the faithful ``paper`` scenario, which blows up -- on the
``repaired`` companion too. :func:`plan_runs` lists the runs, :func:`execute` simulates one and
measures it with :func:`fodesign.metrics.containment_metrics`.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from fodesign.metrics import containment_metrics, hull_distance
from fodesign.scenario.model import Scenario

#: Controllers of the comparison (``simulate(controller=...)``) and their display names.
CONTROLLERS = {"symbolic": "proposed", "pid": "PID", "type1": "type-1 fuzzy"}
#: Settling band on the containment error dist(s_i, Co{v_k}) (state units) and the time after
#: which the "after transient" RMSE is taken; the defaults of containment_metrics.
BAND = 0.05
TRANSIENT = 5.0
#: At most this many saved samples per run (the solver still uses every step).
MAX_SAMPLES = 10_000


@dataclass(frozen=True, eq=False)
class RunSpec:
    """One simulation of the report: a scenario, a controller, faults on or off, a horizon."""

    scenario: Scenario
    controller: str
    faults: bool
    t_end: float

    @property
    def key(self) -> str:
        """``"<scenario>/<controller>/<faults|no-faults>"``, unique within a report."""
        return f"{self.scenario.name}/{CONTROLLERS[self.controller]}/" + (
            "faults" if self.faults else "no-faults"
        )


@dataclass(frozen=True, eq=False)
class RunResult:
    """A finished run: the trajectory, its metrics (None after a blow-up) and the record."""

    spec: RunSpec
    traj: object  # fodesign.simulate.Trajectory
    metrics: dict | None
    record: dict


def plan_runs(scenarios: list[Scenario], *, t_end: float | None = None) -> list[RunSpec]:
    """Every (scenario, controller, faults) combination; ``t_end`` overrides the horizon."""
    runs = []
    for sc in scenarios:
        horizon = float(sc.simulation.t_end if t_end is None else t_end)
        for ctrl in CONTROLLERS:
            for faults in (True, False):
                runs.append(RunSpec(scenario=sc, controller=ctrl, faults=faults, t_end=horizon))
    return runs


def fault_window(scenario: Scenario) -> tuple[float, float] | None:
    """Earliest onset and latest clearance over the followers' fault windows (None: no faults)."""
    spans = [(w.start, w.end) for f in scenario.followers for w in f.faults]
    if not spans:
        return None
    return min(a for a, _ in spans), max(b for _, b in spans)


def execute(spec: RunSpec, *, progress: Callable[[float], object] | None = None) -> RunResult:
    """Simulate one run and measure it (metrics are None when the run blew up)."""
    from fodesign.simulate import simulate

    sc = spec.scenario
    steps = math.ceil(spec.t_end / sc.simulation.step)
    every = max(1, math.ceil(steps / MAX_SAMPLES))
    traj = simulate(sc, controller=spec.controller, faults=spec.faults, t_end=spec.t_end,
                    save_every=every, progress=progress)  # fmt: skip
    metrics = None if traj.blowup is not None else run_metrics(traj, faults=spec.faults)
    record = {
        "key": spec.key,
        "scenario": sc.name,
        "controller": CONTROLLERS[spec.controller],
        "faults": spec.faults,
        "t_end": spec.t_end,
        "step": float(traj.options["step"]),
        "method": traj.options["method"],
        "t_last": float(traj.t[-1]),
        "completed": traj.blowup is None,
        "blowup": None if traj.blowup is None else {
            "t": traj.blowup.t, "name": traj.blowup.name, "reason": traj.blowup.reason,
            "message": traj.blowup.message,
        },  # fmt: skip
        "wall_time": float(traj.wall_time),
        "metrics": metrics,
    }
    return RunResult(spec=spec, traj=traj, metrics=metrics, record=record)


def run_metrics(traj, *, faults: bool, band: float = BAND, transient: float = TRANSIENT) -> dict:
    """The containment metrics of a completed run, as a JSON-ready dict.

    RMSE, rejection times, observer convergence and effort come from
    :func:`~fodesign.metrics.containment_metrics` on the whole record. With faults, settling time
    and overshoot are measured on the record *before the first fault onset*: the fault is a
    second event, and the recovery from it is the rejection time (on the whole record the
    "settling time" would just be the last recovery).
    """
    t, F, L = traj.t, traj.followers, traj.leaders
    window = fault_window(traj.scenario) if faults else None
    if window is not None and window[0] >= t[-1]:
        window = None  # the horizon ends before the fault: nothing to reject
    m = containment_metrics(t, F, L, band=band, transient=transient, fault_window=window,
                            observer_error=traj.observer_error, controls=traj.controls)  # fmt: skip
    settle, over, segment = m.settling_time, m.overshoot_percent, [float(t[0]), float(t[-1])]
    if window is not None:
        pre = t < window[0]
        mp = containment_metrics(t[pre], F[pre], L[pre], band=band, transient=transient)
        settle, over, segment = mp.settling_time, mp.overshoot_percent, [float(t[0]), window[0]]
    final = hull_distance(F[-1], L[-1])
    return {
        "rmse": m.rmse,
        "rmse_after_transient": m.rmse_after_transient,
        "transient": m.transient,
        "band": m.band,
        "settling_time": settle,
        "settling_time_whole_record": m.settling_time,
        "overshoot_percent": over,
        "settling_segment": segment,
        "fault_window": None if window is None else list(window),
        "rejection_onset": m.rejection_onset,
        "rejection_clearance": m.rejection_clearance,
        "observer_convergence": m.observer_convergence,
        "control_effort": m.control_effort,
        "final_error": float(np.max(final)),
        "max_abs_u": float(np.nanmax(np.abs(traj.controls))) if traj.controls.size else 0.0,
    }
