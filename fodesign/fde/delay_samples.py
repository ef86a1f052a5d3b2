"""d(t) and τ(t) depend on t only: they are sampled on the whole grid before the step loop.

(Short-memory runs keep only what the loop needs up front -- the nonzero components, the
largest value, the policy counts -- and evaluate a block of rows again when it is reached.)

:func:`sample` evaluates the function at every grid time t_m = m h -- once per chunk of times
when it has a ``grid`` attribute (e.g. a CasADi ``Function.map``), else once per time -- checks
each value as a per-step evaluation would, applies the window policy, and keeps only the
components that are nonzero somewhere (the others need no interpolation).  A bad value, or an
exception of the function, is stored and raised when the step loop reaches its time, so a run
that blows up earlier still returns its :class:`~fodesign.fde.BlowUp`.

:func:`stencils` turns the samples of a block of steps into the cubic stencils of
:mod:`.interp` (flat indices and weights, the same formulas row by row, so the values are those
of a per-step evaluation to the last bit); a step then only gathers and sums.
"""

from __future__ import annotations

from collections import OrderedDict
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from .exceptions import DelayError, FdeInputError, WindowError
from .interp import stencil

CHUNK = 4096  # grid rows per evaluation / stencil block: bounds the (rows, dim) temporaries
LAZY_CHUNK = 256  # the same for short-memory runs (keep=False), whose memory is O(rows · dim)


@dataclass(frozen=True)
class Samples:
    """Checked values of d(t) or τ(t) on the rows [0, n_ok) of the grid.

    ``scalar``: the function returned one number (``values`` (n_ok,), ``cols`` all components);
    else ``values`` (n_ok, len(cols)) for the components ``cols`` that are nonzero on some row,
    or None if not kept (then ``source(start, stop)`` evaluates rows again; use
    :meth:`rows`).  ``applied[m]``: components of row m whose negative τ the policy replaced.
    ``error`` (if not None) belongs to row n_ok.  ``vmax``: the largest value on [0, n_ok)
    (how far back a delay or window reaches).
    """

    scalar: bool
    values: np.ndarray | None
    cols: np.ndarray
    applied: np.ndarray
    n_ok: int
    error: Exception | None
    vmax: float = 0.0
    source: Callable[[int, int], np.ndarray] | None = None

    def check(self, m: int) -> None:
        if m >= self.n_ok and self.error is not None:
            raise self.error

    def rows(self, start: int, stop: int) -> np.ndarray:
        """Values of the rows [start, stop) (stop ≤ n_ok), (stop − start, len(cols))."""
        if self.values is not None:
            return self.values[start:stop]
        return self.source(start, stop)  # type: ignore[misc]


def _calls(fn: Callable, name: str, a: int, n: int, h: float, dim: int, scalar: bool | None):
    """Rows a..a+n−1 by one call per time, as an (n',) or (n', dim) array; stops at the first
    exception or misshapen value (returned, not raised)."""
    out: list = []
    for m in range(a, a + n):
        t = m * h  # the same Python float the step loop passes
        try:
            v = fn(t)
        except Exception as exc:  # re-raised when the step loop reaches t
            return out, scalar, exc
        if scalar is None:
            scalar = np.ndim(v) == 0
        if np.ndim(v) == 0:
            out.append(float(v) if scalar else np.full(dim, float(v)))
            continue
        x = np.asarray(v, dtype=float)
        if scalar or x.shape != (dim,):
            what = "a scalar at every t as at t = 0" if scalar else f"a scalar or {dim} values"
            return out, scalar, FdeInputError(name, f"expected {what}, got shape {x.shape}")
        out.append(x)
    return out, scalar, None


def _checked(name: str, X: np.ndarray, a: int, h: float, policy: str):
    """Rows of X (first grid row a) up to the first bad one: (values, replaced, error)."""
    scalar = X.ndim == 1
    X2 = X[:, None] if scalar else X
    if name == "delay":
        bad = ~(np.isfinite(X2) & (X2 >= 0.0))
        neg = None
    else:
        neg = X2 < 0.0
        bad = ~np.isfinite(X2) | (neg if policy == "error" else False)
    rows = np.flatnonzero(bad.any(axis=1))
    error = None
    if rows.size:
        r = int(rows[0])
        t = (a + r) * h
        x = X2[r]
        j = int(np.flatnonzero(bad[r])[0])
        if name == "delay":
            error = DelayError(t, j, float(x[j]))
        elif not np.all(np.isfinite(x)):
            got = float(x[0]) if scalar else x.tolist()
            error = FdeInputError("window", f"expected finite tau(t), got {got} at t={t}")
        else:
            error = WindowError(t, j, float(x[j]))
        X, X2 = X[:r], X2[:r]
    if neg is None:
        return X, np.zeros(len(X), dtype=np.int64), error
    neg = neg[: len(X)]
    applied = neg.sum(axis=1)
    if applied.any():
        X = np.where(neg[:, 0] if scalar else neg, np.abs(X) if policy == "abs" else 0.0, X)
    return X, applied, error


def _chunk(
    fn: Callable,
    grid,
    name: str,
    a: int,
    n: int,
    h: float,
    dim: int,
    policy: str,
    scalar: bool | None,
):
    """Checked rows a..a+n−1: (values, replaced counts, error or None, scalar)."""
    X = None
    if grid is not None:
        try:
            X = np.asarray(grid(h * np.arange(a, a + n)), dtype=float)
        except Exception:  # the per-time path below locates the failing time
            X = None
        if X is not None and not (
            X.shape == (n,)
            and scalar in (None, True)
            or X.shape == (n, dim)
            and scalar in (None, False)
        ):
            X = None  # not what a per-time call returns: let that path say why
    error = None
    if X is not None:
        scalar = X.ndim == 1
    else:
        rows, scalar, error = _calls(fn, name, a, n, h, dim, scalar)
        X = np.array(rows, dtype=float).reshape((len(rows),) if scalar else (-1, dim))
    X, app, err = _checked(name, X, a, h, policy)
    if err is not None:
        error = err  # a bad value comes before any call that failed after it
    return X, app, error, scalar


def sample(
    fn: Callable,
    h: float,
    n_rows: int,
    dim: int,
    name: str,
    policy: str = "error",
    *,
    keep: bool = True,
) -> Samples:
    """Values of ``fn`` (``name`` "delay" or "window") at t_m = m h, m < n_rows (module doc).

    ``keep=False`` (short-memory runs): a vector function's values are not stored (that is
    N numbers per nonzero component); :meth:`Samples.rows` evaluates a block again when the
    step loop needs it (d and τ depend on t only, so the values are the same).
    """
    token = getattr(fn, "cache_token", None)
    if token is not None:  # the same d(t) or τ(t) on the same grid: the same samples
        key = (token, h, n_rows, dim, name, policy, keep)
        hit = _SAMPLES.get(key)
        if hit is not None:
            _SAMPLES.move_to_end(key)
            return hit
        out = _sample(fn, h, n_rows, dim, name, policy, keep=keep)
        _SAMPLES[key] = out
        while len(_SAMPLES) > _SAMPLES_SIZE:
            _SAMPLES.popitem(last=False)
        return out
    return _sample(fn, h, n_rows, dim, name, policy, keep=keep)


#: Samples kept per process for functions that carry a ``cache_token`` (the simulator's d(t)
#: and τ(t) of a formulation): a campaign's cases share their grid.
_SAMPLES: OrderedDict = OrderedDict()
_SAMPLES_SIZE = 8


def _sample(fn: Callable, h: float, n_rows: int, dim: int, name: str, policy: str, *,
            keep: bool) -> Samples:  # fmt: skip
    grid = getattr(fn, "grid", None)
    scalar: bool | None = None
    vals: list[np.ndarray] = []
    applied: list[np.ndarray] = []
    error: Exception | None = None
    nonzero = np.zeros(dim, dtype=bool)
    vmax = 0.0
    step = CHUNK if keep else LAZY_CHUNK
    for a in range(0, n_rows, step):
        n = min(step, n_rows - a)
        X, app, error, scalar = _chunk(fn, grid, name, a, n, h, dim, policy, scalar)
        if X.size:
            vmax = max(vmax, float(X.max()))
        if keep or scalar:
            vals.append(X)
        elif X.size:
            nonzero |= (X != 0.0).any(axis=0)
        applied.append(app)
        if error is not None:
            break
    app = np.concatenate(applied) if applied else np.zeros(0, dtype=np.int64)
    n_ok = len(app)
    if scalar or scalar is None:
        v = np.concatenate(vals) if vals else np.zeros(0)
        return Samples(True, v, np.arange(dim), app, n_ok, error, vmax)
    if not keep:
        cols = np.flatnonzero(nonzero)

        def source(start: int, stop: int) -> np.ndarray:
            X = _chunk(fn, grid, name, start, stop - start, h, dim, policy, False)[0]
            return np.ascontiguousarray(X[:, cols])

        return Samples(False, None, cols, app, n_ok, error, vmax, source)
    V = np.concatenate(vals)
    cols = np.flatnonzero((V != 0.0).any(axis=0))
    return Samples(False, np.ascontiguousarray(V[:, cols]), cols, app, n_ok, error, vmax)


@dataclass(frozen=True)
class Stencils:
    """Interpolation data of rows [start, stop) of a vector ``Samples`` (component ``cols``).

    ``fi[r]``, ``w[r]`` (4, k): flat indices into the stored array and weights, so the value
    at s = t − v is ``(w[r] * A.ravel().take(fi[r])).sum(0)`` (rows m < 3 have fewer nodes,
    padded with weight 0 on row 0).  ``early[r]``: s ≤ 0 (delay) or s < 0 (window);
    ``zero[r]``: v = 0 (``nonzero`` its negation); the ``*_any`` lists say whether a row has
    any, ``fix[r]`` either.  ``s`` the offsets t − v; ``live[r]``: some stencil or v = 0 reads
    row m itself (the current estimate); ``touched[r]`` as
    :attr:`Aux.touched <fodesign.fde.delays.Aux>` (delay only).
    """

    start: int
    stop: int
    fi: np.ndarray
    w: np.ndarray
    s: np.ndarray
    early: np.ndarray
    zero: np.ndarray
    nonzero: np.ndarray
    early_any: list
    zero_any: list
    fix: list
    live: list
    touched: list


def stencils(
    smp: Samples,
    start: int,
    stop: int,
    h: float,
    ncols: int,
    colidx: np.ndarray,
    name: str,
    *,
    ring: int | None = None,
) -> Stencils:
    """Stencils of rows [start, stop) into an array of ``ncols`` columns (``colidx`` ↔ cols);
    with ``ring``, grid row r is stored at row r % ring (a ring buffer)."""
    m = np.arange(start, stop)
    V = smp.rows(start, stop)
    s = (m * h)[:, None] - V  # t_m = m h exactly as in the step loop
    u = np.maximum(s, 0.0) / h
    k = np.floor(u)
    lo = np.clip(k - 1.0, 0.0, (m - 3.0)[:, None])  # p = 4 nodes: start in [0, m − 3]
    x = u - lo
    si = lo.astype(np.intp)
    x1, x2, x3 = x - 1.0, x - 2.0, x - 3.0
    w = np.stack(
        [-x1 * x2 * x3 / 6.0, x * x2 * x3 / 2.0, -x * x1 * x3 / 2.0, x * x1 * x2 / 6.0], axis=1
    )
    rows = si[:, None, :] + np.arange(4)[None, :, None]
    if ring is not None:
        rows %= ring
    fi = rows * ncols + colidx[None, None, :]
    for r in range(max(0, 3 - start)):  # rows m < 3: fewer nodes (the formulas of `stencil`)
        if r >= len(m):
            break
        f_r, w_r = stencil(u[r], start + r, colidx, ncols)  # rows < 3 < ring: no wrap
        p = len(w_r)
        fi[r, :p], w[r, :p] = f_r, w_r
        fi[r, p:], w[r, p:] = colidx, 0.0
    early = s <= 0.0 if name == "delay" else s < 0.0
    zero = V == 0.0
    early_any, zero_any = early.any(axis=1), zero.any(axis=1)
    # row m (the estimate) is read by a stencil ending there, or (delay) by d = 0 (y itself);
    # a zero window reads nothing (z = 0)
    live = ((si + 3 >= m[:, None]) & ~zero).any(axis=1) | (m < 3)
    if name == "delay":
        live |= zero.any(axis=1)
    # a stencil ending at node m, unless s ≤ 0 (then y0); components without a delay are not
    # in ``cols`` (their y_delayed is y itself, which the implicit method iterates on)
    touched = ((u > (m - 3)[:, None]) & ~early).any(axis=1)
    return Stencils(
        start,
        stop,
        np.ascontiguousarray(fi),
        np.ascontiguousarray(w),
        s,
        early,
        zero,
        ~zero,
        early_any.tolist(),
        zero_any.tolist(),
        (early_any | zero_any).tolist(),
        live.tolist(),
        touched.tolist(),
    )
