"""What the report simulates, and the metrics of each run.

A report compares the proposed controller (observer (6), law (9), adaptive laws (15)-(17)) with
the PID and type-1 baselines of section 5.2, each with and without the actuator faults, on the
report's scenario and on the companions its file declares (``report.companions``), plus the
proposed controller under section 5.1's bias fault ``u_s = cos(2.5 t)`` (:func:`bias_scenario`).
:func:`plan_runs` lists the runs, :func:`execute` simulates one on the solver's full grid
(``save_every = 1``), measures it with :func:`fodesign.metrics.trajectory_metrics` and only then
thins the record to at most :data:`MAX_SAMPLES` samples for the figures.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import sympy as sp

from fodesign.controller_names import PROPOSED
from fodesign.metrics import RunMetrics, trajectory_metrics
from fodesign.scenario.model import Scenario
from fodesign.simulation import CONTROLLERS, simulate

#: The comparison runs every controller of :data:`fodesign.simulation.CONTROLLERS` (read when
#: the runs are planned, so a baseline registered later takes part too).
#: At most this many samples per run are kept for the figures (metrics use every step).
MAX_SAMPLES = 10_000
#: The history of the report's runs (``engine`` stays ``auto``: C where a compiler works).
REPORT_HISTORY = "soe"
#: Section 5.1's bias fault u_si = cos(2.5 t) (with beta^F = 0.55), simulated as its own run.
BIAS_FAULT = "cos(2.5*t)"


@dataclass(frozen=True, eq=False)
class RunSpec:
    """One simulation of the report: a scenario, a controller, faults on or off, a horizon."""

    scenario: Scenario
    controller: str
    faults: bool
    t_end: float
    bias: bool = False  # the faults are section 5.1's u_s = cos(2.5 t), not the printed 0.1 i

    @property
    def key(self) -> str:
        """``"<scenario>/<controller>/<faults|no-faults|bias-fault>"``, unique in a report."""
        tag = "bias-fault" if self.bias else ("faults" if self.faults else "no-faults")
        return f"{self.scenario.name}/{CONTROLLERS.display(self.controller)}/{tag}"


@dataclass(frozen=True, eq=False)
class RunResult:
    """A finished run: the trajectory, its metrics (None after a blow-up) and the record (the
    run's JSON in ``metrics.json``: ``record["metrics"]`` is ``metrics.as_dict()`` with the
    report's ``state_range`` and ``beta_final``)."""

    spec: RunSpec
    traj: object  # fodesign.simulation.Trajectory
    metrics: RunMetrics | None
    record: dict


def plan_runs(scenarios: list[Scenario], *, t_end: float | None = None) -> list[RunSpec]:
    """Every (scenario, controller, faults) combination; ``t_end`` overrides the horizon."""
    runs = []
    for sc in scenarios:
        horizon = float(sc.simulation.t_end if t_end is None else t_end)
        for ctrl in CONTROLLERS.names():
            for faults in (True, False):
                runs.append(RunSpec(scenario=sc, controller=ctrl, faults=faults, t_end=horizon))
        if any(f.faults for f in sc.followers):
            runs.append(RunSpec(scenario=bias_scenario(sc), controller=PROPOSED, faults=True,
                                t_end=horizon, bias=True))  # fmt: skip
    return runs


def bias_scenario(scenario: Scenario) -> Scenario:
    """``scenario`` with every fault's bias replaced by section 5.1's ``u_s = cos(2.5 t)``.

    The paper states ``u_si = cos(2.5t)`` beside ``beta^F = 0.55`` and then prints the fault
    model with ``0.1 i``; the report simulates both. Windows and effectiveness are kept; the
    name is unchanged (the run is keyed by its own ``bias`` flag).
    """
    from fodesign.scenario.expr import t as time_symbol

    u_s = sp.cos(sp.Rational(5, 2) * time_symbol)
    followers = tuple(
        dataclasses.replace(f, faults=tuple(dataclasses.replace(w, bias=(u_s,) * len(w.bias))
                                            for w in f.faults))
        for f in scenario.followers
    )  # fmt: skip
    return dataclasses.replace(scenario, followers=followers)


def _thin(traj, every: int):
    """The record every ``every``-th sample (and the last), for the figures."""
    if every <= 1:
        return traj
    idx = np.unique(np.r_[np.arange(0, len(traj.t), every), len(traj.t) - 1])
    obs = None if traj.observer_error is None else traj.observer_error[idx]
    return dataclasses.replace(traj, t=traj.t[idx], y=traj.y[idx], controls=traj.controls[idx],
                               observer_error=obs)  # fmt: skip


def execute(
    spec: RunSpec,
    *,
    progress: Callable[[float], object] | None = None,
    hull_weights: np.ndarray | None = None,
    max_samples: int = MAX_SAMPLES,
) -> RunResult:
    """Simulate one run on the full grid, measure it, then thin it for the figures.

    ``hull_weights`` (xi of Lemma 6) gives the observers' true error; ``max_samples`` bounds
    the samples kept for plotting only (metrics are the same for any value).
    """
    sc = spec.scenario
    # the short-memory history on the compiled loop, as the campaigns and the fair comparison
    # run: on repaired over 50 s within 6.3e-12 of max |y| of fft's Python loop, metrics within
    # 6e-11 relative, 4-9x less time (benchmarks/report_history.py); every step is kept
    traj = simulate(sc, controller=spec.controller, faults=spec.faults, t_end=spec.t_end,
                    save_every=1, progress=progress, history=REPORT_HISTORY)  # fmt: skip
    metrics = measured = None
    if traj.blowup is None:
        metrics = trajectory_metrics(traj, faults=spec.faults, hull_weights=hull_weights)
        beta = None if traj.beta is None else [float(b) for b in traj.beta[-1]]
        measured = {**metrics.as_dict(), "state_range": _state_range(traj), "beta_final": beta}
    traj = _thin(traj, max(1, math.ceil(len(traj.t) / max_samples)))
    stats = traj.options.solver_stats
    record = {
        "key": spec.key,
        "scenario": sc.name,
        "controller": CONTROLLERS.display(spec.controller),
        "faults": spec.faults,
        "fault_model": ("bias u_s = cos(2.5 t)" if spec.bias else "printed u_s = 0.1 i")
        if spec.faults
        else None,
        "t_end": spec.t_end,
        "step": float(traj.options.step),
        "method": traj.options.method,
        "history": str(stats.history if stats.was_reported("history") else traj.options.history),
        "engine": str(stats.engine),
        "t_last": float(traj.t[-1]),
        "completed": traj.blowup is None,
        "blowup": None
        if traj.blowup is None
        else {
            "t": traj.blowup.t,
            "name": traj.blowup.name,
            "reason": traj.blowup.reason,
            "message": traj.blowup.message,
        },  # fmt: skip
        "wall_time": float(traj.wall_time),
        "metrics": measured,
    }
    return RunResult(spec=spec, traj=traj, metrics=metrics, record=record)


def _state_range(traj) -> list[list[float]]:
    """[min, max] of each state component over all followers and the record (the region the
    run visits, on which the Lipschitz constants of Assumption 2 are measured)."""
    F = traj.followers.reshape(-1, traj.followers.shape[-1])
    return [[float(a), float(b)] for a, b in zip(F.min(axis=0), F.max(axis=0), strict=True)]
