"""Generic Caputo fractional ODE solver with discrete and distributed delays.

``solve(f, y0, alpha, t_end, h, ...)`` integrates D^α y = f(t, y, y(t − d(t)), ∫_{t−τ}^{t} g(y))
on a uniform grid with the explicit ABM predictor–corrector (``"pece"``) or the implicit
product trapezoid (``"trapezoid"``); the memory sums go through a blocked FFT
(:mod:`.history`).  Knows nothing about agents or scenarios.
"""

from .base import METHODS, BlowUp, Method, Solution, register
from .exceptions import DelayError, FdeInputError, WindowError
from .solve import solve

__all__ = [
    "METHODS",
    "BlowUp",
    "DelayError",
    "FdeInputError",
    "Method",
    "Solution",
    "WindowError",
    "register",
    "solve",
]
