"""Short-memory history: the product-integration lag sums by sum-of-exponentials recurrences.

Both rules' weights are integrals of the kernel K(τ) = τ^{α−1}/Γ(α) against a basis function
at distance d = m − j (:mod:`.weights`): the predictor's box on [(d−1)h, dh], the corrector's
hat on [(d−1)h, (d+1)h].  With K ≈ Σ_l w_l e^{−λ_l τ} on [δ, T] (:mod:`.soe`, δ = ``LOCAL`` h,
T = (N+1) h) each weight with d > ``LOCAL`` becomes geometric in d with the *same* ratios
q_l = e^{−λ_l h} for both rules:

    pred[d] ≈ Σ_l w_l h φ(λ_l h) q_l^{d−1},   corr[d] ≈ Σ_l w_l h φ(λ_l h)² q_l^{d−1},
    φ(z) = (1 − e^{−z})/z   (Laplace transforms of the box and the hat).

So one state per mode and component, H_l = Σ_j q_l^{J−j} f_j over the sources j ≤ J older than
the exact window, obeys H_l ← q_l^B H_l + Σ_i q_l^{B−1−i} f_{J+1+i} once per block of B =
``LOCAL`` steps and carries the whole old history; the last B..2B−1 values f_j (a ring
buffer) get their exact weights, and f_0's extra corrector weight (ã_m − a_m) is exact too.
Work and memory per state and step are O(K + LOCAL), independent of N.

Error: the basis functions are nonnegative, so the relative error of every approximated weight
is at most the kernel's certified relative bound ε on [δ, T]; a lag sum then errs by at most
ε · ((N+1)h)^α/Γ(α+1) · max_j |f_j| (``stats['history_error_bound']``), a perturbation of the
Volterra equation of that size at each step.
"""

from __future__ import annotations

import math

import numpy as np

from fodesign.solver_names import SOE_TOL_MAX, SOE_TOL_MIN, SOE_TOL_RULES

from .base import METHODS, HistoryKind, HistorySetup, register_history
from .base import SOE_TOL_RULES as _RULES
from .soe import kernel_on, soe_nodes
from .weights import kernels as _kernels
from .weights import trapezoid_start_weights, trapezoid_weights

LOCAL = 8  # steps with exact weights; the SOE serves distances ≥ LOCAL·h
START_BLOCK = 4096  # f_0's start weights are made per block of steps (no O(N) array)


def _start_weights(alpha: float, h: float, a: int, n: int) -> np.ndarray:
    """h^α/Γ(α+2) (ã_m − a_m), m = a..a+n−1: f_0's weight beyond the convolution (as fft's)."""
    cc = math.exp(alpha * math.log(h) - math.lgamma(alpha + 2.0))
    st = cc * (trapezoid_start_weights(alpha, n, a) - trapezoid_weights(alpha, n, a))
    if a == 0:
        st[0] = 0.0
    return st


class SoeHistory:
    """Mode states, ring buffer and weights of one run (see the module doc).

    Blocks of B = ``local`` steps: the ring holds 2B values f_j (slot j mod 2B), the current
    block and the one before; H holds everything older and is advanced once per block by
    one (K, B) @ (B, dim) product (H ← q^B H + Σ q^{B−1−i} f_{(b−1)B+i}).  At step m = bB + r
    the exact window is [(b−1)B, m): B + r distances, so the SOE serves distances ≥ B + 1
    (δ = B h).  ``Z`` stacks the rows the lag sums read -- K mode states, 2B ring slots, y0
    and f0 -- so each step's two sums are one (2, K+2B+2) @ (K+2B+2, dim) product with the
    weights of phase m mod 2B (f0's column is the start weight of step m).
    """

    def __init__(self, setup: HistorySetup, *, local: int = LOCAL) -> None:
        N, h = setup.n_steps, setup.h
        dim = setup.y0.size
        B = max(1, min(local, N))
        self.B = B
        self.nodes = soe_nodes(setup.orders, dt_min=B * h, horizon=(N + 1) * h, tol=setup.soe_tol)
        rates = self.nodes.rates
        K = rates.size
        self.K = K
        z = rates * h
        with np.errstate(divide="ignore", invalid="ignore"):
            phi = np.where(z > 0.0, -np.expm1(-z) / np.where(z > 0.0, z, 1.0), 1.0)
        self.q = np.exp(-z)[:, None]
        self.qB = np.exp(-z * B)[:, None]
        # block fold: E[l, i] = q_l^{B−1−i}
        self.E = np.exp(-np.outer(z, B - 1 - np.arange(B)))
        self.runs = setup.runs
        self.single = len(setup.orders) == 1
        self.kernels = [kernel_on(self.nodes, a) for a in setup.orders]
        self.orders = setup.orders
        self._sblock = -1
        self.starts: list[np.ndarray] = []
        self.W = [
            self._weights(a, sk, phi, z, h)
            for a, sk in zip(setup.orders, self.kernels, strict=True)
        ]
        self._W0 = list(self.W[0])  # the phases' (2, K+2B+2) views, made once
        self.Z = np.zeros((K + 2 * B + 2, dim))
        self.H = self.Z[:K]
        self.R = self.Z[K : K + 2 * B]
        self.Z[K] = setup.f0  # f_0 in slot 0
        self.Z[K + 2 * B] = setup.y0
        self.Z[K + 2 * B + 1] = setup.f0
        self.fmax = np.abs(setup.f0)
        self.h, self.N = h, N
        self._col = K + 2 * B + 1

    def _weights(self, alpha, sk, phi, z, h) -> np.ndarray:
        """(2B, 2, K+2B+2): per phase p = m mod 2B, the weights of the rows of Z."""
        B, K = self.B, self.K
        ex = _kernels(alpha, h, 2 * B + 1)
        W = np.zeros((2 * B, 2, K + 2 * B + 2))
        for p in range(2 * B):
            r = p % B
            shift = np.exp(-z * (B + r))  # the newest mode source is at distance B + r + 1
            W[p, 0, :K] = sk.weights * h * phi * shift
            W[p, 1, :K] = sk.weights * h * phi * phi * shift
            first = (p - r - B) % (2 * B)  # slot of the window's first source (b−1)B
            for s in range(2 * B):
                d = r + B - (s - first) % (2 * B)  # slot s holds j = (b−1)B + offset
                if d >= 1:  # j < m; the others hold stale values of block b − 2
                    W[p, 0, K + s] = ex.pred[d]
                    W[p, 1, K + s] = ex.corr[d]
            W[p, :, K + 2 * B] = 1.0  # y0
        return W

    def start_block(self, m: int) -> list[np.ndarray]:
        """f_0's start weights, one array per order, for the ``START_BLOCK`` steps holding m."""
        b = m // START_BLOCK
        if b != self._sblock:
            self._sblock = b
            self.starts = [
                _start_weights(a, self.h, b * START_BLOCK, START_BLOCK) for a in self.orders
            ]
        return self.starts

    def lags(self, m: int) -> np.ndarray:
        p = m % (2 * self.B)
        r = m % START_BLOCK
        if m // START_BLOCK != self._sblock:
            self.start_block(m)
        if self.single:
            W = self._W0[p]
            W[1, self._col] = self.starts[0][r]
            return W.dot(self.Z)  # ndarray.dot: half the call overhead of @ for tiny systems
        L = np.empty((2, self.Z.shape[1]))
        for sl, g in self.runs:
            W = self.W[g][p]
            W[1, self._col] = self.starts[g][r]
            L[:, sl] = W.dot(self.Z[:, sl])
        return L

    def push(self, m: int, fy: np.ndarray) -> None:
        B = self.B
        s = m % (2 * B)
        self.R[s] = fy
        if m % B == B - 1:
            # block b ends: block b − 1 leaves the exact window for the modes
            old = self.R[B:] if s < B else self.R[:B]
            H = self.H
            np.multiply(H, self.qB, out=H)
            H += self.E @ old
            if s >= B:
                # every other fold: the whole ring holds the folded block and the current one
                np.maximum(self.fmax, np.abs(self.R).max(axis=0), out=self.fmax)

    def finish(self, stats: dict) -> None:
        np.maximum(self.fmax, np.abs(self.R).max(axis=0), out=self.fmax)
        T = (self.N + 1) * self.h
        kb = max(sk.bound for sk in self.kernels)
        lag_bound = 0.0
        for sl, g in self.runs:
            a = self.kernels[g].alpha
            fm = float(self.fmax[sl].max()) if np.all(np.isfinite(self.fmax[sl])) else math.inf
            lag_bound = max(lag_bound, self.kernels[g].bound * T**a / math.gamma(a + 1.0) * fm)
        stats.update(
            soe_modes=self.K,
            soe_local_steps=self.B,
            soe_tol=self.nodes.tol,
            soe_kernel_bound=kb,
            history_error_bound=lag_bound,
        )


def _memory(n_steps: int, dim: int, n_orders: int, soe_tol: float) -> int:
    h = 1.0  # the mode count depends on T/h only
    K = (
        soe_nodes(
            [0.5], dt_min=LOCAL * h, horizon=max(n_steps + 1, LOCAL + 1) * h, tol=soe_tol
        ).count
        + 1
    )
    # Z plus the lag and step temporaries; weights and start weights per order
    return 8 * (
        (K + 2 * LOCAL + 2 + 6) * dim
        + n_orders * (4 * LOCAL * (K + 2 * LOCAL + 2) + 2 * START_BLOCK)
    )


SOE = register_history(
    HistoryKind(
        name="soe",
        doc="short memory: sum-of-exponentials recurrences + exact local part, "
        "O(K) per state and step, certified error bound in stats",
        make=SoeHistory,
        compiled_loop=True,
        memory=_memory,
    )
)

#: Safety factor of the ``auto`` tolerance: the kernel's error stays 100x below the method's.
AUTO_SAFETY = 1e-2


def auto_soe_tol(method: str, h: float, orders: list[float]) -> float:
    r"""``soe_tol: auto``: ε = 10⁻² · h^p, p = ``METHODS[method].order(max(orders))``.

    The method's own error at step h is O(h^p) (``pece``: p = 1 + α, Diethelm-Ford-Freed;
    ``trapezoid`` alike), in the units of y's scale T^α/Γ(α+1)·max|f|; the short memory adds
    at most ε times that scale to each lag sum (module doc, ``history_error_bound``), so
    ε = 10⁻² h^p keeps it two orders below the method's error. The largest order gives the
    largest p, the smallest error, hence the tolerance that suits every component. Clipped to
    [SOE_TOL_MIN, SOE_TOL_MAX] = [1e-13, 1e-2].
    """
    p = float(METHODS[method].order(max(float(a) for a in orders)))
    return min(SOE_TOL_MAX, max(SOE_TOL_MIN, AUTO_SAFETY * float(h) ** p))


_RULES.register("auto", auto_soe_tol, doc=SOE_TOL_RULES["auto"])
