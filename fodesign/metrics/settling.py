"""Settling, overshoot, recovery and chatter of an error or input record."""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from fodesign.metrics.results import BandTimes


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


def band_sensitivity(
    t: np.ndarray, err: np.ndarray, bands: Sequence[float], *, start: float = 0.0
) -> BandTimes:
    """:func:`settling_time` from ``start`` for each of ``bands``."""
    return BandTimes(tuple(bands), tuple(settling_time(t, err, b, start=start) for b in bands))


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
