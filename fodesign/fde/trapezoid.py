"""Implicit product-integration trapezoid with (simplified) Newton iterations.

Solves y_m = base + a0·f(t_m, y_m, ŷ_d, ẑ) at each step, where ``base`` is the trapezoid lag sum
and the delay terms ŷ_d, ẑ are evaluated once from the product-rectangle predictor (explicit
treatment of the delay terms; they are what a stiff loop is *not* stiff in).  Components without
a delay have y_delayed = y_m itself: Newton iterates on those entries like on y.  When some
d_j(t) < 3h the interpolated y_j(t − d_j) leans on y_m itself, so at that step the terms are
re-evaluated at the converged y_m and the equation solved once more (otherwise the O(h)
predictor error would cap the order at ~1.5; ``stats['delay_resolves']`` counts those steps).

Newton uses M = I − diag(a0)·J with J = ∂f/∂y from ``jac`` (same arguments as f) or forward
differences (for components without a delay also in their y_delayed entries; a given ``jac``
is used as is).  The LU of M is kept across steps and refreshed when the iteration contracts by
less than ``REFRESH_THETA`` per sweep, needs ``REFRESH_SWEEPS`` sweeps or fails, or once the
sweeps it took beyond ``FRESH_SWEEPS`` add up to dim, about what a refresh costs (dim
f evaluations by differences; ~50 sweeps for the 206-state closed loop's CasADi Jacobian and
LU): small systems re-linearise often, large ones rarely.  The stopping rule is
Hairer–Wanner's η‖Δy‖ ≤ tol with η = θ/(1−θ) (θ the observed contraction, floored at
``THETA_FLOOR``).  f_m is recovered from the equation, (y_m − base)/a0, so a small Newton
residual is not amplified by a stiff f.  If Newton does not converge in ``NEWTON_MAXIT`` sweeps
(with a re-linearisation) the run stops with ``BlowUp(reason="newton")``: past a finite-time
escape the step equation has no solution.

Declared order: 1 + α (α the smallest order), as for ``pece`` — product-trapezoid accuracy for
solutions smooth in t^α at the final time; for solutions smooth in t it is 2 (measured in
tests/fde/test_convergence.py).  Stable on D^α y = −λ y for every λ h^α (tested with λ h^α =
300 where ``pece`` blows up).
"""

from __future__ import annotations

import math

import numpy as np
import scipy.linalg

from .base import Method, StepContext, StepFailure, Stepper, register
from .exceptions import FdeInputError

NEWTON_TOL = 1e-12  # relative to 1 + max|y|
NEWTON_MAXIT = 12
REFRESH_THETA = 0.3
FRESH_SWEEPS = 3  # what a fresh LU needs from the predictor; a kept one's extra sweeps add up
REFRESH_SWEEPS = 6  # a kept LU still not converged after these is replaced at the iterate
THETA_FLOOR = 1e-2
_FD_EPS = math.sqrt(np.finfo(float).eps)
_ROUNDOFF = 4.0 * np.finfo(float).eps


def order(alpha_min: float) -> float:
    return 1.0 + alpha_min


def make_stepper(ctx: StepContext) -> Stepper:
    """The step y_m = base + a0·f(t_m, y_m, ŷ_d, ẑ) solved by :class:`_Newton` (module doc)."""
    stats, aux, a0 = ctx.stats, ctx.aux, ctx.a0
    for key in (
        "newton_iterations",
        "jacobian_evals",
        "lu_factorizations",
        "newton_failures",
        "delay_resolves",
    ):
        stats[key] = 0
    newton = _Newton(ctx).solve

    def step(m, t, yp, base):
        if aux is None:
            y = newton(t, yp, base, None, None)
            return y, (y - base) / a0
        yd, z = aux(m, t, yp)
        y = newton(t, yp, base, yd, z)
        if aux.touched:
            # some d_j(t) < 3h: y_delayed leans on the estimate of y_m with an O(1) weight; one
            # re-evaluation at the converged y_m keeps that O(h) predictor error out of f_m
            stats["delay_resolves"] += 1
            yd, z = aux(m, t, y)
            y = newton(t, y, base, yd, z)
        if ctx.commit is not None:
            ctx.commit(m, y)
        return y, (y - base) / a0

    return step


class _Newton:
    """Simplified Newton for one step equation, with the LU of I − diag(a0)·J kept across steps.

    ``lu`` is the kept factorisation, ``theta`` the last observed contraction, ``refresh`` asks
    for a new Jacobian at the next sweep and ``extra`` adds up the sweeps a kept LU cost beyond
    ``FRESH_SWEEPS`` (module docstring for the rules).
    """

    def __init__(self, ctx: StepContext) -> None:
        self.dim, self.stats, self.f4, self.a0 = ctx.dim, ctx.stats, ctx.f4, ctx.a0
        self.a0v = np.broadcast_to(np.asarray(ctx.a0, dtype=float), (ctx.dim,)).copy()
        self.eye = np.eye(ctx.dim)
        self.user_jac = ctx.jac
        self.own = None if ctx.aux is None else ctx.aux.own  # entries of y_delayed that are y
        self.delay_is_y = ctx.delay_is_y  # window without delay: all of them
        self.lu = None
        self.theta = 1.0
        self.refresh = True
        self.extra = 0

    def delayed(self, y, yd):
        """f's y_delayed at the iterate y: delayed entries frozen, the others y itself."""
        if self.own is None:
            return yd
        if self.delay_is_y:
            return y
        v = yd.copy()
        v[self.own] = y[self.own]
        return v

    def jacobian(self, t, y, yd, z, fy):
        """∂f/∂y at the iterate: the user's ``jac``, else forward differences."""
        dim, f4 = self.dim, self.f4
        self.stats["jacobian_evals"] += 1
        if self.user_jac is not None:
            J = np.asarray(self.user_jac(t, y, self.delayed(y, yd), z), dtype=float)
            if J.shape != (dim, dim):
                raise FdeInputError("jac", f"expected a ({dim}, {dim}) array, got shape {J.shape}")
            return J
        fy = fy.copy()  # f may hand back one reused buffer
        J = np.empty((dim, dim))
        for j in range(dim):
            dj = _FD_EPS * max(1.0, abs(y[j]))
            yj = y.copy()
            yj[j] += dj
            J[:, j] = (f4(t, yj, self.delayed(yj, yd), z) - fy) / dj
        self.stats["f_evals"] += dim
        return J

    def solve(self, t, y_start, base, yd, z):
        """y_m; raises :class:`StepFailure` when Newton does not converge."""
        # two attempts: the kept LU first, then (if that one was stale) a fresh Jacobian
        for _attempt in range(2):
            y, ok, fresh = self.sweeps(t, y_start, base, yd, z)
            if ok:
                return y
            if fresh:
                break
            self.refresh = True
        self.stats["newton_failures"] += 1
        self.refresh = True
        self.theta = 1.0
        # no solution of the step equation (e.g. past a finite-time escape): stop rather than
        # carry on with an iterate that satisfies nothing
        raise StepFailure(y, y - base - self.a0 * self.f4(t, y, self.delayed(y, yd), z))

    def factor(self, t, y, yd, z, fy):
        """A fresh LU of I − diag(a0)·J at the iterate."""
        J = self.jacobian(t, y, yd, z, fy)
        self.lu = scipy.linalg.lu_factor(self.eye - self.a0v[:, None] * J, check_finite=False)
        self.stats["lu_factorizations"] += 1
        self.refresh = False
        self.extra = 0
        return self.lu

    def sweeps(self, t, y, base, yd, z):
        """Up to ``NEWTON_MAXIT`` sweeps from y: (y, converged, whether the LU was fresh)."""
        stats, a0, f4 = self.stats, self.a0, self.f4
        lu = self.lu
        fresh = False
        prev = None
        for it in range(NEWTON_MAXIT):
            fy = f4(t, y, self.delayed(y, yd), z)
            stats["f_evals"] += 1
            r = y - base - a0 * fy
            if lu is None or self.refresh:
                lu = self.factor(t, y, yd, z, fy)
                fresh = True
                prev = None
            dy = scipy.linalg.lu_solve(lu, r, check_finite=False)
            y = y - dy
            stats["newton_iterations"] += 1
            nrm = float(np.max(np.abs(dy)))
            if not math.isfinite(nrm):
                return y, False, fresh
            if prev is not None:
                self.observe(nrm / prev if prev > 0.0 else 0.0, it, fresh)
            if self.converged(nrm, y, it, fresh):
                return y, True, fresh
            prev = nrm
        return y, False, fresh

    def observe(self, theta, it, fresh):
        """Record the contraction θ of a sweep; a slow or diverging one asks for a refresh."""
        self.theta = theta
        slow = theta > REFRESH_THETA or it + 1 >= REFRESH_SWEEPS
        if theta >= 1.0 or (not fresh and slow):
            self.refresh = True  # next sweep re-linearises at the current iterate

    def converged(self, nrm, y, it, fresh):
        """Hairer–Wanner's η‖Δy‖ ≤ tol (or Δy at roundoff); a kept LU's extra sweeps add up."""
        # θ carried from earlier sweeps can be ~0 on a (locally) linear stretch; flooring it
        # keeps one sweep from being accepted unless Δy is already at roundoff level
        theta = max(self.theta, THETA_FLOOR)
        eta = theta / (1.0 - theta) if theta < 1.0 else math.inf
        scale = 1.0 + float(np.max(np.abs(y)))
        # a step below the rounding of y cannot change it again (theta -> 1 there): done
        if not (nrm <= _ROUNDOFF * scale or eta * nrm <= NEWTON_TOL * scale):
            return False
        if not fresh:
            # refresh once the sweeps lost to the kept LU would have paid for a new one
            self.extra += max(0, it + 1 - FRESH_SWEEPS)
            if self.extra >= self.dim:
                self.refresh = True
        return True


METHOD = register(
    Method(
        name="trapezoid",
        order=order,
        order_doc="1 + alpha (final time, smooth in t^alpha); 2 for solutions smooth in t",
        make_stepper=make_stepper,
        needs_jacobian=True,
        evals_per_step=lambda correctors: 4,  # Newton: about three sweeps and the final f
        compiled_loop=False,
    )
)
