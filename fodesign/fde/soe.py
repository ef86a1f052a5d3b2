"""Sum-of-exponentials (SOE) kernel with an a-priori (certified) error bound.

The Caputo system D^α y = f is the Volterra equation y(t) = y0 + ∫_0^t K(t − s) f(s) ds with
K(τ) = τ^{α−1}/Γ(α) (the paper's Definitions 1–2).  The Laplace representation

    K(τ) = sin(πα)/π ∫_ℝ exp(−τ eˣ + βx) dx,   β = 1 − α,

discretised by the trapezoid rule on x_j = lo + j s (Beylkin–Monzon, McLean), gives
K(τ) ≈ Σ_l w_l exp(−λ_l τ) with λ_j = e^{x_j}, w_j = sin(πα)/π · s · e^{βx_j}; the infinitely
many nodes left of ``lo`` are summed (a geometric series) into one mode with λ = 0.  Every term
of the relative error on [δ, T] has a bound that holds for *every* τ there, not only on a
sampling grid:

* discretisation: the integrand is analytic in the strip |Im x| < π/2 with
  ∫|f(x + iy)| dx = (cos y)^{−β} ∫ f, so (Trefethen–Weideman 2014, Thm 5.1) the infinite
  trapezoid sum errs by at most  2 (cos a)^{−β} / (e^{2πa/s} − 1)  relative, for any a < π/2
  (minimised over a);
* right cut (nodes beyond the last, x > x_M): the integrand decreases there, so the dropped
  sum is below ∫_{x_M}^∞, i.e. Q(β, δ e^{x_M}) relative (regularised upper Γ), worst at τ = δ;
* left lumping (nodes below x_0 taken with e^{−λτ} = 1): the error integrand increases in x,
  so it is below ∫_{−∞}^{x_0}, i.e. (1/Γ(β)) ∫_0^{T e^{x_0}} u^{β−1}(1 − e^{−u}) du, worst at
  τ = T.

Their sum (plus a rounding allowance) is :attr:`SoeKernel.bound`; the tests also measure the
error on a dense grid.  Orders share one node set (:func:`soe_nodes`), so a solver with mixed
orders keeps one set of modes per state.  Beyond T the λ = 0 mode over-weights very old history
(never forgets it abruptly).  At α = 1, K ≡ 1: the single mode λ = 0, w = 1 is exact.

This module is the one SOE of the toolkit: :mod:`fodesign.fde.soe_history` builds the solver's
short-memory history on it, and the embedded controller's integrator can use the same kernels.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np
from scipy.optimize import brentq
from scipy.special import gammaincc

from fodesign.solver_names import SOE_TOL_MAX as TOL_MAX
from fodesign.solver_names import SOE_TOL_MIN as TOL_MIN

from .exceptions import FdeInputError

_A_GRID = np.linspace(0.02, 0.999, 400) * (math.pi / 2)  # strip half-widths tried
_ROUNDING = 64 * np.finfo(float).eps  # allowance per weight for summing ~100 positive terms


def kernel(alpha: float, tau) -> np.ndarray:
    """Exact K(τ) = τ^{α−1}/Γ(α)."""
    return np.asarray(tau, dtype=float) ** (alpha - 1.0) / math.gamma(alpha)


@dataclass(frozen=True, eq=False)
class SoeKernel:
    """K(τ) ≈ Σ_l ``weights[l]`` exp(−``rates[l]`` τ) on [``dt_min``, ``horizon``].

    ``rates[0] == 0`` is the lumped slow mode.  ``bound`` is the certified relative error
    bound (module doc), valid for every τ in the interval; ``bound <= tol``.
    """

    alpha: float
    dt_min: float
    horizon: float
    tol: float
    rates: np.ndarray
    weights: np.ndarray
    bound: float

    @property
    def n_modes(self) -> int:
        return int(self.rates.size)

    @property
    def max_rel_error(self) -> float:
        """Alias of :attr:`bound` (the name the embedded integrator used)."""
        return self.bound

    def __call__(self, tau) -> np.ndarray:
        tau = np.asarray(tau, dtype=float)
        return np.exp(-np.multiply.outer(tau, self.rates)) @ self.weights

    def relative_error(self, tau) -> np.ndarray:
        """|approximation / K − 1| at ``tau``."""
        return np.abs(self(tau) / kernel(self.alpha, tau) - 1.0)


@dataclass(frozen=True)
class SoeNodes:
    """Shared nodes x_j = lo + j·step, j = 0..count−1, and the interval they serve."""

    lo: float
    step: float
    count: int
    dt_min: float
    horizon: float
    tol: float

    @property
    def rates(self) -> np.ndarray:
        """(count + 1,) rates: 0 (lumped mode) then e^{x_j}."""
        return np.concatenate([[0.0], np.exp(self.lo + self.step * np.arange(self.count))])


def discretisation_bound(beta: float, step: float) -> float:
    """min_a 2 (cos a)^{−β} / (e^{2πa/step} − 1): relative error of the infinite trapezoid sum."""
    a = _A_GRID
    with np.errstate(over="ignore"):
        val = 2.0 * np.cos(a) ** (-beta) / np.expm1(2.0 * math.pi * a / step)
    return float(np.min(val))


def right_bound(beta: float, u: float) -> float:
    """Q(β, u): relative weight of the nodes beyond x with δ e^x = u (needs u ≥ β)."""
    return float(gammaincc(beta, u))


def left_bound(beta: float, u: float) -> float:
    """(1/Γ(β)) ∫_0^u s^{β−1}(1 − e^{−s}) ds, u ≤ 1 (alternating series, 40 terms)."""
    acc, power, fact = 0.0, u**beta, 1.0
    for k in range(1, 40):
        power *= u
        fact *= k
        acc += (-1) ** (k + 1) * power / (fact * (k + beta))
    return acc / math.gamma(beta)


def _check(name: str, value, lo: float, hi: float) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float | np.floating | np.integer):
        raise FdeInputError(name, f"expected a number, got {value!r}")
    v = float(value)
    if not (math.isfinite(v) and lo <= v <= hi):
        raise FdeInputError(name, f"expected a value in [{lo:g}, {hi:g}], got {value!r}")
    return v


@functools.lru_cache(maxsize=256)
def _step_for(beta: float, target: float) -> float:
    """Largest node step whose discretisation bound is ≤ target (bisection in log step);
    cached: a campaign's cases ask for the same orders and tolerance every time."""
    lo, hi = 1e-3, 3.0
    for _ in range(60):
        mid = math.sqrt(lo * hi)
        if discretisation_bound(beta, mid) <= target:
            lo = mid
        else:
            hi = mid
    return lo


def soe_nodes(alphas, *, dt_min: float, horizon: float, tol: float) -> SoeNodes:
    """One node set serving every order in ``alphas`` to relative error ``tol`` on [δ, T].

    The budget is split tol/2 − rounding (discretisation), tol/4 (right cut), tol/4 (left
    lumping) for each order; the common set takes the smallest step and the widest range.
    """
    tol = _check("soe_tol", tol, TOL_MIN, TOL_MAX)
    dt_min = _check("dt_min", dt_min, 0.0, math.inf)
    horizon = _check("horizon", horizon, dt_min, math.inf)
    if not dt_min > 0.0:
        raise FdeInputError("dt_min", f"expected a positive number, got {dt_min!r}")
    betas = sorted({1.0 - float(a) for a in alphas if float(a) < 1.0})
    if not betas:
        return SoeNodes(0.0, 1.0, 0, dt_min, horizon, tol)
    step, x_lo, x_hi = math.inf, math.inf, -math.inf
    q = tol / 4.0
    for b in betas:
        step = min(step, _step_for(b, tol / 2.0 - _ROUNDING))
        u_lo, u_hi = _range_for(b, q)
        x_lo = min(x_lo, math.log(u_lo / horizon))
        x_hi = max(x_hi, math.log(u_hi / dt_min))
    count = int(math.ceil((x_hi - x_lo) / step)) + 1
    return SoeNodes(x_lo, step, count, dt_min, horizon, tol)


@functools.lru_cache(maxsize=256)
def _range_for(b: float, q: float) -> tuple[float, float]:
    """``(u_lo, u_hi)``: where the left lumping and the right cut each err by ``q`` (cached)."""
    u_hi = brentq(lambda u: math.log(gammaincc(b, u)) - math.log(q), 1e-6, 600.0)
    u_hi = max(u_hi, 1.0)  # the monotonicity argument needs δ e^x ≥ β
    if left_bound(b, 1.0) <= q:
        return 1.0, u_hi
    lu = brentq(lambda lu: math.log(left_bound(b, math.exp(lu))) - math.log(q), -200.0, 0.0)
    return math.exp(lu), u_hi


def kernel_on(nodes: SoeNodes, alpha: float) -> SoeKernel:
    """The SOE of order ``alpha`` on ``nodes`` with its certified bound."""
    alpha = _check("alpha", alpha, 0.0, 1.0)
    if not alpha > 0.0:
        raise FdeInputError("alpha", f"expected a value in (0, 1], got {alpha!r}")
    rates = nodes.rates
    weights = np.zeros(rates.size)
    if alpha == 1.0:
        weights[0] = 1.0
        bound = 0.0
    else:
        beta = 1.0 - alpha
        c = math.sin(math.pi * alpha) / math.pi
        s, x = nodes.step, nodes.lo + nodes.step * np.arange(nodes.count)
        # nodes x_0 − s, x_0 − 2s, ...: c s e^{βx_0} Σ_{j≥1} e^{−βsj}
        weights[0] = c * s * math.exp(beta * x[0]) * math.exp(-beta * s) / -math.expm1(-beta * s)
        weights[1:] = c * s * np.exp(beta * x)
        x_last = x[-1]
        bound = (
            discretisation_bound(beta, s)
            + right_bound(beta, nodes.dt_min * math.exp(x_last))
            + left_bound(beta, min(1.0, nodes.horizon * math.exp(x[0])))
            + _ROUNDING
        )
    rates.flags.writeable = False
    weights.flags.writeable = False
    return SoeKernel(alpha, nodes.dt_min, nodes.horizon, nodes.tol, rates, weights, bound)


def soe_kernel(alpha: float, *, dt_min: float, horizon: float, tol: float = 1e-8) -> SoeKernel:
    """SOE of τ^{α−1}/Γ(α) with certified relative error ``bound`` ≤ ``tol`` on [δ, T].

    Parameters
    ----------
    alpha
        Order in (0, 1] (1 gives the single mode λ = 0, w = 1: plain integration).
    dt_min
        δ > 0, the smallest distance at which the kernel is needed (closer history is
        integrated exactly by the caller).
    horizon
        T ≥ δ, the largest distance.
    tol
        Relative tolerance in [1e-13, 1e-2].

    Returns
    -------
    SoeKernel
    """
    nodes = soe_nodes([alpha], dt_min=dt_min, horizon=horizon, tol=tol)
    return kernel_on(nodes, alpha)
