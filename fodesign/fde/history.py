"""Lag (memory) sums of the product-integration rules, naive or by blocked FFT.

At step m both rules need convolutions  Σ_{j<m} K[m−j] f_j  of the stored right-hand sides with
the kernels of :mod:`fodesign.fde.weights`.  The blocked scheme (Hairer–Lubich–Schlichte 1985,
as in Garrappa's fde12 / FDE_PI12_PC) splits them:

* the *local* part, sources in the current leaf block of ``r`` steps, is summed directly at each
  step (a (2G, i) @ (i, dim) product, i < r);
* everything older arrives through *squares*: when c = r·2^l·(odd) steps are done, the block
  [c−B, c) with B = r·2^l is convolved with the kernel once and added to the lag arrays of the
  next B targets [c, c+B).  Each source reaches each target through exactly one square (the
  divide-and-conquer of the triangle [0, N]²), so the result equals the naive sum up to rounding.

Squares with 2B²·dim ≤ ``DIRECT_ELEMS`` are a dense Toeplitz product, larger ones an rFFT of
length 2B (the wrap-around of a length-2B circular convolution misses the target rows; the
transform runs along the contiguous axis of the transposed block), so one level costs
O(N log N) and the whole history O(N log² N).  The FFTs work on a few columns at a time in
reused scratch arrays (``numpy.fft`` with ``out=``): fresh temporaries of the big levels cost
more in page faults than the transforms themselves.  ``naive`` is the same code with one leaf
covering everything: O(N²), kept as the independent reference.

Both keep every f_j (memory (N+1)·dim·4 floats with the lag arrays): for long horizons or
large systems use the short-memory ``"soe"`` history (:mod:`.soe_history`).
"""

from __future__ import annotations

import numpy as np
import scipy.fft

from fodesign.solver_names import HISTORIES as HISTORY_DOCS

from .base import HistoryKind, HistorySetup, register_history
from .weights import Kernels
from .weights import kernels as _kernels

LEAF = 32  # leaf block: local direct sums cost O(LEAF·dim) per step
DIRECT_ELEMS = 1 << 19  # squares with 2B²·dim ≤ this are dense products, larger ones FFT
_FFT_CHUNK_ELEMS = 1 << 18  # columns × 2B per FFT chunk: ~19 MB of scratch, reused


class History:
    """Lag arrays and their update for one run.

    Parameters
    ----------
    kernels
        One :class:`Kernels` per distinct order; each long enough for every distance used
        (≥ 2·N + 2 entries covers the largest square).
    runs
        ``(slice, g)`` pairs: component slice and the index of its kernel in ``kernels``.
    F
        (N+1, dim) storage of the right-hand sides, filled by the driver.
    mode
        ``"fft"`` (blocked) or ``"naive"``.
    """

    def __init__(
        self,
        kernels: list[Kernels],
        runs: list[tuple[slice, int]],
        F: np.ndarray,
        n_steps: int,
        mode: str,
        *,
        leaf: int = LEAF,
        direct_elems: int = DIRECT_ELEMS,
    ) -> None:
        self.kernels = kernels
        self.runs = runs
        self.F = F
        self.N = n_steps
        dim = F.shape[1]
        self.dim = dim
        self.G = len(kernels)
        self.leaf = leaf if mode == "fft" else n_steps + 1
        # dense Toeplitz products beat FFT calls for small blocks; the cap on their size also
        # keeps OpenBLAS single-threaded there (its threads thrash on a loaded 2-core machine)
        self.direct_elems = direct_elems
        R = min(self.leaf, n_steps + 1)
        self.R = R
        # Wrev[g, R−d] = pred_g[d], Wrev[G+g, R−d] = corr_g[d] for d = 1..R: the local sum with
        # i sources is Wrev[:, R−i:] @ F[m−i:m] (a view, no per-step allocation of weights).
        W = np.empty((2 * self.G, R))
        for g, k in enumerate(kernels):
            W[g] = k.pred[R:0:-1]
            W[self.G + g] = k.corr[R:0:-1]
        self.Wrev = W
        comp_g = np.empty(dim, dtype=np.intp)
        for sl, g in runs:
            comp_g[sl] = g
        self.sel_pred = comp_g
        self.sel_corr = comp_g + self.G
        self.cols = np.arange(dim)
        self._cache: dict[tuple[int, int], object] = {}
        # lag[m, 0] predictor, lag[m, 1] corrector: one row read per step
        self.lag = np.empty((F.shape[0], 2, dim))
        self.lagP = self.lag[:, 0]
        self.lagC = self.lag[:, 1]
        # S = Wrev[:, R−i:] @ F[m−i:m] is (2G, dim); S[sel2, cols2] picks each component's order
        self.sel2 = np.vstack([comp_g, comp_g + self.G])
        self.cols2 = np.vstack([np.arange(dim), np.arange(dim)])
        self.squares = 0
        self._scratch: tuple[np.ndarray, ...] = ()

    def init_lags(self, y0: np.ndarray, f0: np.ndarray) -> None:
        """Start values: y0 in both, plus the extra f_0 weight (ã_m − a_m) of the corrector."""
        self.lagP[:] = y0
        self.lagC[:] = y0
        n1 = self.N + 1
        for sl, g in self.runs:
            self.lagC[:, sl] += self.kernels[g].start[:n1, None] * f0[sl]

    # -- the per-step interface of a registered history (base.HistoryKind) ----------------------
    def lags(self, m: int) -> np.ndarray:
        """(2, dim): predictor and corrector lag sums of step m (local part + squares)."""
        i = m % self.leaf
        if i:
            R = self.R
            if self.G == 1:
                return self.lag[m] + self.Wrev[:, R - i :] @ self.F[m - i : m]
            S = self.Wrev[:, R - i :] @ self.F[m - i : m]
            return self.lag[m] + S[self.sel2, self.cols2]
        self.square(m)
        return self.lag[m].copy()

    def push(self, m: int, fy: np.ndarray) -> None:
        self.F[m] = fy

    def finish(self, stats: dict) -> None:
        stats["squares"] = self.squares

    # -- squares -------------------------------------------------------------------------------
    def square(self, c: int) -> None:
        """Add sources [c−B, c) to targets [c, c+B); B = leaf·2^l with c/B odd."""
        q = c // self.leaf
        B = self.leaf * (q & -q)
        nt = min(B, self.N + 1 - c)
        if nt <= 0:
            return
        self.squares += 1
        src = self.F[c - B : c]
        if 2 * B * B * (self.dim if len(self.runs) == 1 else 1) <= self.direct_elems:
            for sl, g in self.runs:
                M = self._toeplitz(B, g)
                out = M @ src[:, sl]
                self.lagP[c : c + nt, sl] += out[:nt]
                self.lagC[c : c + nt, sl] += out[B : B + nt]
        else:
            n2 = 2 * B
            w_max = max(1, _FFT_CHUNK_ELEMS // n2)
            Xf, Ff, Pf, pf = self._buffers(w_max * n2)
            for sl, g in self.runs:
                Kh = self._kernel_fft(B, g)  # (2, 1, B+1): predictor and corrector
                for a in range(sl.start, sl.stop, w_max):
                    b = min(sl.stop, a + w_max)
                    w = b - a
                    X = Xf[: w * n2].reshape(w, n2)
                    Fh = Ff[: w * (B + 1)].reshape(w, B + 1)
                    P = Pf[: 2 * w * (B + 1)].reshape(2, w, B + 1)
                    p = pf[: 2 * w * n2].reshape(2, w, n2)
                    # transform along the last (contiguous) axis: ~2.5× faster than axis 0
                    X[:, :B] = src[:, a:b].T
                    X[:, B:] = 0.0
                    np.fft.rfft(X, axis=-1, out=Fh)
                    np.multiply(Fh[None], Kh, out=P)
                    np.fft.irfft(P, n=n2, axis=-1, out=p)
                    self.lag[c : c + nt, :, a:b] += p[:, :, B - 1 : B - 1 + nt].transpose(2, 0, 1)

    def _buffers(self, n: int) -> tuple[np.ndarray, ...]:
        """Flat scratch for an FFT chunk of n = columns × 2B reals (grown when needed)."""
        if not self._scratch or self._scratch[0].size < n:
            # X (w, 2B) real, its transform (w, B+1) and the two products (2, w, B+1)
            # complex, their inverse transforms (2, w, 2B) real; w (B+1) ≤ n
            self._scratch = (
                np.empty(n),
                np.empty(n, complex),
                np.empty(2 * n, complex),
                np.empty(2 * n),
            )
        return self._scratch

    def _toeplitz(self, B: int, g: int) -> np.ndarray:
        key = (B, g)
        M = self._cache.get(key)
        if M is None:
            # T[t, s] = K[B + t − s]: target c+t, source c−B+s
            d = B + np.arange(B)[:, None] - np.arange(B)[None, :]
            k = self.kernels[g]
            M = np.vstack([k.pred[d], k.corr[d]])
            self._cache[key] = M
        return M  # type: ignore[return-value]

    def _kernel_fft(self, B: int, g: int) -> np.ndarray:
        key = (B, g)
        v = self._cache.get(key)
        if v is None:
            k = self.kernels[g]
            # distances 1..2B−1 → linear-convolution rows B−1..2B−2 are wrap-free for length 2B
            v = scipy.fft.rfft(np.vstack([k.pred[1 : 2 * B], k.corr[1 : 2 * B]]), n=2 * B, axis=-1)[
                :, None, :
            ]
            self._cache[key] = v
        return v  # type: ignore[return-value]


def _make(mode: str):
    def make(setup: HistorySetup) -> History:
        N, dim = setup.n_steps, setup.y0.size
        n_kernel = 2 * N + 4 if mode == "fft" else N + 2
        ks = [_kernels(a, setup.h, n_kernel) for a in setup.orders]
        F = np.empty((N + 1, dim))
        F[0] = setup.f0
        hist = History(ks, setup.runs, F, N, mode, leaf=LEAF)
        hist.init_lags(setup.y0, setup.f0)
        return hist

    return make


def _memory(mode: str):
    def memory(n_steps: int, dim: int, n_orders: int, soe_tol: float) -> int:
        n_kernel = 2 * n_steps + 4 if mode == "fft" else n_steps + 2
        # F, the two lag arrays and the stored y; three kernels per order
        return 8 * (4 * (n_steps + 1) * dim + 3 * n_kernel * n_orders)

    return memory


FFT = register_history(
    HistoryKind(
        name="fft",
        doc=HISTORY_DOCS["fft"],
        make=_make("fft"),
        memory=_memory("fft"),
    )
)
NAIVE = register_history(
    HistoryKind(
        name="naive",
        doc=HISTORY_DOCS["naive"],
        make=_make("naive"),
        memory=_memory("naive"),
    )
)
