"""The observers (6): their decay law, their true error against the hull point, their settling."""

from __future__ import annotations

import numpy as np

from fodesign.metrics.results import DecayFit, ObserverMetrics
from fodesign.metrics.settling import band_sensitivity, settling_time
from fodesign.metrics.windows import BANDS

#: The observer-decay fit starts here (s), or at half the record if that is shorter.
OBSERVER_FIT_START = 2.0
#: A decay law is named only when its fit reaches this R^2 (else "undetermined").
LAW_R2 = 0.9


def decay_fit(t: np.ndarray, err: np.ndarray, window: tuple[float, float]) -> DecayFit:
    """Fit ``|err|`` on ``window`` by an exponential and by a power law, and name the better.

    Least squares of ``ln e`` on ``t`` (``e ~ exp(-rate t)``) and of ``ln e`` on ``ln t``
    (``e ~ t^-exponent``); ``law`` is the one with the larger R^2 when it reaches
    :data:`LAW_R2`, else ``"undetermined"``. The paper calls the observer's decay "practically
    exponential" (section 5.2, Fig. 14).
    """
    t = np.asarray(t, dtype=float)
    e = np.abs(np.asarray(err, dtype=float))
    mask = (t >= window[0]) & (t <= window[1]) & (e > 0) & (t > 0)
    span = (float(window[0]), float(window[1]))
    if mask.sum() < 3:
        return DecayFit(span, None, None, None, None, "undetermined")
    le = np.log(e[mask])
    fit = {}
    for key, x in (("exp", t[mask]), ("power", np.log(t[mask]))):
        slope, icpt = np.polyfit(x, le, 1)
        ss = float(np.sum((le - le.mean()) ** 2))
        r2 = 1.0 - float(np.sum((le - (slope * x + icpt)) ** 2)) / ss if ss > 0 else 1.0
        fit[key] = (float(-slope), r2)
    (rate, exp_r2), (exponent, power_r2) = fit["exp"], fit["power"]
    best = "exponential" if exp_r2 >= power_r2 else "power"
    law = best if max(exp_r2, power_r2) >= LAW_R2 else "undetermined"
    return DecayFit(span, rate, exp_r2, exponent, power_r2, law)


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


def observer_metrics(traj, band: float, hull_weights: np.ndarray | None) -> ObserverMetrics | None:
    """The observer part of :func:`fodesign.metrics.trajectory_metrics` (None: no observers)."""
    t, obs = traj.t, traj.observer_error
    if obs is None:
        return None
    start = min(OBSERVER_FIT_START, float(t[-1]) / 2)
    out = ObserverMetrics(convergence=settling_time(t, obs, band),
                          band_sensitivity=band_sensitivity(t, obs, BANDS),
                          decay=decay_fit(t, obs, (start, float(t[-1]))))  # fmt: skip
    if hull_weights is None or traj.observers is None:
        return out
    true = observer_true_error(traj.observers, traj.leaders, hull_weights)
    ok = obs > 1e-300
    return ObserverMetrics(
        convergence=out.convergence,
        band_sensitivity=out.band_sensitivity,
        decay=out.decay,
        true_convergence=settling_time(t, true, band),
        true_band_sensitivity=band_sensitivity(t, true, BANDS),
        error_ratio=float(np.max(true[ok] / obs[ok])) if ok.any() else None,
    )
