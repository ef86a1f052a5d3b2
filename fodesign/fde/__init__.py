"""Generic Caputo fractional ODE solver with discrete and distributed delays.

``solve(f, y0, alpha, t_end, h, ...)`` integrates D^α y = f(t, y, y(t − d(t)), ∫_{t−τ}^{t} g(y))
on a uniform grid with the explicit ABM predictor–corrector (``"pece"``) or the implicit
product trapezoid (``"trapezoid"``); the memory sums go through a blocked FFT of the full
history (:mod:`.history`, ``"fft"``) or short-memory sum-of-exponentials recurrences with a
certified error bound (:mod:`.soe_history`, ``"soe"``; the kernel in :mod:`.soe`), chosen by
``history=`` (:data:`HISTORIES`, or ``"auto"`` by a memory budget); with ``"soe"`` the time
loop itself runs compiled when f is a CasADi Function (``engine=``, :data:`ENGINES`).
Knows nothing about agents or scenarios.
"""

from .base import (
    HISTORIES,
    METHODS,
    SOE_TOL_RULES,
    WINDOW_POLICIES,
    BlowUp,
    HistoryKind,
    Method,
    Solution,
    compiled_loop_misfit,
    compiled_loop_requirement,
    register,
    register_history,
)
from .exceptions import DelayError, FdeInputError, WindowError
from .inputs import ENGINES
from .solve import solve

__all__ = [
    "HISTORIES",
    "METHODS",
    "SOE_TOL_RULES",
    "WINDOW_POLICIES",
    "BlowUp",
    "DelayError",
    "ENGINES",
    "FdeInputError",
    "HistoryKind",
    "Method",
    "Solution",
    "WindowError",
    "compiled_loop_misfit",
    "compiled_loop_requirement",
    "register",
    "register_history",
    "solve",
]
