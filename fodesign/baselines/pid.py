"""Classical PID baseline of section 5.2 (``K_p = 0.8``, ``K_i = 0.5``, ``K_d = 0.2``).

Per component ``k`` of the tracking error ``e = r_i - s_i`` (:mod:`fodesign.baselines.base`)::

    u_k = K_p,k e_k + K_i,k I_k + K_d,k e_dot_f,k,     e_dot_f,k = (e_k - x_f,k) / T_f,
    D^1 x_f,k = e_dot_f,k,     D^1 I_k = e_k                                (no anti-windup)
    D^1 I_k = e_k - max(e_k I_k, 0) I_k / L_k^2                     (integral_limit L_k)

the integral ``I`` and the derivative filter ``x_f`` are ordinary (integer-order) states. The
filtered derivative is ``s / (T_f s + 1)`` applied to ``e``; ``x_f`` starts at ``e(0)`` so the
derivative is 0 at ``t = 0`` (no derivative kick) and ``I`` starts at 0. The gains are per axis
(``K_p,k``: a number for every axis or one per state component) and **shared by all
followers**: the baseline has one law, applied by every follower to its own error (section
5.2). The paper gives the gains only; ``T_f`` is not given (default 0.05 s: a decade above the
loop's ~1 s time scale and ``h / T_f = 0.02`` at the default step, well inside the explicit
solver's stability region).

**Anti-windup** (not in the paper; off by default, so section 5.2's law is unchanged) is a
smooth conditional integration: while the error drives ``|I_k|`` outwards (``e_k I_k > 0``)
integration slows by the factor ``1 - (I_k / L_k)^2`` and stops at ``|I_k| = L_k``; an error
that drives it back integrates at the full rate (the integrator unwinds at once). The right-hand
side is continuous and locally Lipschitz (piecewise polynomial, unlike the switched "stop
integrating when saturated" rule), so the ODE is well posed and the explicit PECE solver keeps
its order away from the zero crossings of ``e_k``; ``[-L_k, L_k]`` is invariant (the field
vanishes on its boundary when pointing out) and attractive from outside, so a discrete step
that lands slightly beyond ``L_k`` is pulled back. Near the bound the integrator's rate is
``2 |e_k| / L_k``: with the explicit solver keep ``L_k >= 2 h max|e_k|`` (e.g. ``L >= 0.2``
at ``h = 1e-3`` and errors up to 100), or use ``method: trapezoid``.
"""

from __future__ import annotations

import functools

import casadi as ca
import numpy as np

from fodesign.baselines.base import Baseline, bind_law, per_axis
from fodesign.controller_names import PID
from fodesign.options import integer, positive
from fodesign.scenario.baselines import FILTER_TIME, KD, KI, KP, Gain

__all__ = [
    "FILTER_TIME", "KD", "KI", "KP", "pid_baseline", "pid_law", "pid_parametric_law",
    "pid_theta",
]  # fmt: skip


def _record(g: tuple[float, ...]) -> float | list[float]:
    """A gain for the record: one number when every axis has it."""
    return g[0] if len(set(g)) == 1 else list(g)


@functools.lru_cache(maxsize=32)
def pid_parametric_law(n: int, anti_windup: bool) -> ca.Function:
    """``pid(e, x, theta) -> (u, dx)``: :func:`pid_law` with its numbers as ``theta`` =
    ``[K_p (n), K_i (n), K_d (n), T_f, L (n, with anti_windup only)]`` (:func:`pid_theta`).

    One Function per ``(n, anti_windup)``: the gains never rebuild it.
    """
    e, x = ca.SX.sym("e", n), ca.SX.sym("x", 2 * n)
    th = ca.SX.sym("theta", 3 * n + 1 + (n if anti_windup else 0))
    kp, ki, kd, tf = th[:n], th[n : 2 * n], th[2 * n : 3 * n], th[3 * n]
    integ, filt = x[:n], x[n:]
    de = (e - filt) / tf
    u = ca.vertcat(*[kp[k] * e[k] + ki[k] * integ[k] + kd[k] * de[k] for k in range(n)])
    if not anti_windup:
        di = e
    else:
        lim = th[3 * n + 1 :]
        di = ca.vertcat(*[e[k] - ca.fmax(e[k] * integ[k], 0.0) * integ[k] / (lim[k] * lim[k])
                          for k in range(n)])  # fmt: skip
    return ca.Function("pid_p", [e, x, th], [u, ca.vertcat(di, de)], ["e", "x", "theta"],
                       ["u", "dx"])  # fmt: skip


def pid_theta(
    n: int,
    *,
    kp: Gain = KP,
    ki: Gain = KI,
    kd: Gain = KD,
    filter_time: float = FILTER_TIME,
    integral_limit: Gain | None = None,
) -> np.ndarray:
    """``theta`` of :func:`pid_parametric_law` from the gains, each validated (names the key)."""
    kp_, ki_, kd_ = (per_axis(v, n, k) for k, v in (("kp", kp), ("ki", ki), ("kd", kd)))
    lim = () if integral_limit is None else per_axis(
        integral_limit, n, "integral_limit", positive=True)  # fmt: skip
    tf = positive(filter_time, "filter_time")
    return np.array([*kp_, *ki_, *kd_, tf, *lim], dtype=float)


def pid_law(
    n: int,
    *,
    kp: Gain = KP,
    ki: Gain = KI,
    kd: Gain = KD,
    filter_time: float = FILTER_TIME,
    integral_limit: Gain | None = None,
) -> ca.Function:
    """``pid(e, x) -> (u, dx)`` with ``x = [I (n), x_f (n)]`` (module docstring).

    ``kp``, ``ki``, ``kd`` (>= 0) and ``integral_limit`` (> 0, None = no anti-windup) are a
    number or ``n`` numbers, one per component.
    """
    theta = pid_theta(n, kp=kp, ki=ki, kd=kd, filter_time=filter_time,
                      integral_limit=integral_limit)  # fmt: skip
    return bind_law(pid_parametric_law(n, integral_limit is not None), theta, "pid")


def pid_baseline(
    n: int,
    *,
    kp: Gain = KP,
    ki: Gain = KI,
    kd: Gain = KD,
    filter_time: float = FILTER_TIME,
    integral_limit: Gain | None = None,
) -> Baseline:
    """The PID baseline for ``n``-dimensional followers (one law shared by all followers).

    Parameters
    ----------
    n : int
        State dimension per follower.
    kp, ki, kd : float or sequence of n floats
        Gains (section 5.2 defaults 0.8, 0.5, 0.2): one number for every component, or one per
        component (per axis).
    filter_time : float
        Time constant ``T_f`` of the derivative filter (not in the paper).
    integral_limit : float or sequence of n floats, optional
        Anti-windup bound ``L`` on each ``|I_k|`` (module docstring); None (default): none.

    Returns
    -------
    Baseline
        States ``int1..intn, filt1..filtn`` per follower.
    """
    n = integer(n, "n", lo=1)
    theta = pid_theta(n, kp=kp, ki=ki, kd=kd, filter_time=filter_time,
                      integral_limit=integral_limit)  # fmt: skip
    parametric = pid_parametric_law(n, integral_limit is not None)
    law = bind_law(parametric, theta, "pid")

    def initial(e0: np.ndarray) -> np.ndarray:
        return np.concatenate([np.zeros(n), np.asarray(e0, dtype=float)])

    labels = tuple(f"int{k + 1}" for k in range(n)) + tuple(f"filt{k + 1}" for k in range(n))
    params: dict[str, object] = {
        k: _record(per_axis(v, n, k)) for k, v in (("kp", kp), ("ki", ki), ("kd", kd))
    }
    params["filter_time"] = float(filter_time)
    if integral_limit is not None:  # recorded only when on: the default record is unchanged
        params["integral_limit"] = _record(per_axis(integral_limit, n, "integral_limit"))
    return Baseline(name=PID, law=law, state_labels=labels, initial=initial, parameters=params,
                    parametric=parametric, theta=theta)  # fmt: skip
