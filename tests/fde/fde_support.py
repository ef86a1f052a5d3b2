"""Helpers shared by the fde tests: exact solutions, fitted orders and the compiler skip
(imported by name; tests/simulate imports ``needs_compiler`` too)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from pymittagleffler import mittag_leffler

from fodesign.compiler import CompilerNotFoundError, find_compiler


def _missing_compiler() -> str | None:
    try:
        find_compiler()
    except CompilerNotFoundError as exc:
        return str(exc)
    return None


_MISSING = _missing_compiler()
#: Skip a test of the compiled loop when no C compiler is found (.ci/run installs one).
needs_compiler = pytest.mark.skipif(_MISSING is not None, reason=f"no C compiler: {_MISSING}")


def ml_relaxation(t: np.ndarray, alpha: float, lam: float = 1.0) -> np.ndarray:
    """y = E_α(−λ t^α): the exact solution of D^α y = −λ y, y(0) = 1."""
    z = -lam * np.asarray(t, dtype=float) ** alpha
    return np.real(mittag_leffler(z.astype(complex), alpha, 1.0))


def fitted_order(hs, errs) -> float:
    """Least-squares slope of log(err) against log(h)."""
    return float(np.polyfit(np.log(hs), np.log(errs), 1)[0])


def caputo_poly(coeffs, alpha: float, t):
    """D^α Σ c_k t^k = Σ_{k≥1} c_k k!/Γ(k+1−α) t^{k−α} (Caputo, start 0)."""
    t = np.asarray(t, dtype=float)
    out = np.zeros_like(t)
    for k, c in enumerate(coeffs):
        if k and c:
            out = out + c * math.gamma(k + 1) / math.gamma(k + 1 - alpha) * t ** (k - alpha)
    return out
