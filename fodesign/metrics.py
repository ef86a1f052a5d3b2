"""Performance metrics on plain arrays (the paper leaves them undefined, NOTATION 18).

Each metric is defined in one sentence in its docstring; the report quotes those sentences.
The containment error of follower i at time t is ``dist(s_i(t), Co{v_k(t)})``, the Euclidean
distance to the convex hull of the leaders' states (eqs. (11)-(12)).
"""

from __future__ import annotations

import math
from itertools import combinations

import numpy as np

MAX_EXACT_LEADERS = 10


def hull_distance(points: np.ndarray, vertices: np.ndarray) -> np.ndarray:
    """Euclidean distance from points to the convex hull of vertices, exactly.

    The distance to a polytope is attained in the relative interior of one of its faces, so
    for each subset of vertices the point is projected onto the subset's affine hull (least
    squares in barycentric coordinates); projections with non-negative coordinates are points
    of the hull and the smallest such distance is the answer. Every sample is solved at once.

    Parameters
    ----------
    points : array, shape (..., n)
        Query points (e.g. one follower's state over time, shape (T, n)).
    vertices : array, shape (..., R, n)
        Hull vertices for each sample (the leaders' states at the same times), or (R, n).

    Returns
    -------
    array, shape (...)
        ``dist(point, Co{vertices})``.
    """
    p = np.asarray(points, dtype=float)
    v = np.asarray(vertices, dtype=float)
    if v.ndim == 2:
        v = np.broadcast_to(v, p.shape[:-1] + v.shape)
    if v.shape[:-2] != p.shape[:-1] or v.shape[-1] != p.shape[-1]:
        raise ValueError(
            f"vertices: expected shape {p.shape[:-1]} + (R, {p.shape[-1]}), got {v.shape}"
        )
    r = v.shape[-2]
    if r > MAX_EXACT_LEADERS:
        raise ValueError(f"vertices: expected at most {MAX_EXACT_LEADERS} leaders, got {r}")
    best = np.full(p.shape[:-1], np.inf)
    for size in range(1, r + 1):
        for face in combinations(range(r), size):
            base = v[..., face[0], :]
            if size == 1:
                d = np.linalg.norm(p - base, axis=-1)
                best = np.minimum(best, d)
                continue
            # Edge vectors E (..., n, size-1); coordinates c minimise |p - base - E c|.
            E = np.swapaxes(v[..., face[1:], :] - base[..., None, :], -1, -2)
            rhs = p - base
            c = _lstsq_batched(E, rhs)
            lam0 = 1.0 - c.sum(axis=-1)
            feasible = (c >= -1e-12).all(axis=-1) & (lam0 >= -1e-12)
            proj = base + np.einsum("...ij,...j->...i", E, c)
            d = np.linalg.norm(p - proj, axis=-1)
            best = np.where(feasible, np.minimum(best, d), best)
    return best


def _lstsq_batched(E: np.ndarray, rhs: np.ndarray) -> np.ndarray:
    """Minimum-norm least squares for a batch of small systems via pseudo-inverses; for one
    edge (a segment, the two-leader hull) in closed form, ``c = e.r / e.e`` (``c = 0`` when
    the edge is 0, as the pseudo-inverse gives), ~50x faster than a batched SVD."""
    if E.shape[-1] == 1:
        e = E[..., 0]
        ee = np.einsum("...i,...i->...", e, e)
        er = np.einsum("...i,...i->...", e, rhs)
        with np.errstate(divide="ignore", invalid="ignore"):
            c = np.where(ee > 0, er / np.where(ee > 0, ee, 1.0), 0.0)
        return c[..., None]
    return np.einsum("...ij,...j->...i", np.linalg.pinv(E), rhs)


def rmse(
    t: np.ndarray, err: np.ndarray, *, after: float = 0.0, until: float | None = None
) -> float:
    """Time-weighted root-mean-square of ``err`` on ``[after, until]``, trapezoid rule in time.

    ``sqrt(int mean_j err_j(t)^2 dt / (until - after))`` over the samples in the window, so the
    value does not depend on how densely the record is sampled (a uniform-sample mean would
    weight the t = 0 spike by the sampling stride). ``err`` may have shape (T,) or (T, k);
    components are averaged together. A window of one sample (or of zero length) has no time
    average: the RMSE is undefined there, ``nan`` (issue 25), never that sample's value.
    """
    t = np.asarray(t, dtype=float)
    e = np.asarray(err, dtype=float).reshape(len(t), -1)
    stop = float(t[-1]) if until is None else until
    mask = (t >= after) & (t <= stop)
    if not mask.any():
        raise ValueError(f"after: expected a time <= {t[-1]:g}, got {after:g}")
    tt, sq = t[mask], np.mean(e[mask] ** 2, axis=1)
    if tt.size == 1 or tt[-1] <= tt[0]:
        return math.nan
    return float(np.sqrt(np.trapezoid(sq, tt) / (tt[-1] - tt[0])))


class RmseStream:
    """:func:`rmse` of a record that arrives in consecutive blocks (``add(t, err)``), without
    keeping it: the same trapezoid sum, carried across blocks by the last sample.

    ``value()`` equals ``rmse(t, err, after=after, until=until)`` of the concatenated record to
    rounding (tests/metrics check it); blocks must come in time order.
    """

    def __init__(self, *, after: float = 0.0, until: float | None = None) -> None:
        self.after, self.until = float(after), until
        self.area = 0.0
        self.first: float | None = None  # (t, mean err^2) of the first sample in the window
        self.last: tuple[float, float] | None = None
        self.t_end: float | None = None

    def add(self, t: np.ndarray, err: np.ndarray) -> None:
        t = np.asarray(t, dtype=float)
        if not t.size:
            return
        self.t_end = float(t[-1])
        e = np.asarray(err, dtype=float).reshape(len(t), -1)
        stop = np.inf if self.until is None else self.until
        mask = (t >= self.after) & (t <= stop)
        if not mask.any():
            return
        tt, sq = t[mask], np.mean(e[mask] ** 2, axis=1)
        if self.last is not None:  # the interval from the previous block's last sample
            tt, sq = np.concatenate([[self.last[0]], tt]), np.concatenate([[self.last[1]], sq])
        elif self.first is None:
            self.first = (float(tt[0]), float(sq[0]))
        if tt.size > 1:
            self.area += float(np.trapezoid(sq, tt))
        self.last = (float(tt[-1]), float(sq[-1]))

    def value(self) -> float:
        """The RMSE so far (``ValueError`` naming ``after`` when no sample is in the window)."""
        if self.first is None or self.last is None:
            end = "no samples" if self.t_end is None else f"{self.t_end:g}"
            raise ValueError(f"after: expected a time <= {end}, got {self.after:g}")
        span = self.last[0] - self.first[0]
        if span <= 0:  # one sample: undefined, as in rmse
            return math.nan
        return float(np.sqrt(self.area / span))


def settling_time(t: np.ndarray, err: np.ndarray, band: float, *, start: float = 0.0) -> float:
    """Time from ``start`` after which ``|err|`` stays within ``band`` to the end of the record.

    Returns ``inf`` when the last sample is outside the band (never settles).
    """
    t = np.asarray(t)
    e = np.abs(np.asarray(err, dtype=float))
    if e.ndim > 1:
        e = e.max(axis=tuple(range(1, e.ndim)))
    mask = t >= start
    tt, ee = t[mask], e[mask]
    if ee.size == 0 or ee[-1] > band:
        return float("inf")
    outside = np.nonzero(ee > band)[0]
    if outside.size == 0:
        return 0.0
    k = outside[-1]
    # linear interpolation of the last crossing into the band
    t0, t1, e0, e1 = tt[k], tt[k + 1], ee[k], ee[k + 1]
    cross = t0 + (e0 - band) / (e0 - e1) * (t1 - t0) if e0 != e1 else t1
    return float(cross - start)


def overshoot(y: np.ndarray, *, initial: float, final: float) -> float:
    """Peak overshoot in percent: how far ``y`` goes past ``final``, relative to the step size.

    ``100 * max(0, max((y - final) * sign(final - initial))) / |final - initial|``.
    """
    y = np.asarray(y, dtype=float)
    step = final - initial
    if step == 0:
        raise ValueError("final: expected a value different from initial")
    past = (y - final) * np.sign(step)
    return float(100.0 * max(0.0, past.max()) / abs(step))


def error_overshoot(t: np.ndarray, err: np.ndarray, band: float) -> float:
    """Largest re-excursion of a decaying error after it first enters the band, in percent of
    its initial value.

    ``100 * max_{t >= t_in} (e(t) - min_{t_in <= s <= t} e(s)) / e(0)`` with ``t_in`` the first
    time ``e <= band``: how far the error climbs back above the lowest level it had reached.
    0 for an error that decays without re-excursion, and it grows when a fault pushes the error
    up again (unlike an overshoot measured only before the fault). ``nan`` if it never enters.
    """
    e = np.abs(np.asarray(err, dtype=float))
    if e[0] == 0:
        return 0.0
    inside = np.nonzero(e <= band)[0]
    if inside.size == 0:
        return float("nan")
    tail = e[inside[0] :]
    rise = tail - np.minimum.accumulate(tail)
    return float(100.0 * rise.max() / e[0])


def rejection_time(t: np.ndarray, err: np.ndarray, band: float, *, event: float) -> float:
    """Time after ``event`` (fault onset or clearance) until ``|err|`` is back in band for good.

    "For good" means to the end of the given record, so cut the record at the next event.
    0 when the event never pushes the error out; ``inf`` when it has not recovered by the end.
    """
    return settling_time(t, err, band, start=event)


def itae(t: np.ndarray, err: np.ndarray) -> float:
    """Integral of time-weighted absolute error, ``int t |err(t)| dt`` (trapezoid rule).

    On the worst follower's hull distance ``max_i dist(s_i, Co{v_k})`` (eqs. (11)-(12)) it is
    the tuning objective of :mod:`fodesign.tune`: late errors weigh more than the transient.
    """
    t = np.asarray(t, dtype=float)
    return float(np.trapezoid(t * np.abs(np.asarray(err, dtype=float)), t))


def control_effort(t: np.ndarray, u: np.ndarray) -> float:
    """Integral of the squared control norm, ``int ||u(t)||^2 dt`` (trapezoid rule)."""
    u = np.asarray(u, dtype=float)
    sq = (u**2).reshape(len(t), -1).sum(axis=1)
    return float(np.trapezoid(sq, t))


#: Settling band on the containment error dist(s_i, Co{v_k}) (state units), the bands of the
#: sensitivity check, and the end of the named ``transient`` window (s).
BAND = 0.05
BANDS = (0.02, 0.05, 0.10)
TRANSIENT = 5.0
#: The observer-decay fit starts here (s), or at half the record if that is shorter.
OBSERVER_FIT_START = 2.0
#: A decay law is named only when its fit reaches this R^2 (else "undetermined").
LAW_R2 = 0.9
WINDOWS = ("transient", "pre_fault", "fault", "post_fault")
#: ``tail_max_error`` is the worst hull distance on this last fraction of the record.
TAIL = 0.2


def fault_window(scenario) -> tuple[float, float] | None:
    """Earliest onset and latest clearance over the followers' fault windows (None: no faults).

    The actuator faults of (4) (``u^F = beta^F u + u_s`` on each follower's window).
    """
    spans = [(w.start, w.end) for f in scenario.followers for w in f.faults]
    if not spans:
        return None
    return min(a for a, _ in spans), max(b for _, b in spans)


def named_windows(
    t_end: float, schedule: tuple[float, float] | None, *, transient: float = TRANSIENT
) -> dict[str, tuple[float, float] | None]:
    """The named windows of a record ``[0, t_end]`` from the scenario's fault schedule.

    ``transient`` = [0, min(transient, onset)], ``pre_fault`` = [transient end, onset],
    ``fault`` = [onset, clearance], ``post_fault`` = [clearance, t_end], each cut at ``t_end``;
    a window that is empty on the record is None. Without a schedule ``pre_fault`` runs to the
    end. The same windows are used with and without the faults applied, so the two runs are
    compared on the same spans.
    """
    onset, clear = (t_end, t_end) if schedule is None else schedule
    tr = min(transient, onset, t_end)
    spans = {"transient": (0.0, tr), "pre_fault": (tr, min(onset, t_end)),
             "fault": (min(onset, t_end), min(clear, t_end)), "post_fault": (min(clear, t_end),
                                                                            t_end)}  # fmt: skip
    return {k: (float(a), float(b)) if b > a else None for k, (a, b) in spans.items()}


def recovery_time(t: np.ndarray, err: np.ndarray, band: float, *, onset: float) -> float:
    """Time from the fault onset to the error's last exit from the band at or after the onset.

    The last time ``|err| > band`` on ``[onset, end]`` minus ``onset`` (interpolated): 0 when the
    fault never pushes the error out of the band, ``inf`` when it is outside at the end.
    """
    return settling_time(t, err, band, start=onset)


def peak_excursion(t: np.ndarray, err: np.ndarray, window: tuple[float, float]) -> float:
    """Largest value of ``err`` (the worst follower's hull distance) over ``window``."""
    t = np.asarray(t)
    mask = (t >= window[0]) & (t <= window[1])
    return float(np.max(np.abs(np.asarray(err)[mask]))) if mask.any() else math.nan


def decay_fit(t: np.ndarray, err: np.ndarray, window: tuple[float, float]) -> dict:
    """Fit ``|err|`` on ``window`` by an exponential and by a power law, and name the better.

    Least squares of ``ln e`` on ``t`` (``e ~ exp(-rate t)``) and of ``ln e`` on ``ln t``
    (``e ~ t^-exponent``); ``law`` is the one with the larger R^2 when it reaches
    :data:`LAW_R2`, else ``"undetermined"``. The paper calls the observer's decay "practically
    exponential" (section 5.2, Fig. 14).
    """
    t = np.asarray(t, dtype=float)
    e = np.abs(np.asarray(err, dtype=float))
    mask = (t >= window[0]) & (t <= window[1]) & (e > 0) & (t > 0)
    out = {"window": [float(window[0]), float(window[1])], "exp_rate": None, "exp_r2": None,
           "power_exponent": None, "power_r2": None, "law": "undetermined"}  # fmt: skip
    if mask.sum() < 3:
        return out
    le = np.log(e[mask])
    for key, x in (("exp", t[mask]), ("power", np.log(t[mask]))):
        slope, icpt = np.polyfit(x, le, 1)
        ss = float(np.sum((le - le.mean()) ** 2))
        r2 = 1.0 - float(np.sum((le - (slope * x + icpt)) ** 2)) / ss if ss > 0 else 1.0
        out["exp_rate" if key == "exp" else "power_exponent"] = float(-slope)
        out[f"{key}_r2"] = r2
    best = "exponential" if out["exp_r2"] >= out["power_r2"] else "power"
    if max(out["exp_r2"], out["power_r2"]) >= LAW_R2:
        out["law"] = best
    return out


def observer_true_error(
    observers: np.ndarray, leaders: np.ndarray, hull_weights: np.ndarray
) -> np.ndarray:
    """``||Upsilon_i - sum_k xi_ik v_k||`` over all followers (Frobenius norm per sample).

    The true estimation error of the observers (6) against the point of the hull each follower
    is meant to reach (Lemma 6: ``xi = -Omega1^-1 Omega2``); the disagreement ``Y~`` of (13)
    only measures how the observers disagree with their neighbours.
    """
    target = np.einsum("ik,tkn->tin", np.asarray(hull_weights, dtype=float), leaders)
    return np.linalg.norm((observers - target).reshape(len(observers), -1), axis=1)


def _settling_sensitivity(t, worst, bands, start: float = 0.0) -> dict[str, float]:
    return {f"{b:g}": settling_time(t, worst, b, start=start) for b in bands}


def chatter_index(t: np.ndarray, u: np.ndarray, *, after: float = 0.0) -> float:
    """``max |Delta^2 u| / max |Delta u|`` over the grid on ``t >= after`` (all components).

    For a smooth input sampled at step h the ratio is of order h (second differences ~ h^2 u'',
    first ~ h u'); an input that flips sign from step to step (chattering of sgn, tanh(k x))
    gives about 2. 0 for a constant input.
    """
    t = np.asarray(t)
    x = np.asarray(u, dtype=float).reshape(len(t), -1)[t >= after]
    if len(x) < 3:  # no second difference: undefined, not 0 (smooth)
        return math.nan
    d1 = np.abs(np.diff(x, axis=0)).max()
    return float(np.abs(np.diff(x, n=2, axis=0)).max() / d1) if d1 > 0 else 0.0


def leader_motion(t: np.ndarray, leaders: np.ndarray, window: tuple[float, float]) -> dict:
    """How much the leaders move on ``window``: largest speed ``max_k |dv_k/dt|`` (finite
    differences on the grid) and largest displacement ``max_k |v_k(b) - v_k(a)|``."""
    t = np.asarray(t)
    mask = (t >= window[0]) & (t <= window[1])
    v, tt = leaders[mask], t[mask]
    if len(tt) < 2:
        return {"window": list(window), "speed_max": 0.0, "displacement": 0.0}
    speed = np.linalg.norm(np.diff(v, axis=0), axis=-1) / np.diff(tt)[:, None]
    return {"window": [float(window[0]), float(window[1])], "speed_max": float(speed.max()),
            "displacement": float(np.linalg.norm(v[-1] - v[0], axis=-1).max())}  # fmt: skip


def leader_speed(t: np.ndarray, leaders: np.ndarray, window: tuple[float, float]) -> dict:
    """How fast the hull ``Co{v_k}`` of (11)-(12) moves on ``window``: a moving-hull measure.

    The speed of leader k is ``|dv_k/dt|``, by second-order finite differences on the whole
    grid (``numpy.gradient``: central inside, one-sided at the ends), so a window edge does not
    lose a sample. The hull speed at time t is the mean of the leaders' speeds (for a hull
    that translates, its speed). On the samples inside ``window``, ``speed_min``, ``speed_mean``
    (time average, trapezoid rule) and ``speed_max`` are the minimum, mean and maximum of the
    hull speed; ``displacement`` is ``max_t min_k |v_k(t) - v_k(a)|`` over the window, with
    ``v_k(a)`` the first sample in it: the farthest that every leader has got from where it
    started the window (for a translating hull, its largest translation). Unlike
    :func:`leader_motion` (largest speed and end-to-end displacement of any one leader),
    ``speed_min`` bounded away from zero says the hull never stops: containment is tracking.

    Parameters
    ----------
    t : (T,) times; leaders : (T, R, n) leader states v_k of (4).
    window : (a, b), the measuring window (s).

    Returns
    -------
    dict
        ``window`` [a, b], ``speed_min``, ``speed_mean``, ``speed_max``, ``displacement`` (all
        0 when the window holds fewer than two samples).
    """
    t = np.asarray(t, dtype=float)
    v = np.asarray(leaders, dtype=float)
    a, b = float(window[0]), float(window[1])
    mask = (t >= a) & (t <= b)
    out = {"window": [a, b], "speed_min": 0.0, "speed_mean": 0.0, "speed_max": 0.0,
           "displacement": 0.0}  # fmt: skip
    if mask.sum() < 2:
        return out
    dv = np.gradient(v, t, axis=0, edge_order=2 if len(t) > 2 else 1)
    hull = np.linalg.norm(dv, axis=-1).mean(axis=1)[mask]
    tt, vw = t[mask], v[mask]
    out.update(
        speed_min=float(hull.min()),
        speed_max=float(hull.max()),
        speed_mean=float(np.trapezoid(hull, tt) / (tt[-1] - tt[0])),
        displacement=float(np.linalg.norm(vw - vw[0], axis=-1).min(axis=1).max()),
    )
    return out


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
) -> dict:
    """The containment metrics of one record on its full grid (JSON-ready dict).

    Parameters
    ----------
    t : (T,) times; followers : (T, Q, n) states s_i; leaders : (T, R, n) states v_k (4).
    band : settling band on the worst follower's dist(s_i, Co{v_k}) (eqs. (11)-(12)).
    transient : end of the ``transient`` window (s), see :func:`named_windows`.
    schedule : the scenario's fault schedule (onset, clearance) that names the windows.
    faults : whether the faults acted on this run; ``recovery_time`` and ``peak_excursion``
        are 0 without them (nothing to recover from).
    controls : (T, Q, n) inputs u_i of (9) for ``max_abs_u`` and ``effort``.
    """
    t = np.asarray(t, dtype=float)
    d = np.stack([hull_distance(followers[:, i], leaders) for i in range(followers.shape[1])], 1)
    worst = d.max(axis=1)
    wins = named_windows(float(t[-1]), schedule, transient=transient)
    onset = schedule[0] if (faults and schedule is not None and schedule[0] < t[-1]) else None
    u = np.zeros((len(t), 0)) if controls is None else np.asarray(controls, dtype=float)
    # after the transient: undefined (None) when the record ends at or before it (issue 25)
    late = float(t[-1]) > transient
    after = min(transient, float(t[-1]))
    return {
        "rmse": _defined(rmse(t, d)),
        "rmse_windows": {
            k: None if w is None else _defined(rmse(t, d, after=w[0], until=w[1]))
            for k, w in wins.items()
        },  # fmt: skip
        "rmse_after_transient": _defined(rmse(t, d, after=after)) if late else None,
        "itae": itae(t, worst),
        "windows": {k: None if w is None else list(w) for k, w in wins.items()},
        "transient": transient,
        "band": band,
        "settling_time": settling_time(t, worst, band),
        "settling_band_sensitivity": _settling_sensitivity(t, worst, BANDS),
        "overshoot_percent": error_overshoot(t, worst, band),
        "fault_window": None if onset is None else [float(schedule[0]), float(schedule[1])],
        "recovery_time": 0.0 if onset is None else recovery_time(t, worst, band, onset=onset),
        "peak_excursion": 0.0
        if onset is None
        else _defined(peak_excursion(t, worst, wins["fault"])),
        "recovery_band_sensitivity": None
        if onset is None
        else _settling_sensitivity(t, worst, BANDS, start=onset),
        "max_abs_u": float(np.nanmax(np.abs(u))) if u.size else 0.0,
        "max_abs_u_after_transient": (float(np.nanmax(np.abs(u[t >= after]))) if u.size else 0.0)
        if late
        else None,
        "chatter_index": {
            "whole": _defined(chatter_index(t, u)) if u.size else 0.0,
            "after_transient": (_defined(chatter_index(t, u, after=after)) if u.size else 0.0)
            if late
            else None,
        },
        "leader_motion": leader_motion(
            t, leaders, (min(transient, float(t[-1]) / 2), float(t[-1]))
        ),  # fmt: skip
        "effort": control_effort(t, u) if u.size else 0.0,
        "final_error": float(worst[-1]),
        "tail_window": [float(t[-1] - TAIL * (t[-1] - t[0])), float(t[-1])],
        "tail_max_error": float(worst[t >= t[-1] - TAIL * (t[-1] - t[0])].max()),
    }


def trajectory_metrics(
    traj,
    *,
    faults: bool | None = None,
    band: float = BAND,
    transient: float = TRANSIENT,
    hull_weights: np.ndarray | None = None,
) -> dict:
    """The metrics of a completed run, on every saved sample, as a JSON-ready dict.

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
    t, F, L = traj.t, traj.followers, traj.leaders
    schedule = fault_window(traj.scenario) if traj.scenario is not None else None
    m = containment_metrics(t, F, L, band=band, transient=transient, schedule=schedule,
                            faults=faults, controls=traj.controls)  # fmt: skip
    m["control_effort"] = m["effort"]
    m["save_every"] = int(traj.options.get("save_every", 1))
    worst = traj.containment_error.max(axis=1)
    onset = clear = None
    if m["fault_window"] is not None:
        a, b = m["fault_window"]
        seg = t < b  # the clearance belongs to the next segment
        onset = settling_time(t[seg], worst[seg], band, start=a)
        clear = settling_time(t, worst, band, start=b) if b < t[-1] else None
    m["rejection_onset"], m["rejection_clearance"] = onset, clear
    m.update(_observer_metrics(traj, band, hull_weights))
    return m


def _observer_metrics(traj, band: float, hull_weights) -> dict:
    t, obs = traj.t, traj.observer_error
    if obs is None:
        return {"observer_convergence": None, "observer_true_convergence": None,
                "observer_band_sensitivity": None, "observer_true_band_sensitivity": None,
                "observer_error_ratio": None, "observer_decay": None}  # fmt: skip
    start = min(OBSERVER_FIT_START, float(t[-1]) / 2)
    out = {"observer_convergence": settling_time(t, obs, band),
           "observer_band_sensitivity": _settling_sensitivity(t, obs, BANDS),
           "observer_decay": decay_fit(t, obs, (start, float(t[-1]))),
           "observer_true_convergence": None, "observer_true_band_sensitivity": None,
           "observer_error_ratio": None}  # fmt: skip
    if hull_weights is not None and traj.observers is not None:
        true = observer_true_error(traj.observers, traj.leaders, hull_weights)
        out["observer_true_convergence"] = settling_time(t, true, band)
        out["observer_true_band_sensitivity"] = _settling_sensitivity(t, true, BANDS)
        ok = obs > 1e-300
        out["observer_error_ratio"] = float(np.max(true[ok] / obs[ok])) if ok.any() else None
    return out
