"""Discrete and distributed delays: y(t − d(t)) and ∫_{t−τ(t)}^{t} g(y(r)) dr from the stored grid.

* y(t − d): cubic Lagrange interpolation (:mod:`.interp`, order 4 for smooth y) on the four
  grid nodes around s = t − d, shifted to stay inside [0, m]; node m is the *current estimate*
  of y_m (written into the history row before each evaluation), so d(t) < h is handled, and
  s ≤ 0 gives y0 exactly.
* z = G(t) − G(t − τ) with the running integral G(t) = ∫_0^t g(y), accumulated by the trapezoid
  rule (G_m uses g of the current estimate of y_m) and read off by the same interpolation;
  G(s) = g(y0)·s for s < 0 (constant history).

d and τ depend on t only, so their values and stencils come precomputed (:mod:`.grid`); a
step gathers and sums over the components with a nonzero delay / window, and its second
evaluation reuses the gathered values when no stencil reaches node m.

Short-memory runs pass ``Y=None``: y (its delayed components only) and G then live in ring
buffers of ceil(max d / h, max τ / h) + 5 rows (row m at m mod rows), the window the largest
delay over the horizon needs, and vector d, τ are evaluated again per block instead of stored
(:func:`~fodesign.fde.delay_samples.sample` with ``keep=False``), so memory does not grow with N
(a scalar d or τ keeps its N values: one number per step).
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

from .delay_samples import CHUNK, LAZY_CHUNK, sample, stencils
from .interp import interp_scalar, interp_vector, stencil

__all__ = ["Aux", "interp_scalar", "interp_vector", "stencil"]


class Aux:
    """Evaluator of (y_delayed, z) at step m for the current estimate of y_m.

    d(t) and τ(t) are sampled on the whole grid at construction (:mod:`.grid`) and their
    stencils built per block of steps, so a step only gathers and sums over the components
    with a nonzero delay / window.  Writes the estimate into ``Y[m]`` when a stencil of step m
    reaches node m, so it uses it (G_m, g(y_m) always, into their own rows; the accepted y_m
    is stored by the driver); ``touched`` tells whether
    the last y(t − d) did (then y_delayed depends on the estimate with an O(1) weight, which
    implicit methods must honour).  ``own`` indexes the components whose y_delayed is y itself
    at every step (no delay, or no ``delay`` at all), None if there are none: implicit methods
    iterate on those entries rather than re-evaluate.  ``stats['window_policy_applied']``
    counts component evaluations where a negative τ was replaced.
    """

    def __init__(
        self,
        *,
        Y: np.ndarray | None,
        n_rows: int,
        y0: np.ndarray,
        h: float,
        delay: Callable | None,
        window: Callable | None,
        g: Callable | None,
        window_policy: str,
        stats: dict,
    ) -> None:
        self.y0 = y0
        self.h = h
        self.g = g
        self.stats = stats
        dim = y0.shape[0]
        self.dim = dim
        self.zero = np.zeros(dim)
        self.touched = False
        self.ds = self.ws = None
        self.own = slice(0, dim)
        self._dtab = self._wtab = None  # stencils of the current block
        self._dlast: tuple = (-1, None)  # (m, gathered value): reused while row m is not read
        self._wlast: tuple = (-1, None)
        keep = Y is not None  # ring buffers: do not hold N rows of d, τ either
        self.block = CHUNK if keep else LAZY_CHUNK  # stencil rows per block
        if delay is not None:
            self.ds = sample(delay, h, n_rows, dim, "delay", keep=keep)
            self.dsel = _index(self.ds.cols)
            self.y0d = y0[self.ds.cols]
            rest = np.setdiff1d(np.arange(dim), self.ds.cols)
            self.own = _index(rest) if rest.size else None
        if window is not None:
            self.ws = sample(window, h, n_rows, dim, "window", window_policy, keep=keep)
        self._ysel = None  # the columns of y the buffer holds (None: all, the full output)
        self._ycols = self.ds.cols if self.ds is not None else None  # stencil columns of Y
        if Y is None:
            # ring buffers: the rows the widest stencil reaches back (m − D − 2 .. m) and slack,
            # and only the delayed components (the others are never interpolated)
            reach = max(smp.vmax for smp in (self.ds, self.ws) if smp is not None)
            cols = self.ds.cols if self.ds is not None else np.zeros(0, dtype=np.intp)
            if cols.size < dim:
                self._ysel = _index(cols) if cols.size else slice(0, 0)
            self._ycols = np.arange(cols.size)
            Y = np.zeros((min(n_rows, math.ceil(reach / h) + 5), cols.size))
        self.Y = Y
        self.Yflat = Y.reshape(-1)
        self.nr = nr = Y.shape[0]  # storage rows: row m of the grid is row m % nr
        if window is not None:
            assert g is not None
            ws = self.ws
            self.applied = ws.applied.tolist()
            # the running integral only for components whose window is ever nonzero
            self.wsel = _index(ws.cols)
            self.wview = isinstance(self.wsel, slice)  # z[wsel] is a view: write into it
            k = len(ws.cols)
            self.Gc = np.zeros((nr, k))
            self.Gflat = self.Gc.reshape(-1)
            self.gv = np.zeros((nr, k))
            self._gtmp = np.empty(k)
            self._half_h = np.full(k, 0.5 * h)  # array × array: cheaper than a Python float
            g0 = self._g(y0).copy()  # kept: g may reuse its output array
            self.gv[0] = g0[self.wsel]
            self.g0 = g0
            self.g0w = g0[ws.cols]

    def put(self, m: int, y: np.ndarray) -> None:
        """Store (the delayed components of) y_m in its buffer row."""
        self.Y[m % self.nr] = y if self._ysel is None else y[self._ysel]

    def _g(self, y: np.ndarray) -> np.ndarray:
        return self.g(y)  # type: ignore[misc]  (solve passes a converting, counting g)

    def __call__(self, m: int, t: float, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        self.touched = False
        yd = self._delayed(m, y) if self.ds is not None else y
        z = self._window(m, y) if self.ws is not None else self.zero
        return yd, z

    def _table(self, smp, m: int, ncols: int, name: str):
        """Stencils of the block of steps holding m (built when the loop enters it)."""
        smp.check(m)  # a bad d / τ (or a failed call) at this step raises here
        a = m - m % self.block
        return stencils(
            smp,
            a,
            min(a + self.block, smp.n_ok),
            self.h,
            ncols,
            self._ycols if name == "delay" else np.arange(ncols),
            name,
            ring=self.nr,
        )

    def _delayed(self, m: int, y: np.ndarray) -> np.ndarray:
        ds = self.ds
        if ds.scalar:
            self.put(m, y)  # the stencil may reach node m
            ds.check(m)
            s = m * self.h - float(ds.values[m])
            if s <= 0.0:
                return self.y0
            u = s / self.h
            self.touched = u > m - 3  # the cubic stencil then includes node m (the estimate)
            return interp_scalar(self.Y, u, m, ring=self.nr)
        tb = self._dtab
        if tb is None or not tb.start <= m < tb.stop:
            tb = self._dtab = self._table(ds, m, self.Y.shape[1], "delay")
        r = m - tb.start
        self.touched = tb.touched[r]
        live = tb.live[r]
        if live:
            self.put(m, y)  # a stencil reads node m: the current estimate
        last = self._dlast
        if last[0] == m and not live:
            v = last[1]  # same step, stencils clear of the estimate: same value
        else:
            v = _add_rows(tb.w[r] * self.Yflat.take(tb.fi[r]), axis=0)
            if tb.fix[r]:
                v = np.where(tb.zero[r], y[self.dsel], v)  # d = 0: the estimate itself
                v = np.where(tb.early[r], self.y0d, v)  # t − d ≤ 0: constant history
            self._dlast = (m, v)
        yd = y.copy()  # components without delay read the estimate
        yd[self.dsel] = v
        return yd

    def _trapezoid_row(self, m: int, gy: np.ndarray) -> np.ndarray:
        """G_m = G_{m−1} + (h/2)(g_{m−1} + g_m), written in place (stencils reaching m read it)."""
        Gc, gv, nr, tmp = self.Gc, self.gv, self.nr, self._gtmp
        i, j = m % nr, (m - 1) % nr
        # the same three roundings as G_{m−1} + (0.5 h)·(g_{m−1} + g_m), without temporaries
        np.add(gv[j], gy, out=tmp)
        np.multiply(self._half_h, tmp, out=tmp)
        Gm = Gc[i]
        np.add(Gc[j], tmp, out=Gm)
        gv[i] = gy
        return Gm

    def _window(self, m: int, y: np.ndarray) -> np.ndarray:
        gy = self.g(y)[self.wsel]  # type: ignore[misc]
        Gc, h, ws, nr = self.Gc, self.h, self.ws, self.nr
        Gm = self._trapezoid_row(m, gy) if m > 0 else Gc[0]
        if ws.scalar:
            ws.check(m)
            if self.applied[m]:
                self.stats["window_policy_applied"] += 1
            s = m * h - float(ws.values[m])
            if s < 0.0:
                return Gm - self.g0 * s
            return Gm - interp_scalar(Gc, s / h, m, ring=nr)
        tb = self._wtab
        if tb is None or not tb.start <= m < tb.stop:
            tb = self._wtab = self._table(ws, m, len(ws.cols), "window")
        n = self.applied[m]
        if n:
            self.stats["window_policy_applied"] += n
        r = m - tb.start
        last = self._wlast
        if last[0] == m and not tb.live[r]:
            val = last[1]  # same step, stencils clear of node m: same value
        else:
            val = _add_rows(tb.w[r] * self.Gflat.take(tb.fi[r]), axis=0)
            if tb.early_any[r]:
                # constant history: G(s) = g(y0) s for s < 0
                val = np.where(tb.early[r], -(-self.g0w * tb.s[r]), val)
            self._wlast = (m, val)
        z = np.zeros(self.dim)
        zc = z[self.wsel] if self.wview else np.zeros(len(val))
        if tb.zero_any[r]:
            np.subtract(Gm, val, out=zc, where=tb.nonzero[r])  # tau = 0: empty window, z = 0
        else:
            np.subtract(Gm, val, out=zc)
        if not self.wview:
            z[self.wsel] = zc
        return z

    def commit(self, m: int, y: np.ndarray) -> None:
        """Make row m of the running integral use the accepted y_m (implicit methods)."""
        self.put(m, y)
        if self.ws is not None and m > 0:
            self._trapezoid_row(m, self.g(y)[self.wsel])  # type: ignore[misc]


_add_rows = np.add.reduce  # what ndarray.sum calls, without its Python wrapper


def _index(cols: np.ndarray):
    """A slice when the components are contiguous (cheaper than fancy indexing per step)."""
    if cols.size and np.array_equal(cols, np.arange(cols[0], cols[-1] + 1)):
        return slice(int(cols[0]), int(cols[-1]) + 1)
    return cols
