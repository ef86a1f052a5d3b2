"""Discrete and distributed delays: y(t − d(t)) and ∫_{t−τ(t)}^{t} g(y(r)) dr from the stored grid.

* y(t − d): cubic Lagrange interpolation (order 4 for smooth y) on the four grid nodes around
  s = t − d, shifted to stay inside [0, m]; node m is the *current estimate* of y_m (written into
  the history row before each evaluation), so d(t) < h is handled, and s ≤ 0 gives y0 exactly.
* z = G(t) − G(t − τ) with the running integral G(t) = ∫_0^t g(y), accumulated by the trapezoid
  rule (G_m uses g of the current estimate of y_m) and read off by the same interpolation;
  G(s) = g(y0)·s for s < 0 (constant history).  Two lookups per step, O(dim) work.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from .exceptions import DelayError, FdeInputError, WindowError


def _lagrange(x: float, p: int) -> list[float]:
    """Weights of the p equispaced nodes 0..p−1 at x (p ≤ 4)."""
    if p == 4:
        x1, x2, x3 = x - 1.0, x - 2.0, x - 3.0
        return [-x1 * x2 * x3 / 6.0, x * x2 * x3 / 2.0, -x * x1 * x3 / 2.0, x * x1 * x2 / 6.0]
    if p == 3:
        x1, x2 = x - 1.0, x - 2.0
        return [x1 * x2 / 2.0, -x * x2, x * x1 / 2.0]
    if p == 2:
        return [1.0 - x, x]
    return [1.0]


def interp_scalar(A: np.ndarray, u: float, m: int) -> np.ndarray:
    """Value at grid coordinate u = s/h ∈ [0, m] of the rows A[0..m] (all components)."""
    p = 4 if m >= 3 else m + 1
    k = int(u)
    start = min(max(k - 1, 0), m + 1 - p)
    w = _lagrange(u - start, p)
    if p == 4:
        return w[0] * A[start] + w[1] * A[start + 1] + w[2] * A[start + 2] + w[3] * A[start + 3]
    out = w[0] * A[start]
    for i in range(1, p):
        out = out + w[i] * A[start + i]
    return out


def interp_vector(A: np.ndarray, u: np.ndarray, m: int, cols: np.ndarray) -> np.ndarray:
    """Per-component version: component j at coordinate u[j] (u ≥ 0 assumed)."""
    p = 4 if m >= 3 else m + 1
    k = np.floor(u)
    start = np.clip(k - 1.0, 0.0, float(m + 1 - p))
    x = u - start
    si = start.astype(np.intp)
    if p == 4:
        x1, x2, x3 = x - 1.0, x - 2.0, x - 3.0
        return (
            (-x1 * x2 * x3 / 6.0) * A[si, cols]
            + (x * x2 * x3 / 2.0) * A[si + 1, cols]
            + (-x * x1 * x3 / 2.0) * A[si + 2, cols]
            + (x * x1 * x2 / 6.0) * A[si + 3, cols]
        )
    out = np.zeros_like(u)
    for i in range(p):
        w = np.ones_like(u)
        for j in range(p):
            if j != i:
                w = w * (x - j) / (i - j)
        out = out + w * A[si + i, cols]
    return out


def stencil(u: np.ndarray, m: int, cols: np.ndarray, dim: int) -> tuple[np.ndarray, np.ndarray]:
    """Flat indices (p, k) into a C-ordered (rows, dim) array and the weights (p, k) of
    :func:`interp_vector` (same formulas), so a value is ``(w * A.ravel().take(fi)).sum(0)``.
    Depends on t only (through u and m): computed once per step and reused by every
    evaluation of that step."""
    p = 4 if m >= 3 else m + 1
    k = np.floor(u)
    start = np.clip(k - 1.0, 0.0, float(m + 1 - p))
    x = u - start
    si = start.astype(np.intp)
    if p == 4:
        x1, x2, x3 = x - 1.0, x - 2.0, x - 3.0
        w = np.stack([-x1 * x2 * x3 / 6.0, x * x2 * x3 / 2.0, -x * x1 * x3 / 2.0,
                      x * x1 * x2 / 6.0])
    else:
        rows = []
        for i in range(p):
            wi = np.ones_like(u)
            for j in range(p):
                if j != i:
                    wi = wi * (x - j) / (i - j)
            rows.append(wi)
        w = np.stack(rows)
    fi = (si[None, :] + np.arange(p)[:, None]) * dim + cols[None, :]
    return fi, w


class Aux:
    """Evaluator of (y_delayed, z) at step m for the current estimate of y_m.

    Writes the estimate into ``Y[m]`` (and G_m, g(y_m) into its own rows) so interpolation
    stencils that reach node m use it; ``touched`` tells whether the last y(t − d) did (then
    y_delayed depends on the estimate with an O(1) weight, which implicit methods must honour).
    ``stats['window_policy_applied']`` counts component evaluations where a negative τ was
    replaced.
    """

    def __init__(
        self,
        *,
        Y: np.ndarray,
        y0: np.ndarray,
        h: float,
        delay: Callable | None,
        window: Callable | None,
        g: Callable | None,
        window_policy: str,
        stats: dict,
    ) -> None:
        self.Y = Y
        self.y0 = y0
        self.h = h
        self.delay = delay
        self.window = window
        self.g = g
        self.policy = window_policy
        self.stats = stats
        dim = y0.shape[0]
        self.dim = dim
        self.cols = np.arange(dim)
        self.zero = np.zeros(dim)
        self.touched = False
        self._dcache: tuple | None = None  # per-step stencils: (m, t, ...)
        self._wcache: tuple | None = None
        if window is not None:
            assert g is not None
            self.Gc = np.zeros_like(Y)
            self.gv = np.zeros_like(Y)
            g0 = self._g(y0)
            self.gv[0] = g0
            self.g0 = g0

    def _g(self, y: np.ndarray) -> np.ndarray:
        return self.g(y)  # type: ignore[misc]  (solve passes a converting, counting g)

    def __call__(self, m: int, t: float, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        self.Y[m] = y
        self.touched = False
        yd = self._delayed(m, t) if self.delay is not None else y
        z = self._window(m, t, y) if self.window is not None else self.zero
        return yd, z

    def _delayed(self, m: int, t: float) -> np.ndarray:
        d = self.delay(t)  # type: ignore[misc]
        if np.ndim(d) == 0:
            d = float(d)
            if not d >= 0.0 or d == float("inf"):
                raise DelayError(t, 0, d)
            s = t - d
            if s <= 0.0:
                return self.y0
            u = s / self.h
            self.touched = u > m - 3  # the cubic stencil then includes node m (the estimate)
            return interp_scalar(self.Y, u, m)
        c = self._dcache
        if c is None or c[0] != m or c[1] != t:
            c = self._delay_stencil(m, t, d)
        _, _, touched, idx, fi, w, early = c
        self.touched = touched
        # components with d = 0 read the current estimate Y[m] (what the stencil would return)
        val = self.Y[m].copy()
        if idx.size:
            val[idx] = (w * self.Y.reshape(-1).take(fi)).sum(axis=0)
        return np.where(early, self.y0, val) if early is not None else val

    def _delay_stencil(self, m: int, t: float, d) -> tuple:
        d = np.asarray(d, dtype=float)
        if d.shape != (self.dim,):
            raise FdeInputError("delay", f"expected a scalar or {self.dim} values, got shape "
                                f"{d.shape}")
        if not np.all(np.isfinite(d) & (d >= 0.0)):
            j = int(np.flatnonzero(~(np.isfinite(d) & (d >= 0.0)))[0])
            raise DelayError(t, j, float(d[j]))
        s = t - d
        u = np.maximum(s, 0.0) / self.h
        touched = bool(np.any(u > m - 3))
        idx = np.flatnonzero(d > 0.0)
        fi, w = stencil(u[idx], m, self.cols[idx], self.dim)
        early = s <= 0.0
        c = (m, t, touched, idx, fi, w, early if early.any() else None)
        self._dcache = c
        return c

    def _policy(self, tau, t: float):
        if self.policy == "error":
            j = int(np.flatnonzero(np.atleast_1d(tau) < 0.0)[0])
            raise WindowError(t, j, float(np.atleast_1d(tau)[j]))
        self.stats["window_policy_applied"] += int(np.count_nonzero(np.atleast_1d(tau) < 0.0))
        if self.policy == "abs":
            return abs(tau) if np.ndim(tau) == 0 else np.abs(tau)
        return max(tau, 0.0) if np.ndim(tau) == 0 else np.maximum(tau, 0.0)

    def _window(self, m: int, t: float, y: np.ndarray) -> np.ndarray:
        gy = self._g(y)
        gv, Gc, h = self.gv, self.Gc, self.h
        if m > 0:
            Gm = Gc[m - 1] + (0.5 * h) * (gv[m - 1] + gy)
            Gc[m] = Gm
            gv[m] = gy
        else:
            Gm = Gc[0]
        tau = self.window(t)  # type: ignore[misc]
        if np.ndim(tau) == 0:
            tau = float(tau)
            if not abs(tau) < float("inf"):
                raise FdeInputError("window", f"expected finite tau(t), got {tau} at t={t}")
            if tau < 0.0:
                tau = self._policy(tau, t)
            s = t - tau
            if s < 0.0:
                return Gm - self.g0 * s
            return Gm - interp_scalar(Gc, s / h, m)
        c = self._wcache
        if c is None or c[0] != m or c[1] != t:
            c = self._window_stencil(m, t, tau)
        elif c[2]:
            self.stats["window_policy_applied"] += c[2]  # counted per evaluation, as uncached
        _, _, _, idx, fi, w, early, g0s = c
        # tau = 0: an empty window, z = 0 (the stencil would return Gm itself)
        z = np.zeros(self.dim)
        if idx.size:
            val = (w * Gc.reshape(-1).take(fi)).sum(axis=0)
            if early is not None:
                val = np.where(early, -g0s, val)  # constant history: G(s) = g(y0) s for s < 0
            z[idx] = Gm[idx] - val
        return z

    def _window_stencil(self, m: int, t: float, tau) -> tuple:
        tau = np.asarray(tau, dtype=float)
        if tau.shape != (self.dim,):
            raise FdeInputError("window", f"expected a scalar or {self.dim} values, got shape "
                                f"{tau.shape}")
        if not np.all(np.isfinite(tau)):
            raise FdeInputError("window", f"expected finite tau(t), got {tau.tolist()} at t={t}")
        applied = 0
        if (tau < 0.0).any():
            before = self.stats["window_policy_applied"]
            tau = self._policy(tau, t)
            applied = self.stats["window_policy_applied"] - before
        s = t - tau
        idx = np.flatnonzero(tau != 0.0)
        si = s[idx]
        fi, w = stencil(np.maximum(si, 0.0) / self.h, m, self.cols[idx], self.dim)
        early = si < 0.0
        g0s = -self.g0[idx] * si
        c = (m, t, applied, idx, fi, w, early if early.any() else None, g0s)
        self._wcache = c
        return c

    def commit(self, m: int, y: np.ndarray) -> None:
        """Make row m of the running integral use the accepted y_m (implicit methods)."""
        self.Y[m] = y
        if self.window is not None and m > 0:
            gy = self._g(y)
            self.gv[m] = gy
            self.Gc[m] = self.Gc[m - 1] + (0.5 * self.h) * (self.gv[m - 1] + gy)
