"""Implicit product-integration trapezoid with (simplified) Newton iterations.

Solves y_m = base + a0·f(t_m, y_m, ŷ_d, ẑ) at each step, where ``base`` is the trapezoid lag sum
and the delay terms ŷ_d, ẑ are evaluated once from the product-rectangle predictor (explicit
treatment of the delay terms; they are what a stiff loop is *not* stiff in).  When d(t) < 3h the
interpolated y(t − d) leans on y_m itself, so the terms are re-evaluated at the converged y_m and
the equation solved once more (otherwise the O(h) predictor error would cap the order at ~1.5).

Newton uses M = I − diag(a0)·J with J = ∂f/∂y from ``jac`` (same arguments as f) or forward
differences.  The LU of M is kept across steps and refreshed when the iteration contracts by
less than ``REFRESH_THETA`` per sweep or fails; the stopping rule is Hairer–Wanner's
η‖Δy‖ ≤ tol with η = θ/(1−θ) (θ the observed contraction, floored at
``THETA_FLOOR``).  f_m is recovered from the equation,
(y_m − base)/a0, so a small Newton residual is not amplified by a stiff f.  If Newton does not
converge in ``NEWTON_MAXIT`` sweeps (with a re-linearisation) the run stops with
``BlowUp(reason="newton")``: past a finite-time escape the step equation has no solution.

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
THETA_FLOOR = 1e-2
_FD_EPS = math.sqrt(np.finfo(float).eps)
_ROUNDOFF = 4.0 * np.finfo(float).eps


def order(alpha_min: float) -> float:
    return 1.0 + alpha_min


def make_stepper(ctx: StepContext) -> Stepper:
    dim, stats, aux, f4 = ctx.dim, ctx.stats, ctx.aux, ctx.f4
    a0 = ctx.a0
    a0v = np.broadcast_to(np.asarray(a0, dtype=float), (dim,)).copy()
    eye = np.eye(dim)
    user_jac = ctx.jac
    delay_is_y = ctx.delay_is_y  # window without delay: y_delayed is y itself, implicit too
    for key in ("newton_iterations", "jacobian_evals", "lu_factorizations", "newton_failures"):
        stats[key] = 0
    state = {"lu": None, "theta": 1.0, "refresh": True}

    def jacobian(t, y, yd, z, fy):
        stats["jacobian_evals"] += 1
        if user_jac is not None:
            J = np.asarray(user_jac(t, y, y if delay_is_y else yd, z), dtype=float)
            if J.shape != (dim, dim):
                raise FdeInputError("jac", f"expected a ({dim}, {dim}) array, got shape {J.shape}")
            return J
        fy = fy.copy()  # f may hand back one reused buffer
        J = np.empty((dim, dim))
        for j in range(dim):
            dj = _FD_EPS * max(1.0, abs(y[j]))
            yj = y.copy()
            yj[j] += dj
            J[:, j] = (f4(t, yj, yj if delay_is_y else yd, z) - fy) / dj
        stats["f_evals"] += dim
        return J

    def step(m, t, yp, base):
        if aux is None:
            y = newton(t, yp, base, None, None)
            return y, (y - base) / a0
        yd, z = aux(m, t, yp)
        y = newton(t, yp, base, yd, z)
        if aux.touched:
            # d(t) < 3h: y_delayed leans on the estimate of y_m with an O(1) weight; one
            # re-evaluation at the converged y_m keeps that O(h) predictor error out of f_m
            yd, z = aux(m, t, y)
            y = newton(t, y, base, yd, z)
        if ctx.commit is not None:
            ctx.commit(m, y)
        return y, (y - base) / a0

    def newton(t, y_start, base, yd, z):
        # two attempts: the kept LU first, then (if that one was stale) a fresh Jacobian
        for _attempt in range(2):
            y, ok, fresh = sweeps(t, y_start, base, yd, z)
            if ok:
                return y
            if fresh:
                break
            state["refresh"] = True
        stats["newton_failures"] += 1
        state["refresh"] = True
        state["theta"] = 1.0
        # no solution of the step equation (e.g. past a finite-time escape): stop rather than
        # carry on with an iterate that satisfies nothing
        raise StepFailure(y, y - base - a0 * f4(t, y, y if delay_is_y else yd, z))

    def sweeps(t, y, base, yd, z):
        lu = state["lu"]
        fresh = False
        prev = None
        for it in range(NEWTON_MAXIT):
            fy = f4(t, y, y if delay_is_y else yd, z)
            stats["f_evals"] += 1
            r = y - base - a0 * fy
            if lu is None or state["refresh"]:
                J = jacobian(t, y, yd, z, fy)
                lu = scipy.linalg.lu_factor(eye - a0v[:, None] * J, check_finite=False)
                stats["lu_factorizations"] += 1
                state["lu"] = lu
                state["refresh"] = False
                fresh = True
                prev = None
            dy = scipy.linalg.lu_solve(lu, r, check_finite=False)
            y = y - dy
            stats["newton_iterations"] += 1
            nrm = float(np.max(np.abs(dy)))
            if not math.isfinite(nrm):
                return y, False, fresh
            if prev is not None:
                theta = nrm / prev if prev > 0.0 else 0.0
                state["theta"] = theta
                if theta >= 1.0 or (not fresh and (theta > REFRESH_THETA or it >= 3)):
                    state["refresh"] = True  # next sweep re-linearises at the current iterate
            # θ carried from earlier sweeps can be ~0 on a (locally) linear stretch; flooring it
            # keeps one sweep from being accepted unless Δy is already at roundoff level
            theta = max(state["theta"], THETA_FLOOR)
            eta = theta / (1.0 - theta) if theta < 1.0 else math.inf
            scale = 1.0 + float(np.max(np.abs(y)))
            # a step below the rounding of y cannot change it again (theta -> 1 there): done
            if nrm <= _ROUNDOFF * scale or eta * nrm <= NEWTON_TOL * scale:
                return y, True, fresh
            prev = nrm
        return y, False, fresh

    return step


METHOD = register(
    Method(
        name="trapezoid",
        order=order,
        order_doc="1 + alpha (final time, smooth in t^alpha); 2 for solutions smooth in t",
        make_stepper=make_stepper,
    )
)
