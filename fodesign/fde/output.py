"""What a run of :func:`fodesign.fde.solve` keeps of its trajectory (``save_every``), and the
stream of every step it hands to ``observe``."""

from __future__ import annotations

import time
from collections.abc import Callable

import numpy as np

#: Steps per ``observe`` call (the stream's buffer: OBSERVE_BLOCK rows).
OBSERVE_BLOCK = 256


class Output:
    """What the run keeps: every step (``full``), or every k-th and the last one.

    With ``full`` the array doubles as the delay buffer; else ``aux`` (if any) has ring
    buffers that need each accepted y too.  ``observe(t, Y)`` (optional) gets every accepted
    step in order, in blocks of at most ``OBSERVE_BLOCK`` rows starting with row 0, whatever
    is kept; ``observe_seconds`` is the time spent in it.
    """

    def __init__(self, N: int, y0: np.ndarray, every: int, h: float = 1.0,
                 observe: Callable | None = None) -> None:  # fmt: skip
        self.full = every == 1
        self.every = every
        self.N = N
        self.h = h
        self.aux = None
        n = N // every + 1 + (1 if N % every else 0)
        self.Y = np.empty((N + 1 if self.full else n, y0.size))
        self.Y[0] = y0
        self.last = y0.copy()  # the last accepted y (returned if a blow-up ends the run)
        self.observe = observe
        self.observe_seconds = 0.0
        self.obs_next = 0  # first grid row not yet observed
        self.obuf = None
        if observe is not None and not self.full:
            self.obuf = np.empty((OBSERVE_BLOCK, y0.size))
            self.obuf[0] = y0
        #: (rows of Y, k): what the compiled loop emits at the stored steps (:meth:`emitting`)
        self.E: np.ndarray | None = None

    def emitting(self, e0: np.ndarray) -> None:
        """Keep ``k`` emitted values per stored row, ``e0`` those of row 0."""
        self.E = np.empty((self.Y.shape[0], e0.size))
        self.E[0] = e0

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
        if self.obuf is not None:
            self.obuf[m - self.obs_next] = y

    def emit(self, first: int, rows: np.ndarray) -> None:
        """``observe`` the grid rows first .. first + len(rows) − 1 (timed)."""
        t0 = time.perf_counter()
        self.observe(self.h * np.arange(first, first + len(rows)), rows)  # type: ignore[misc]
        self.observe_seconds += time.perf_counter() - t0
        self.obs_next = first + len(rows)

    def flush(self, upto: int) -> None:
        """Observe the rows not yet observed up to grid row ``upto`` (the Python loop's buffer
        or, with ``full``, the kept rows themselves)."""
        a = self.obs_next
        if self.observe is None or upto < a:
            return
        rows = self.Y[a : upto + 1] if self.full else self.obuf[: upto + 1 - a]  # type: ignore[index]
        self.emit(a, rows)

    def emitted(self, n_good: int) -> np.ndarray | None:
        """The emitted rows of :meth:`result`'s rows, or None (nothing emitted, or a blow-up
        ended a thinned run: its last accepted step is not a stored one)."""
        if self.E is None:
            return None
        if self.full:
            return self.E if n_good == self.N + 1 else self.E[:n_good].copy()
        m_last = n_good - 1
        if m_last != self.N and m_last % self.every:
            return None
        n = m_last // self.every + 1 + (1 if m_last == self.N and self.N % self.every else 0)
        return self.E if n == self.E.shape[0] else self.E[:n].copy()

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
