"""What a run of :func:`fodesign.fde.solve` keeps of its trajectory (``save_every``)."""

from __future__ import annotations

import numpy as np


class Output:
    """What the run keeps: every step (``full``), or every k-th and the last one.

    With ``full`` the array doubles as the delay buffer; else ``aux`` (if any) has ring
    buffers that need each accepted y too.
    """

    def __init__(self, N: int, y0: np.ndarray, every: int) -> None:
        self.full = every == 1
        self.every = every
        self.N = N
        self.aux = None
        n = N // every + 1 + (1 if N % every else 0)
        self.Y = np.empty((N + 1 if self.full else n, y0.size))
        self.Y[0] = y0
        self.last = y0.copy()  # the last accepted y (returned if a blow-up ends the run)

    def store(self, m: int, y: np.ndarray) -> None:
        if self.full:
            self.Y[m] = y
            return
        if self.aux is not None:
            self.aux.put(m, y)
        if m % self.every == 0:
            self.Y[m // self.every] = y
        elif m == self.N:
            self.Y[-1] = y
        self.last[:] = y

    def result(self, n_good: int, h: float) -> tuple[np.ndarray, np.ndarray]:
        if self.full:
            y = self.Y if n_good == self.N + 1 else self.Y[:n_good].copy()
            return h * np.arange(n_good), y
        k, m_last = self.every, n_good - 1
        idx = np.arange(0, m_last + 1, k)
        rows = self.Y[: idx.size]
        if idx[-1] != m_last:  # the last step is always returned
            idx = np.append(idx, m_last)
            rows = np.vstack([rows, self.last])
        return h * idx, rows if rows.shape[0] == self.Y.shape[0] else rows.copy()
