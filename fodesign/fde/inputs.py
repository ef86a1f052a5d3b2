"""Argument checks of :func:`fodesign.fde.solve` (one ``FdeInputError`` naming the field).

The checks run in the order of the signature, so with several bad arguments the first one is
reported; nothing is evaluated (not even f) before they all pass.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from fodesign import options
from fodesign.errors import ScenarioError
from fodesign.solver_names import ENGINES, SOE_TOL_MAX, SOE_TOL_MIN, SOE_TOL_RULES

from .base import HISTORIES, METHODS, WINDOW_POLICIES
from .exceptions import FdeInputError


def positive(name: str, value: Any, *, allow_inf: bool = False) -> float:
    """``value`` as a float > 0 (finite unless ``allow_inf``): the foundation's check
    (:func:`fodesign.options.positive`), reported as the solver's :class:`FdeInputError`."""
    try:
        return options.positive(value, name, allow_inf=allow_inf)
    except ScenarioError as exc:
        raise FdeInputError(exc.field, exc.message) from None


def steps(t_end: float, h: float) -> int:
    """Number of steps N of the grid t_m = m h up to t_end (rounded up unless t_end/h is an
    integer to 1e-9)."""
    q = t_end / h
    n = round(q)
    if abs(q - n) <= 1e-9 * max(1.0, q):
        return max(int(n), 1)
    return int(math.ceil(q))


def check_callables(f: Any, **optional: Any) -> None:
    """``f`` callable; each of ``optional`` (name → value) None or callable."""
    if not callable(f):
        raise FdeInputError("f", f"expected a callable, got {type(f).__name__}")
    for name, value in optional.items():
        if value is not None and not callable(value):
            raise FdeInputError(name, f"expected None or a callable, got {type(value).__name__}")


def check_state(y0: Any, alpha: Any) -> tuple[np.ndarray, np.ndarray]:
    """y0 as a finite float (dim,) array and the orders α ∈ (0, 1] as a (dim,) array."""
    try:
        y0a = np.array(y0, dtype=float)
    except (TypeError, ValueError):
        raise FdeInputError("y0", f"expected a 1-D array of numbers, got {y0!r}") from None
    if y0a.ndim == 0:
        y0a = y0a.reshape(1)
    if y0a.ndim != 1 or y0a.size == 0:
        raise FdeInputError("y0", f"expected a 1-D array of length >= 1, got shape {y0a.shape}")
    if not np.all(np.isfinite(y0a)):
        raise FdeInputError("y0", f"expected finite values, got {y0a.tolist()}")
    dim = y0a.size
    try:
        al = np.array(alpha, dtype=float)
    except (TypeError, ValueError):
        raise FdeInputError("alpha", f"expected numbers in (0, 1], got {alpha!r}") from None
    if al.ndim == 0:
        al = np.full(dim, float(al))
    if al.shape != (dim,):
        raise FdeInputError("alpha", f"expected a scalar or {dim} values, got shape {al.shape}")
    if not np.all((al > 0.0) & (al <= 1.0)):
        raise FdeInputError("alpha", f"expected values in (0, 1], got {al.tolist()}")
    return y0a, al


@dataclass(frozen=True)
class Options:
    """The checked scalar options of :func:`fodesign.fde.solve` (same names)."""

    t_end: float
    h: float
    bound: float
    method: str
    correctors: int
    history: str
    soe_tol: float | str
    memory_budget: float
    save_every: int
    window_policy: str
    engine: str = "auto"


def _count(name: str, value: Any) -> int:
    if isinstance(value, bool) or not isinstance(value, int | np.integer) or value < 1:
        raise FdeInputError(name, f"expected an integer >= 1, got {value!r}")
    return int(value)


def check_options(
    *,
    t_end: Any,
    h: Any,
    bound: Any,
    method: Any,
    correctors: Any,
    history: Any,
    soe_tol: Any,
    memory_budget: Any,
    save_every: Any,
    window_policy: Any,
    window: Callable | None,
    g: Callable | None,
    engine: Any = "auto",
) -> Options:
    """Check the options of :func:`fodesign.fde.solve` (``window`` and ``g`` come together)."""
    t_end = positive("t_end", t_end)
    h = positive("h", h)
    if h > t_end:
        raise FdeInputError("h", f"expected h <= t_end = {t_end}, got {h}")
    bound = positive("bound", bound, allow_inf=True)
    if method not in METHODS:
        raise FdeInputError("method", f"expected one of {sorted(METHODS)}, got {method!r}")
    correctors = _count("correctors", correctors)
    names = [*HISTORIES, "auto"]
    if not isinstance(history, str) or history not in names:
        raise FdeInputError("history", f"expected one of {names}, got {history!r}")
    if isinstance(soe_tol, str):  # a rule's name (SOE_TOL_RULES): resolved once alpha is known
        if soe_tol not in SOE_TOL_RULES:
            raise FdeInputError("soe_tol", f"expected a number or one of {list(SOE_TOL_RULES)}, "
                                f"got {soe_tol!r}")  # fmt: skip
    elif not SOE_TOL_MIN <= (soe_tol := positive("soe_tol", soe_tol)) <= SOE_TOL_MAX:
        raise FdeInputError(
            "soe_tol", f"expected a value in [{SOE_TOL_MIN:g}, {SOE_TOL_MAX:g}], got {soe_tol!r}"
        )
    memory_budget = positive("memory_budget", memory_budget, allow_inf=True)
    save_every = _count("save_every", save_every)
    if window_policy not in WINDOW_POLICIES:
        raise FdeInputError(
            "window_policy", f"expected one of {list(WINDOW_POLICIES)}, got {window_policy!r}"
        )
    if not isinstance(engine, str) or engine not in ENGINES:
        raise FdeInputError("engine", f"expected one of {list(ENGINES)}, got {engine!r}")
    if window is not None and g is None:
        raise FdeInputError("g", "expected a callable g(y) since window is given, got None")
    if window is None and g is not None:
        raise FdeInputError("window", "expected a window tau(t) since g is given, got None")
    return Options(
        t_end,
        h,
        bound,
        method,
        correctors,
        history,
        soe_tol,
        memory_budget,
        save_every,
        window_policy,
        engine,
    )
