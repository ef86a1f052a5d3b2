"""The metrics of one record (:func:`containment_metrics`) and of a completed run
(:func:`trajectory_metrics`), as frozen values (:mod:`fodesign.metrics.results`)."""

from __future__ import annotations

import math

import numpy as np

from fodesign.metrics.hull import hull_distances
from fodesign.metrics.integrals import control_effort, itae, rmse_of_squares
from fodesign.metrics.leaders import leader_motion
from fodesign.metrics.observer import observer_metrics
from fodesign.metrics.results import (
    ChatterIndex,
    ContainmentMetrics,
    FaultResponse,
    PerWindow,
    RunMetrics,
)
from fodesign.metrics.settling import (
    band_sensitivity,
    chatter_index,
    error_overshoot,
    peak_excursion,
    recovery_time,
    settling_time,
)
from fodesign.metrics.windows import BAND, BANDS, TAIL, TRANSIENT, fault_window, named_windows


def _defined(x: float) -> float | None:
    """A metric's value, or None where it is undefined (``nan``: an empty or one-point window)."""
    return None if isinstance(x, float) and math.isnan(x) else x


def containment_metrics(
    t: np.ndarray,
    followers: np.ndarray,
    leaders: np.ndarray,
    *,
    band: float = BAND,
    transient: float = TRANSIENT,
    schedule: tuple[float, float] | None = None,
    faults: bool = False,
    controls: np.ndarray | None = None,
    distances: np.ndarray | None = None,
) -> ContainmentMetrics:
    """The containment metrics of one record on its full grid.

    Parameters
    ----------
    t : (T,) times; followers : (T, Q, n) states s_i; leaders : (T, R, n) states v_k (4).
    band : settling band on the worst follower's dist(s_i, Co{v_k}) (eqs. (11)-(12)).
    transient : end of the ``transient`` window (s), see :func:`named_windows`.
    schedule : the scenario's fault schedule (onset, clearance) that names the windows.
    faults : whether the faults acted on this run; ``recovery_time`` and ``peak_excursion``
        are 0 without them (nothing to recover from).
    controls : (T, Q, n) inputs u_i of (9) for ``max_abs_u`` and ``effort``.
    distances : (T, Q) ``dist(s_i, Co{v_k})`` when already known (a trajectory's
        ``containment_error``), so it is not computed twice; by default from the states.

    Returns
    -------
    ContainmentMetrics
        ``as_dict()`` is the JSON of ``metrics.json``.
    """
    t = np.asarray(t, dtype=float)
    d = hull_distances(followers, leaders) if distances is None else np.asarray(distances)
    worst = d.max(axis=1)
    sq = np.mean(d**2, axis=1)  # the RMSE's integrand, shared by its windows

    def rms(after: float = 0.0, until: float | None = None) -> float | None:
        return _defined(rmse_of_squares(t, sq, after=after, until=until))

    wins = named_windows(float(t[-1]), schedule, transient=transient)
    onset = schedule[0] if (faults and schedule is not None and schedule[0] < t[-1]) else None
    u = np.zeros((len(t), 0)) if controls is None else np.asarray(controls, dtype=float)
    # after the transient: undefined (None) when the record ends at or before it (issue 25)
    late = float(t[-1]) > transient
    after = min(transient, float(t[-1]))
    fault = None
    if onset is not None:
        fault = FaultResponse(
            window=(float(schedule[0]), float(schedule[1])),
            recovery_time=recovery_time(t, worst, band, onset=onset),
            peak_excursion=_defined(peak_excursion(t, worst, wins["fault"])),
            recovery_band_sensitivity=band_sensitivity(t, worst, BANDS, start=onset),
        )
    if u.size:
        chatter = ChatterIndex(
            _defined(chatter_index(t, u)),
            _defined(chatter_index(t, u, after=after)) if late else None,
        )
    else:
        chatter = ChatterIndex(0.0, 0.0 if late else None)
    tail = float(t[-1] - TAIL * (t[-1] - t[0]))
    motion = (min(transient, float(t[-1]) / 2), float(t[-1]))  # the leaders after the transient
    return ContainmentMetrics(
        rmse=rms(),
        rmse_windows=PerWindow(
            **{k: None if w is None else rms(w[0], w[1]) for k, w in wins.items()}
        ),
        rmse_after_transient=rms(after) if late else None,
        itae=itae(t, worst),
        windows=PerWindow(**wins),
        transient=transient,
        band=band,
        settling_time=settling_time(t, worst, band),
        settling_band_sensitivity=band_sensitivity(t, worst, BANDS),
        overshoot_percent=error_overshoot(t, worst, band),
        fault=fault,
        max_abs_u=float(np.nanmax(np.abs(u))) if u.size else 0.0,
        max_abs_u_after_transient=(float(np.nanmax(np.abs(u[t >= after]))) if u.size else 0.0)
        if late
        else None,
        chatter_index=chatter,
        leader_motion=leader_motion(t, leaders, motion),
        effort=control_effort(t, u) if u.size else 0.0,
        final_error=float(worst[-1]),
        tail_window=(tail, float(t[-1])),
        tail_max_error=float(worst[t >= t[-1] - TAIL * (t[-1] - t[0])].max()),
    )


def trajectory_metrics(
    traj,
    *,
    faults: bool | None = None,
    band: float = BAND,
    transient: float = TRANSIENT,
    hull_weights: np.ndarray | None = None,
) -> RunMetrics:
    """The metrics of a completed run, on every saved sample.

    :func:`containment_metrics` plus the observer: ``observer_convergence`` (settling of
    ``||Y~||`` of (13) into the band), with ``hull_weights`` (xi of Lemma 6) the true error
    :func:`observer_true_error` and its settling ``observer_true_convergence`` and largest
    ratio to ``||Y~||``, and ``observer_decay`` (:func:`decay_fit` of ``||Y~||`` on
    [min(2 s, T/2), T]). ``save_every`` records the sampling: the figures are only full-grid
    metrics when it is 1 (the report simulates with 1 and thins the record for plotting).
    ``rejection_onset`` / ``rejection_clearance`` are kept for the campaign tables: the time
    after the onset (record cut at the clearance) and after the clearance to be back in band.

    Parameters
    ----------
    traj : fodesign.Trajectory
        A run that did not blow up.
    faults : bool, optional
        Whether the run applied the scenario's actuator faults (4); by default what the
        trajectory records (``traj.faults``, from ``simulate(..., faults=...)``). Given, it
        overrides the record (e.g. to read a fault-free run in the faulty run's windows).
    band, transient : float
        As in :func:`containment_metrics`.
    hull_weights : (Q, R) array, optional
        xi = -Omega1^-1 Omega2 (Lemma 6), for the observers' true error.

    Returns
    -------
    RunMetrics
        Attributes in Python; ``as_dict()`` where JSON or a table row is written.

    Raises
    ------
    ScenarioError
        ``faults`` not given and not recorded by the trajectory.
    """
    if faults is None:
        faults = getattr(traj, "faults", None)
        if not isinstance(faults, bool):
            from fodesign.errors import ScenarioError

            raise ScenarioError("faults", "expected True or False (the trajectory does not "
                                "record whether it ran with faults), got None")  # fmt: skip
    t = traj.t
    schedule = fault_window(traj.scenario) if traj.scenario is not None else None
    d = traj.containment_error  # computed once, shared with the trajectory's other readers
    m = containment_metrics(t, traj.followers, traj.leaders, band=band, transient=transient,
                            schedule=schedule, faults=faults, controls=traj.controls,
                            distances=d)  # fmt: skip
    worst = d.max(axis=1)
    onset = clear = None
    if m.fault is not None:
        a, b = m.fault.window
        seg = t < b  # the clearance belongs to the next segment
        onset = settling_time(t[seg], worst[seg], band, start=a)
        clear = settling_time(t, worst, band, start=b) if b < t[-1] else None
    return RunMetrics.extend(m, save_every=int(traj.options.save_every),
                             rejection_onset=onset, rejection_clearance=clear,
                             observer=observer_metrics(traj, band, hull_weights))  # fmt: skip
