"""How the leaders (and so the hull Co{v_k} of (11)-(12)) move over a window."""

from __future__ import annotations

import numpy as np

from fodesign.metrics.results import LeaderMotion


def leader_motion(t: np.ndarray, leaders: np.ndarray, window: tuple[float, float]) -> LeaderMotion:
    """How much the leaders move on ``window``: largest speed ``max_k |dv_k/dt|`` (finite
    differences on the grid) and largest displacement ``max_k |v_k(b) - v_k(a)|``."""
    t = np.asarray(t)
    mask = (t >= window[0]) & (t <= window[1])
    v, tt = leaders[mask], t[mask]
    span = (float(window[0]), float(window[1]))
    if len(tt) < 2:
        return LeaderMotion(span, 0.0, 0.0)
    speed = np.linalg.norm(np.diff(v, axis=0), axis=-1) / np.diff(tt)[:, None]
    return LeaderMotion(span, float(speed.max()),
                        float(np.linalg.norm(v[-1] - v[0], axis=-1).max()))  # fmt: skip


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
