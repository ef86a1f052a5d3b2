"""Shared pieces of the solver: results, the method and history registries, the step context.

The names are defined once in :mod:`fodesign.solver_names` (read by the scenario and the CLI
without importing the solver); the registries here hold the implementations, each of which
declares what callers need to know about it (a Jacobian, evaluations per step, the compiled
loop) so that no caller compares names.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from fodesign.registry import Registry
from fodesign.solver_names import AUTO
from fodesign.solver_names import WINDOW_POLICIES as WINDOW_POLICIES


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
    ``blowup`` is set; with ``save_every = k`` every k-th step and the last one), ``order`` the
    method's declared order at min(alpha), ``stats`` counters (``f_evals``, ``g_evals``,
    ``newton_iterations``, ``jacobian_evals``, ``squares``, ``window_policy_applied``,
    ``delay_resolves``, ...), ``history`` (the one used; ``"auto"`` resolved),
    ``history_memory_estimate`` (bytes) and, for ``"soe"``, ``soe_modes``,
    ``soe_kernel_bound`` (certified relative error of each approximated weight) and
    ``history_error_bound`` (bound on the error of each lag sum). ``emitted`` (rows of ``y``,
    k): the second output of a compiled f that asks for it (``f.casadi_emit = k``) at each
    row, else None (the Python loop, or a blow-up in a thinned run).
    """

    t: np.ndarray
    y: np.ndarray
    method: str
    order: float
    stats: dict[str, Any] = field(default_factory=dict)
    blowup: BlowUp | None = None
    emitted: np.ndarray | None = None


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
    """A registered time-stepping method and the capabilities callers read.

    ``order(alpha_min)`` is the declared order of convergence at the final time (see each
    method's module for what it assumes); ``make_stepper(ctx)`` builds the per-run stepper.

    Capabilities (keyword-only, declared by every method):

    ``needs_jacobian``
        The stepper solves an implicit step equation with ∂f/∂y: a caller that has the
        Jacobian (the simulator's CasADi one) passes it as ``jac=`` (else finite differences).
    ``evals_per_step(correctors)``
        About how many evaluations of f a step takes (for time estimates before a run).
    ``compiled_loop``
        ``c/loop.c`` implements this method's step (``engine="c"``, with a history that has
        one too).
    """

    name: str
    order: Callable[[float], float]
    order_doc: str
    make_stepper: Callable[[StepContext], Stepper]
    needs_jacobian: bool = field(kw_only=True)
    evals_per_step: Callable[[int], int] = field(kw_only=True)
    compiled_loop: bool = field(kw_only=True)


#: The solver's methods (``solve(method=name)``); a second registration of a name raises.
METHODS: Registry[Method] = Registry("solver method", "method")


def register(method: Method) -> Method:
    """Add ``method`` to :data:`METHODS` under its name (``solve(method=name)`` picks it)."""
    return METHODS.register(method.name, method, doc=method.order_doc)


@dataclass(frozen=True)
class HistorySetup:
    """What a history needs to start (built once per run by ``solve``).

    ``orders`` the distinct fractional orders, ``runs`` ``(slice, g)`` pairs (component slice,
    index of its order), ``n_steps`` N, ``y0`` and ``f0`` the start values, ``soe_tol`` the
    relative kernel tolerance of short-memory histories.
    """

    orders: list[float]
    runs: list[tuple[slice, int]]
    h: float
    n_steps: int
    y0: np.ndarray
    f0: np.ndarray
    soe_tol: float


@dataclass(frozen=True)
class HistoryKind:
    """A registered way of summing the memory (lag) terms of the product-integration rules.

    ``make(setup)`` returns the per-run object with ``lags(m)`` → (2, dim) array (row 0 the
    predictor y0 + Σ_{j<m} pred[m−j] f_j, row 1 the corrector without its a0·f_m term),
    ``push(m, f_m)`` (accept f_m) and ``finish(stats)`` (adds its counters);
    ``memory(n_steps, dim, n_orders, soe_tol)`` estimates its bytes (what ``"auto"`` weighs).
    """

    name: str
    doc: str
    make: Callable[[HistorySetup], Any]
    memory: Callable[[int, int, int, float], int]
    #: ``c/loop.c`` runs its lag sums (``engine="c"``, with a method that has a compiled loop).
    compiled_loop: bool = field(default=False, kw_only=True)


#: The solver's histories (``solve(history=name)``); a second registration of a name raises.
HISTORIES: Registry[HistoryKind] = Registry("solver history", "history")


def register_history(kind: HistoryKind) -> HistoryKind:
    """Add ``kind`` to :data:`HISTORIES` under its name (``solve(history=name)`` picks it)."""
    return HISTORIES.register(kind.name, kind, doc=kind.doc)


#: Rules that derive ``soe_tol`` from the run (``solve(soe_tol=name)``):
#: ``rule(method, h, orders) -> tol`` (names in :data:`fodesign.solver_names.SOE_TOL_RULES`).
SOE_TOL_RULES: Registry[Callable[[str, float, list[float]], float]] = Registry(
    "soe_tol rule", "soe_tol"
)


def compiled_loop_requirement() -> str:
    """``"method 'pece' and history 'soe'"``: what ``engine="c"`` runs, from the registries."""

    def which(reg: Registry) -> str:
        return " or ".join(repr(n) for n in reg if reg[n].compiled_loop)

    return f"method {which(METHODS)} and history {which(HISTORIES)}"


def compiled_loop_misfit(method: str, history: str, *, auto: bool = False) -> str | None:
    """What keeps the compiled loop from running ``method`` with ``history``
    (``"method 'trapezoid'"``, ``"history 'fft'"``), None when it runs them; ``auto=True``
    accepts the history ``"auto"`` (it may resolve to one that has a compiled loop)."""
    if not METHODS[method].compiled_loop:
        return f"method {method!r}"
    compiled = history in HISTORIES and HISTORIES[history].compiled_loop
    if not (compiled or (auto and history == AUTO)):
        return f"history {history!r}"
    return None
