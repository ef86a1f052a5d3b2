"""Time integrals of a record: RMSE (whole and streamed), ITAE, control effort."""

from __future__ import annotations

import math

import numpy as np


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
    return rmse_of_squares(t, np.mean(e**2, axis=1), after=after, until=until)


def rmse_of_squares(
    t: np.ndarray, sq: np.ndarray, *, after: float = 0.0, until: float | None = None
) -> float:
    """:func:`rmse` from the per-sample mean squares ``sq = mean_j err_j(t)^2`` (shape (T,)),
    so that the windows of one record share a single pass over it."""
    t = np.asarray(t, dtype=float)
    stop = float(t[-1]) if until is None else until
    mask = (t >= after) & (t <= stop)
    if not mask.any():
        raise ValueError(f"after: expected a time <= {t[-1]:g}, got {after:g}")
    tt, sq = t[mask], np.asarray(sq, dtype=float)[mask]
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
