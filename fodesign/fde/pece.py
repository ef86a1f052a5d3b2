"""Adams–Bashforth–Moulton predictor–corrector, P(EC)^k E (Diethelm, Ford & Freed 2002).

Predictor: product rectangle y^P_m = y0 + Σ_{j<m} pred[m−j] f_j; corrector: product trapezoid
y_m = base + a0·f(t_m, y_m) applied ``correctors`` times starting from y^P, then one final
evaluation f_m = f(t_m, y_m) that goes into the history (weights in :mod:`.weights`).

Declared order: 1 + α (α = the smallest order).  That is the Diethelm–Ford–Freed rate
O(h^{min(2, 1+α)}) for solutions smooth in t and also the rate observed at the final time for
solutions smooth in t^α such as E_α(−t^α) (tests/fde/test_convergence.py measures both).
Explicit: unstable once |∂f/∂y|·h^α ≳ 1 — use ``trapezoid`` for stiff loops.
"""

from __future__ import annotations

import numpy as np

from .base import Method, StepContext, Stepper, register


def order(alpha_min: float) -> float:
    return 1.0 + alpha_min


def make_stepper(ctx: StepContext) -> Stepper:
    fe, a0, stats = ctx.fe, ctx.a0, ctx.stats
    if not isinstance(a0, np.ndarray):
        a0 = np.full(ctx.dim, a0)  # array × array: cheaper per step than a Python float, same bits
    extra = ctx.correctors - 1
    per_step = ctx.correctors  # the final E is counted by the driver

    if extra == 0:

        def step(m, t, yp, base):
            stats["f_evals"] += 1
            return base + a0 * fe(m, t, yp), None

    else:

        def step(m, t, yp, base):
            stats["f_evals"] += per_step
            y = base + a0 * fe(m, t, yp)
            for _ in range(extra):
                y = base + a0 * fe(m, t, y)
            return y, None

    return step


METHOD = register(
    Method(
        name="pece",
        order=order,
        order_doc="1 + alpha (final time; smooth in t or in t^alpha)",
        make_stepper=make_stepper,
        needs_jacobian=False,
        evals_per_step=lambda correctors: correctors + 1,  # P(EC)^k E: one per correction
        compiled_loop=True,
    )
)
