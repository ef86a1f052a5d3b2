"""Shared pieces of the solver: results, the method registry and the per-run step context."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np


@dataclass(frozen=True)
class BlowUp:
    """First bad value of a run.

    ``t`` is the time of the step whose value was rejected, ``index`` the component,
    ``value`` the offending value, ``reason`` ``"non-finite"``, ``"bound"`` (|y| > bound) or
    ``"newton"`` (an implicit method found no solution of its step equation, as happens past a
    finite-time escape; ``value`` is then the last iterate of the worst component).
    """

    t: float
    index: int
    value: float
    reason: str


class StepFailure(Exception):
    """Raised by a stepper whose step equation has no (found) solution; ends the run."""

    def __init__(self, y: np.ndarray, residual: np.ndarray) -> None:
        self.y = y
        self.residual = residual
        super().__init__("step equation not solved")


@dataclass(frozen=True, eq=False)
class Solution:
    """Result of :func:`fodesign.fde.solve`.

    ``t`` (N+1,) and ``y`` (N+1, dim) hold the grid values (truncated to the last good step if
    ``blowup`` is set), ``order`` the method's declared order at min(alpha), ``stats`` counters
    (``f_evals``, ``g_evals``, ``newton_iterations``, ``jacobian_evals``, ``squares``,
    ``window_policy_applied``, ``delay_resolves``, ...).
    """

    t: np.ndarray
    y: np.ndarray
    method: str
    order: float
    stats: dict[str, Any] = field(default_factory=dict)
    blowup: BlowUp | None = None


@dataclass
class StepContext:
    """What a method's stepper may use (built once per run by ``solve``).

    ``fe(m, t, y)`` evaluates the right-hand side at the estimate y of y_m, recomputing the
    delay terms (or just ``f(t, y)`` without delays); ``aux(m, t, y) -> (y_delayed, z)`` and
    ``f4(t, y, yd, z)`` are the two halves, ``aux`` is None without delays.  ``a0`` is the
    weight of f_m in the corrector (scalar, or per component).
    """

    dim: int
    a0: float | np.ndarray
    fe: Callable[[int, float, np.ndarray], np.ndarray]
    f4: Callable[..., np.ndarray]
    aux: Callable[[int, float, np.ndarray], tuple[np.ndarray, np.ndarray]] | None
    commit: Callable[[int, np.ndarray], None] | None
    jac: Callable[..., Any] | None
    correctors: int
    stats: dict[str, Any]
    delay_is_y: bool = False  # window given without delay: f's y_delayed argument is y


# A stepper: step(m, t, y_pred, base) -> (y_m, f_m or None). ``y_pred`` is the product-rectangle
# predictor, ``base`` the corrector without its a0·f_m term, so the trapezoid equation reads
# y_m = base + a0·f(t_m, y_m, ...).  Returning f_m = None asks the driver to evaluate it.
Stepper = Callable[[int, float, np.ndarray, np.ndarray], tuple[np.ndarray, np.ndarray | None]]


@dataclass(frozen=True)
class Method:
    """A registered time-stepping method.

    ``order(alpha_min)`` is the declared order of convergence at the final time (see each
    method's module for what it assumes); ``make_stepper(ctx)`` builds the per-run stepper.
    """

    name: str
    order: Callable[[float], float]
    order_doc: str
    make_stepper: Callable[[StepContext], Stepper]


METHODS: dict[str, Method] = {}


def register(method: Method) -> Method:
    """Add ``method`` to :data:`METHODS` under its name (``solve(method=name)`` picks it)."""
    METHODS[method.name] = method
    return method
