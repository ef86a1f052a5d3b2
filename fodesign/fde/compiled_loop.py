"""The time loop in C (``engine="c"``): P(EC)^k E with the ``soe`` history, block by block.

The C driver (``c/loop.c``, built by :mod:`.compiled_build`) runs the steps of one block; this
module prepares each block what the Python loop computes per block too -- the cubic stencils
of y(t − d) and of the running integral (:func:`~fodesign.fde.delay_samples.stencils`), f_0's start
weights -- hands it every array of the run (the :class:`~.soe_history.SoeHistory` state, the
delay ring buffers of :class:`~.delays.Aux`, the output), calls progress between blocks, and
turns the driver's status into a :class:`~.base.BlowUp`.  A delay or window that fails at
some time raises when the loop reaches that time, as in the Python loop.

The results are those of the Python loop to rounding: the element-wise operations are the
same in the same order; the lag sums and the mode fold add in another order than BLAS
(tests/fde/test_compiled.py bounds the difference).
"""

from __future__ import annotations

import ctypes
import re
from collections import OrderedDict
from pathlib import Path
from typing import Any

import numpy as np

from .base import BlowUp
from .delay_samples import Samples, stencils
from .exceptions import FdeInputError
from .soe_history import START_BLOCK

_LL, _D, _P = ctypes.c_longlong, ctypes.c_double, ctypes.c_void_p
BLOCK = 256  # steps per call without delays (with them: the stencil block of Aux, as small)


def _statuses(header: Path) -> dict[str, int]:
    """The ``FDE_STATUS_*`` codes of ``c/loop.h``: one table for C and Python."""
    text = header.read_text(encoding="utf-8")
    return {m[1]: int(m[2]) for m in re.finditer(r"^#define FDE_STATUS_(\w+) (\d+)", text, re.M)}


#: ``{name: code}`` of the driver's statuses (``OK``, ``NONFINITE``, ``BOUND``, ``F_FAILED``,
#: ``G_FAILED``, ``NO_MEMORY``), read from c/loop.h.
STATUS = _statuses(Path(__file__).with_name("c") / "loop.h")
_NAMES = {v: k for k, v in STATUS.items()}


class _Data(ctypes.Structure):
    """Mirror of ``fde_data`` in c/loop.h (same fields, same order; :func:`check_abi` compares
    its size with the library's ``fde_data_size()``)."""

    _fields_ = [
        *((n, _LL) for n in ("dim", "K", "B", "KZ", "n_runs", "correctors")),
        ("runs", _P), ("W", _P), ("st", _P), ("st_stride", _LL), ("Z", _P), ("qB", _P),
        ("E", _P), ("a0", _P), ("h", _D), ("bound", _D),
        ("nd", _LL), ("nr", _LL), ("dsel", _P), ("Yr", _P), ("dfi", _P), ("dw", _P),
        ("dearly", _P), ("dzero", _P), ("y0d", _P),
        ("nw", _LL), ("wsel", _P), ("Gc", _P), ("gv", _P), ("wfi", _P), ("ww", _P),
        ("wearly", _P), ("wzero", _P), ("ws", _P), ("g0w", _P),
        ("Yout", _P), ("every", _LL), ("n_steps", _LL), ("out_rows", _LL), ("last", _P),
        ("fmax", _P), ("work", _P), ("Yobs", _P),
        ("fail_m", _LL), ("fail_j", _LL), ("f_evals", _LL), ("g_evals", _LL), ("fail_v", _D),
        ("params", _P), ("n_emit", _LL), ("Eout", _P),
    ]  # fmt: skip


def _ptr(a: np.ndarray, keep: list) -> int:
    """Address of ``a``; ``keep`` holds it alive for the run.  Arrays the driver writes
    (Z, rings, output) are the run's own, contiguous by construction: a copy would lose the
    writes, so non-contiguous input is an internal error, not a silent copy."""
    if not a.flags.c_contiguous:
        raise AssertionError("compiled loop: expected a C-contiguous array")
    keep.append(a)
    return a.ctypes.data


def _as_vector(smp: Samples, k: int) -> Samples:
    """A scalar d(t) or τ(t) as the same value for each of the ``k`` columns (the stencil
    formulas are those of the scalar path, so the values agree; d = 0 reads y itself)."""
    if not smp.scalar:
        return smp
    vals = smp.values

    def source(a: int, b: int) -> np.ndarray:
        return np.repeat(vals[a:b, None], k, axis=1)

    return Samples(False, None, np.arange(k), smp.applied, smp.n_ok, smp.error, smp.vmax, source)


#: Stencil blocks kept per process, keyed by the (cached, shared) Samples they come from: the
#: cases of a campaign share d(t), τ(t) and the grid, hence every block. Off (0 bytes) by
#: default, since the blocks of a run grow with its steps and soe's memory must not; a
#: campaign worker turns it on (:func:`fodesign.sweep.worker.run_case`).
_STENCILS: OrderedDict = OrderedDict()
STENCIL_CACHE_BYTES = 0
_stencil_bytes = [0]


def _cached_stencils(orig: Samples, smp: Samples, a: int, b: int, h: float, k: int, name: str,
                     ring: int):  # fmt: skip
    if STENCIL_CACHE_BYTES <= 0:
        return stencils(smp, a, b, h, k, np.arange(k), name, ring=ring)
    key = (id(orig), a, b, h, k, name, ring)
    hit = _STENCILS.get(key)
    if hit is not None and hit[0] is orig:
        _STENCILS.move_to_end(key)
        return hit[1]
    tb = stencils(smp, a, b, h, k, np.arange(k), name, ring=ring)
    size = sum(getattr(tb, f).nbytes for f in ("fi", "w", "s", "early", "zero"))
    _STENCILS[key] = (orig, tb, size)  # orig held: its id is not reused while cached
    _stencil_bytes[0] += size
    while _stencil_bytes[0] > STENCIL_CACHE_BYTES and len(_STENCILS) > 1:
        _stencil_bytes[0] -= _STENCILS.popitem(last=False)[1][2]
    return tb


class _Tables:
    """The stencils of one kind (delay or window) for the block holding a step."""

    def __init__(self, smp: Samples, k: int, name: str, aux) -> None:
        self.orig = smp
        self.smp = _as_vector(smp, k)
        self.k, self.name, self.aux = k, name, aux
        self.tb = None
        # Aux's block (the lazy samples' chunk): bounds the (rows, dim) temporaries; it
        # divides START_BLOCK, so a block never straddles two blocks of start weights
        self.block = aux.block
        assert START_BLOCK % self.block == 0

    def at(self, m: int):
        tb = self.tb
        if tb is None or not tb.start <= m < tb.stop:
            self.smp.check(m)  # a bad value (or a failed call) at this step raises here
            a = m - m % self.block
            tb = self.tb = _cached_stencils(
                self.orig,
                self.smp,
                a,
                min(a + self.block, self.smp.n_ok),
                self.aux.h,
                self.k,
                self.name,
                self.aux.nr,
            )
        return tb


def _static(d: _Data, hist, aux, out, N: int, h: float, bound: float, a0, correctors: int):
    """Fill the fields that stay the same for the whole run; returns the arrays to keep."""
    keep: list = []
    dim = hist.Z.shape[1]
    d.dim, d.K, d.B, d.KZ = dim, hist.K, hist.B, hist.Z.shape[0]
    runs = np.array([(sl.start, sl.stop, g) for sl, g in hist.runs], dtype=np.int64)
    d.n_runs, d.runs, d.correctors = len(runs), _ptr(runs, keep), correctors
    d.W = _ptr(np.ascontiguousarray(np.stack(hist.W)), keep)
    d.Z, d.qB, d.E = _ptr(hist.Z, keep), _ptr(hist.qB.ravel(), keep), _ptr(hist.E, keep)
    d.a0 = _ptr(np.broadcast_to(np.asarray(a0, dtype=float), (dim,)).copy(), keep)
    d.h, d.bound = h, bound
    d.Yout, d.every, d.n_steps = _ptr(out.Y, keep), out.every, N
    d.out_rows, d.last, d.fmax = out.Y.shape[0], _ptr(out.last, keep), _ptr(hist.fmax, keep)
    d.work = _ptr(np.zeros(8 * dim), keep)
    if aux is not None:
        d.nr = aux.nr
        if aux.ds is not None:
            d.nd = aux.Y.shape[1]
            d.dsel, d.Yr = _ptr(aux.ds.cols.astype(np.int64), keep), _ptr(aux.Y, keep)
            d.y0d = _ptr(np.ascontiguousarray(aux.y0d, dtype=float), keep)
        if aux.ws is not None:
            d.nw = aux.Gc.shape[1]
            d.wsel = _ptr(aux.ws.cols.astype(np.int64), keep)
            d.Gc, d.gv, d.g0w = _ptr(aux.Gc, keep), _ptr(aux.gv, keep), _ptr(aux.g0w, keep)
    return keep


def _set_block(d: _Data, tabs: dict, m0: int, keep: list) -> int:
    """Point the block fields at the stencil rows from m0 on; the block's last step + 1."""
    stop = 1 << 62
    for kind, tab in tabs.items():
        tb = tab.at(m0)
        o = m0 - tb.start
        stop = min(stop, tb.stop)
        fi, w = _ptr(tb.fi[o:], keep), _ptr(tb.w[o:], keep)
        early, zero = _ptr(tb.early[o:], keep), _ptr(tb.zero[o:], keep)
        if kind == "delay":
            d.dfi, d.dw, d.dearly, d.dzero = fi, w, early, zero
        else:
            d.wfi, d.ww, d.wearly, d.wzero = fi, w, early, zero
            d.ws = _ptr(np.ascontiguousarray(tb.s[o:]), keep)
    return stop


def check_abi(lib) -> None:
    """Refuse a library whose ``fde_data`` is not the size of :class:`_Data` (a driver and a
    mirror that drifted apart would read each other's fields as garbage)."""
    size = lib.fde_data_size
    size.restype, size.argtypes = _LL, []
    if int(size()) != ctypes.sizeof(_Data):
        raise AssertionError(f"compiled loop: expected sizeof(fde_data) == {ctypes.sizeof(_Data)} "
                             f"(the ctypes mirror), got {int(size())}: c/loop.h and "
                             "compiled_loop._Data differ")  # fmt: skip


def run(lib, hist, aux, out, N: int, h: float, bound: float, progress, stats: dict[str, Any],
        *, a0, correctors: int, params=None) -> BlowUp | None:  # fmt: skip
    """Steps 1..N in C (see the module doc); the Python loop's ``_run`` contract. ``params``:
    the values of f's parameter input ``p`` (none: an empty ``p``). With ``out.E`` (the
    library's f has a second output of ``out.E.shape[1]`` entries) the final evaluation of
    every stored step writes that output into the step's row of ``out.E``."""
    fn = lib.fde_run
    fn.restype, fn.argtypes = ctypes.c_int, [ctypes.POINTER(_Data), _LL, _LL]
    d = _Data()
    keep = _static(d, hist, aux, out, N, h, bound, a0, correctors)
    pv = np.ascontiguousarray(np.asarray(params if params is not None else (), dtype=float))
    d.params = _ptr(pv if pv.size else np.zeros(1), keep)
    if out.E is not None:
        d.n_emit, d.Eout = out.E.shape[1], _ptr(out.E, keep)
    tabs: dict[str, _Tables] = {}
    if aux is not None and aux.ds is not None:
        tabs["delay"] = _Tables(aux.ds, aux.Y.shape[1], "delay", aux)
    if aux is not None and aux.ws is not None:
        tabs["window"] = _Tables(aux.ws, aux.Gc.shape[1], "window", aux)
    applied = aux.ws.applied if aux is not None and aux.ws is not None else None
    observe = out.observe is not None
    obuf = np.empty((BLOCK, hist.Z.shape[1])) if observe and not out.full else None
    if observe:
        out.emit(0, out.Y[:1])  # row 0 is y0 in either layout
    pstep = max(1, N // 100) if progress is not None else N + 2
    next_p = pstep
    m0 = 1
    status = STATUS["OK"]
    try:
        while m0 <= N:
            block_keep: list = []
            m1 = min(N + 1, _set_block(d, tabs, m0, block_keep) if tabs else m0 + BLOCK)
            m1 = min(m1, m0 + BLOCK)  # the observe buffer's rows
            m1 = min(m1, (m0 // START_BLOCK + 1) * START_BLOCK)  # one block of start weights
            m1 = min(m1, next_p + 1)  # progress about every 1% of the steps, as in Python
            starts = hist.start_block(m0)
            r0 = m0 % START_BLOCK
            st = np.ascontiguousarray(np.stack([s[r0 : r0 + m1 - m0] for s in starts]))
            d.st, d.st_stride = _ptr(st, block_keep), m1 - m0
            if obuf is not None:
                d.Yobs = _ptr(obuf, block_keep)
            status = fn(ctypes.byref(d), m0, m1)
            done = int(d.fail_m) if status else m1  # steps m0 .. done − 1 were accepted
            if observe and done > m0:
                out.emit(m0, out.Y[m0:done] if out.full else obuf[: done - m0])  # type: ignore[index]
            if status:
                break
            m0 = m1
            if m0 - 1 >= next_p:
                progress((m0 - 1) / N)
                next_p += pstep
    finally:
        stats["f_evals"] += int(d.f_evals)
        stats["g_evals"] += int(d.g_evals)
        if applied is not None:
            done = int(d.fail_m) if status else m0
            per = correctors + 1
            n = per * int(applied[1:done].sum())
            if status and done < len(applied):
                n += correctors * int(applied[done])
            stats["window_policy_applied"] += n
    del keep
    name = _NAMES.get(status, str(status))
    if name in ("NONFINITE", "BOUND"):
        m, j = int(d.fail_m), int(d.fail_j)
        reason = "non-finite" if name == "NONFINITE" else "bound"
        return BlowUp(t=m * h, index=j, value=float(d.fail_v), reason=reason)
    if name == "NO_MEMORY":
        raise MemoryError("compiled loop: the CasADi work vectors could not be allocated")
    if name != "OK":
        what = {"F_FAILED": "f", "G_FAILED": "g"}.get(name, "engine")
        raise FdeInputError(
            what, f"expected the compiled {what} to evaluate, got status FDE_STATUS_{name} at "
            f"t={int(d.fail_m) * h}",
        )  # fmt: skip
    if progress is not None and N % pstep:
        progress(1.0)
    return None
