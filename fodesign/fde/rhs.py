"""The right-hand side of :func:`fodesign.fde.solve` in the shapes the methods call it.

``fe(m, t, y)`` evaluates f at step m with the delay terms of the paper's eq. (5) (y(t − d(t))
by interpolation, ∫_{t−τ(t)}^{t} g(y(r)) dr by the running integral of :mod:`.delays`);
``f4(t, y, y_delayed, z)`` takes them as arguments (Newton of ``trapezoid`` freezes them).
f's values are converted to float64 (dim,) arrays only when f does not already return those.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np

from .delays import Aux
from .exceptions import FdeInputError
from .output import Output

#: (fe, f4, jac4, aux, commit, f0): see :class:`~fodesign.fde.base.StepContext`; f0 = f at t = 0.
Rhs = tuple[Callable, Callable, Callable | None, Aux | None, Callable | None, np.ndarray]


def _is_output(v: Any, dim: int) -> bool:
    return type(v) is np.ndarray and v.dtype == np.float64 and v.shape == (dim,)


def as_output(name: str, fn: Callable, dim: int) -> Callable:
    """Wrap ``fn`` so it returns a float64 (dim,) array (only used if it does not already)."""

    def wrapped(*args):
        v = np.asarray(fn(*args), dtype=float)
        if v.size != dim:
            raise FdeInputError(name, f"expected an array of length {dim}, got shape {v.shape}")
        return v.reshape(dim)

    return wrapped


def plain_rhs(f: Callable, y0a: np.ndarray, jac: Callable | None) -> Rhs:
    """f(t, y) without delays: y_delayed is y and z is 0 for the methods' four-argument form."""
    dim = y0a.size
    fu = f
    f0 = f(0.0, y0a)
    if not _is_output(f0, dim):
        fu = as_output("f", f, dim)
        f0 = fu(0.0, y0a)

    def fe(m, t, y):
        return fu(t, y)

    def f4(t, y, yd, z):
        return fu(t, y)

    jac4 = None if jac is None else (lambda t, y, yd, z: jac(t, y))
    return fe, f4, jac4, None, None, f0


def counted_g(g: Callable, dim: int, stats: dict[str, Any]) -> Callable:
    """g(y) that counts its calls in ``stats['g_evals']`` and checks its length."""

    def gfun(y):  # count, and convert only when needed
        stats["g_evals"] += 1
        v = g(y)
        if type(v) is not np.ndarray or v.dtype != np.float64 or v.shape != (dim,):
            v = np.asarray(v, dtype=float)
            if v.size != dim:
                raise FdeInputError("g", f"expected an array of length {dim}, got shape {v.shape}")
            v = v.reshape(dim)
        return v

    return gfun


def delayed_rhs(
    f: Callable,
    y0a: np.ndarray,
    h: float,
    N: int,
    *,
    delay: Callable | None,
    window: Callable | None,
    g: Callable | None,
    jac: Callable | None,
    window_policy: str,
    out: Output,
    stats: dict[str, Any],
    ring: bool = False,
) -> Rhs:
    """f(t, y, y_delayed, z) with the delay terms from an :class:`~.delays.Aux`.

    ``ring``: ring buffers even when every step is kept (the compiled loop's layout).
    """
    dim = y0a.size
    gfun = None if g is None else counted_g(g, dim, stats)
    # the full output doubles as the delay buffer; else ring buffers (memory free of N)
    aux = Aux(
        Y=out.Y if out.full and not ring else None,
        n_rows=N + 1,
        y0=y0a,
        h=h,
        delay=delay,
        window=window,
        g=gfun,
        window_policy=window_policy,
        stats=stats,
    )
    out.aux = None if out.full else aux
    stats["delay_buffer_rows"] = aux.nr
    commit = aux.commit if window is not None else None
    fu = f
    yd0, z0 = aux(0, 0.0, y0a)
    f0 = f(0.0, y0a, yd0, z0)
    if not _is_output(f0, dim):
        fu = as_output("f", f, dim)
        f0 = fu(0.0, y0a, yd0, z0)

    def fe(m, t, y):
        yd, z = aux(m, t, y)
        return fu(t, y, yd, z)

    return fe, fu, jac, aux, commit, f0


def make_rhs(
    f: Callable,
    y0a: np.ndarray,
    h: float,
    N: int,
    *,
    delay: Callable | None,
    window: Callable | None,
    g: Callable | None,
    jac: Callable | None,
    window_policy: str,
    out: Output,
    stats: dict[str, Any],
    ring: bool = False,
) -> Rhs:
    """:func:`plain_rhs` without delay and window, else :func:`delayed_rhs`."""
    if delay is None and window is None:
        return plain_rhs(f, y0a, jac)
    return delayed_rhs(
        f,
        y0a,
        h,
        N,
        delay=delay,
        window=window,
        g=g,
        jac=jac,
        window_policy=window_policy,
        out=out,
        stats=stats,
        ring=ring,
    )
