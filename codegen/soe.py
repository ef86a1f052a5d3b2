"""Sum-of-exponentials approximation of the fractional-integral kernel (bounded memory).

The Caputo system ``D^alpha x = f`` is the Volterra equation
``x(t) = x(0) + int_0^t K(t - s) f(s) ds`` with ``K(tau) = tau^(alpha-1) / Gamma(alpha)``
(Definitions 1-2 of the paper). The embedded integrator replaces ``K`` on
``[dt_min, horizon]`` by ``sum_l w_l exp(-lambda_l tau)``, so the whole history is carried by one
state per exponential (each obeys a first-order recursion) and memory does not grow with time.

Construction (trapezoid rule on the Laplace representation, as in Beylkin-Monzon and McLean):
``K(tau) = sin(pi alpha)/pi * int_R exp(-tau e^x + (1 - alpha) x) dx``. Nodes ``x_j = lo + j h``
give ``lambda_j = e^(x_j)``, ``w_j = sin(pi alpha)/pi h e^((1-alpha) x_j)``. The trapezoid
error decays like ``exp(-pi^2 / h)`` (the integrand is analytic for ``|Im x| < pi/2``); the
range ``[lo, hi]`` is cut where the tails drop below the tolerance: nodes to the right would
only matter for ``tau < dt_min``, and the infinitely many nodes left of ``lo`` have
``lambda tau << 1`` on the horizon, so their weights are summed (a geometric series) into one
mode with ``lambda = 0`` -- a plain running integral. The step ``h`` is then reduced until the
relative error, measured on a dense logarithmic grid of ``[dt_min, horizon]``, is at most
``tol``. About 45 modes give 1e-6, 65 give 1e-8, 90 give 1e-10 on ``[1e-3, 1e4]`` for any
``alpha`` in ``[0.1, 0.99]``.

Beyond ``horizon`` the approximation keeps a constant weight on very old history while ``K``
keeps decaying: memory older than the horizon is over-weighted (never forgotten abruptly).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from scipy.optimize import brentq
from scipy.special import gammaincc

#: Points per natural-log unit of the grid on which the error is measured.
_GRID_DENSITY = 200


def kernel(alpha: float, tau) -> np.ndarray:
    """Exact ``tau^(alpha-1) / Gamma(alpha)``."""
    tau = np.asarray(tau, dtype=float)
    return tau ** (alpha - 1.0) / math.gamma(alpha)


@dataclass(frozen=True, eq=False)
class SoeKernel:
    """``K(tau) ~ sum_l weights[l] exp(-rates[l] tau)`` on ``[dt_min, horizon]``.

    ``rates[0] == 0`` is the lumped slow mode. ``max_rel_error`` is measured, not estimated.
    """

    alpha: float
    dt_min: float
    horizon: float
    tol: float
    rates: np.ndarray
    weights: np.ndarray
    max_rel_error: float

    @property
    def n_modes(self) -> int:
        return int(self.rates.size)

    def __call__(self, tau) -> np.ndarray:
        tau = np.asarray(tau, dtype=float)
        return np.exp(-np.multiply.outer(tau, self.rates)) @ self.weights

    def relative_error(self, tau) -> np.ndarray:
        """``|approx / K - 1|`` at ``tau``."""
        return np.abs(self(tau) / kernel(self.alpha, tau) - 1.0)


def _check(name: str, value: float, lo: float, hi: float, *, lo_open=True, hi_open=True) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float | np.floating):
        raise ValueError(f"{name}: expected a number, got {value!r}")
    v = float(value)
    ok = math.isfinite(v) and (v > lo if lo_open else v >= lo) and (v < hi if hi_open else v <= hi)
    if not ok:
        lb, rb = "(" if lo_open else "[", ")" if hi_open else "]"
        raise ValueError(f"{name}: expected a value in {lb}{lo:g}, {hi:g}{rb}, got {value!r}")
    return v


def _slow_tail(beta: float, u: float) -> float:
    """``int_0^u s^(beta-1) (1 - e^-s) ds / Gamma(beta)`` for ``u <= 1`` (alternating series)."""
    acc, term_pow, fact = 0.0, u**beta, 1.0
    for k in range(1, 40):
        term_pow *= u
        fact *= k
        acc += (-1) ** (k + 1) * term_pow / (fact * (k + beta))
    return acc / math.gamma(beta)


def soe_kernel(
    alpha: float, *, dt_min: float, horizon: float, tol: float = 1e-8
) -> SoeKernel:
    """Sum of exponentials for ``tau^(alpha-1)/Gamma(alpha)`` with relative error ``<= tol``.

    Parameters
    ----------
    alpha : float
        Order in ``(0, 1]`` (``1`` gives the single mode ``lambda = 0, w = 1``: integration).
    dt_min : float
        Smallest step the integrator will take (the kernel is needed from ``dt_min`` on; the
        newest step is integrated exactly).
    horizon : float
        Largest time over which the error bound holds, ``> dt_min``.
    tol : float
        Relative error bound on ``[dt_min, horizon]``, in ``[1e-13, 1e-2]``.

    Returns
    -------
    SoeKernel
    """
    alpha = _check("alpha", alpha, 0.0, 1.0, hi_open=False)
    dt_min = _check("dt_min", dt_min, 0.0, math.inf)
    horizon = _check("horizon", horizon, dt_min, math.inf)
    tol = _check("tol", tol, 1e-13, 1e-2, lo_open=False, hi_open=False)
    if alpha == 1.0:
        one = np.ones(1)
        return SoeKernel(alpha, dt_min, horizon, tol, np.zeros(1), one, 0.0)
    beta = 1.0 - alpha
    c = math.sin(math.pi * alpha) / math.pi

    # right end: the dropped nodes contribute Gamma(beta, dt_min e^hi)/Gamma(beta) at most
    u_hi = brentq(lambda u: math.log(gammaincc(beta, u)) - math.log(tol / 8), 1e-6, 300.0)
    hi = math.log(u_hi / dt_min)
    # left end: lumping nodes below lo into lambda = 0 errs by _slow_tail(beta, horizon e^lo)
    target = tol / 8
    u_lo = 1.0 if _slow_tail(beta, 1.0) <= target else math.exp(
        brentq(lambda lu: math.log(_slow_tail(beta, math.exp(lu))) - math.log(target), -300, 0)
    )
    lo = math.log(u_lo / horizon)

    decades = math.log(horizon / dt_min)
    tau = np.geomspace(dt_min, horizon, max(400, int(_GRID_DENSITY * decades)))
    exact = kernel(alpha, tau)
    h = 1.5 * math.pi**2 / math.log(1.0 / tol)  # then shrunk until the bound holds
    for _ in range(200):
        m = math.ceil((hi - lo) / h)
        x = lo + h * np.arange(m + 1)
        # weight of the nodes x_0 - h, x_0 - 2h, ...: c h e^(beta x_0) sum_j e^(-beta h j)
        w0 = c * h * math.exp(beta * x[0]) * math.exp(-beta * h) / -math.expm1(-beta * h)
        rates = np.concatenate([[0.0], np.exp(x)])
        weights = np.concatenate([[w0], c * h * np.exp(beta * x)])
        err = float(np.max(np.abs(np.exp(-np.outer(tau, rates)) @ weights / exact - 1.0)))
        if err <= tol:
            rates.flags.writeable = False
            weights.flags.writeable = False
            return SoeKernel(alpha, dt_min, horizon, tol, rates, weights, err)
        h *= 0.97
    raise ValueError(  # pragma: no cover - the trapezoid error is exp(-pi^2/h)
        f"tol: expected a tolerance reachable in double precision, got {tol:g}"
    )


# ----------------------------------------------------------------------------- integrators
def _steps(n_steps: int) -> int:
    if isinstance(n_steps, bool) or not isinstance(n_steps, int | np.integer) or n_steps < 0:
        raise ValueError(f"n_steps: expected a non-negative integer, got {n_steps!r}")
    return int(n_steps)


def integrate_full(
    alpha: float, rhs: Callable[[int, np.ndarray], np.ndarray], x0, dt: float, n_steps: int
) -> np.ndarray:
    """Explicit product-rectangle rule for ``D^alpha x = rhs(k, x_k)`` with the full history.

    ``x_{k+1} = x_0 + dt^alpha/Gamma(alpha+1) sum_{j<=k} ((k+1-j)^alpha - (k-j)^alpha) f_j``
    (the ABM predictor; O(n^2)). The reference of the embedded integrator.

    Returns
    -------
    ndarray, shape ``(n_steps + 1, dim)``
    """
    n = _steps(n_steps)
    x0 = np.atleast_1d(np.asarray(x0, dtype=float))
    k = np.arange(n + 1, dtype=float)
    b = np.diff(k**alpha)  # b_i = (i+1)^alpha - i^alpha, i = 0..n-1
    c = dt**alpha / math.gamma(alpha + 1.0)
    xs = np.empty((n + 1, x0.size))
    fs = np.empty((n, x0.size))
    xs[0] = x0
    for m in range(n):
        fs[m] = rhs(m, xs[m])
        xs[m + 1] = x0 + c * (b[m::-1] @ fs[: m + 1])
    return xs


def integrate_soe(
    soe: SoeKernel, rhs: Callable[[int, np.ndarray], np.ndarray], x0, dt: float, n_steps: int
) -> np.ndarray:
    """The embedded integrator (same recursion as ``<prefix>fint_advance``), constant ``dt``.

    ``x_{k+1} = x_0 + dt^alpha/Gamma(alpha+1) f_k + sum_l w_l y_l``, where each mode
    ``y_l = sum_{j<k} f_j int_{t_j}^{t_{j+1}} exp(-lambda_l (t_{k+1} - s)) ds`` obeys
    ``y_l <- e^{-lambda_l dt} (y_l + (1 - e^{-lambda_l dt})/lambda_l f_{k-1})``.
    """
    n = _steps(n_steps)
    x0 = np.atleast_1d(np.asarray(x0, dtype=float))
    lam, w = soe.rates, soe.weights
    a = np.exp(-lam * dt)
    with np.errstate(divide="ignore", invalid="ignore"):
        b = np.where(lam > 0, -np.expm1(-lam * dt) / lam, dt)
    c = dt**soe.alpha / math.gamma(soe.alpha + 1.0)
    y = np.zeros((lam.size, x0.size))
    f_prev = np.zeros(x0.size)
    b_prev = np.zeros_like(b)  # before the first step there is no previous interval
    xs = np.empty((n + 1, x0.size))
    xs[0] = x0
    for m in range(n):
        f = np.asarray(rhs(m, xs[m]), dtype=float)
        y = a[:, None] * y + (a * b_prev)[:, None] * f_prev
        xs[m + 1] = x0 + c * f + w @ y
        f_prev, b_prev = f, b
    return xs
