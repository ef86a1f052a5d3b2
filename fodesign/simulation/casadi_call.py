"""Numeric calls of CasADi Functions: buffered single calls, mapped rows, solver companions.

Everything the simulator evaluates per step goes through :class:`Buffered` (``Function.buffer``:
~14 us per call instead of ~80 us for ``fn(*args)`` with numpy arguments); saved trajectories
are evaluated row-wise through :func:`map_rows`.
"""

from __future__ import annotations

from collections import OrderedDict
from collections.abc import Callable, Sequence
from typing import Any

import casadi as ca
import numpy as np

from fodesign.symbolic.controller import CONTROLLER_INPUTS

#: Rows per mapped call when a Function is evaluated over saved trajectories (bounded maps:
#: building a T-wide map and converting T-wide DMs cost more than the evaluation itself).
MAP_CHUNK = 4096


class Buffered:
    """Numeric evaluation of a CasADi Function through ``Function.buffer()``.

    Outputs are densified, so structural zeros come back as zeros. The returned arrays are
    reused by the next call: copy what must survive it.
    """

    def __init__(self, fn: ca.Function) -> None:
        ins = fn.mx_in()
        outs = fn.call(ins)
        if any(not fn.sparsity_out(k).is_dense() for k in range(fn.n_out())):
            fn = ca.Function(
                f"{fn.name()}_dense", ins, [ca.densify(o) for o in outs],
                fn.name_in(), fn.name_out(),
            )  # fmt: skip
        self.fn = fn
        self.args = [np.zeros(fn.nnz_in(k)) for k in range(fn.n_in())]
        self.res = [np.zeros(fn.nnz_out(k)) for k in range(fn.n_out())]
        self._buf, self._trig = fn.buffer()  # the buffer must outlive every trigger call
        for k, a in enumerate(self.args):
            self._buf.set_arg(k, memoryview(a))
        for k, r in enumerate(self.res):
            self._buf.set_res(k, memoryview(r))
        #: evaluate with the current ``args`` into ``res`` (no copies; keep this object alive)
        self.trigger = self._trig

    def __call__(self, *args) -> list[np.ndarray]:
        for dst, a in zip(self.args, args, strict=True):
            if type(a) is float and dst.size == 1:
                dst[0] = a  # a quarter of the cost of dst[:] = a for a Python float (t)
            else:
                dst[:] = a
        self._trig()
        return self.res


#: Mapped Functions kept per process: a campaign's cases share their formulation's Functions,
#: and building a map costs more than evaluating it over a short run.
_MAPS: OrderedDict[tuple, tuple[ca.Function, Buffered]] = OrderedDict()
_MAPS_SIZE = 32


def mapped(fn: ca.Function, n: int, fixed: tuple[int, ...] = ()) -> Buffered:
    """``fn`` mapped over ``n`` columns (inputs ``fixed`` given once, not repeated), buffered
    and kept per process for the same Function object."""
    key = (id(fn), n, fixed)
    hit = _MAPS.get(key)
    if hit is not None and hit[0] is fn:
        _MAPS.move_to_end(key)
        return hit[1]
    call = Buffered(fn.map("rows", "serial", n, list(fixed), []) if fixed else fn.map(n))
    _MAPS[key] = (fn, call)
    while len(_MAPS) > _MAPS_SIZE:
        _MAPS.popitem(last=False)
    return call


def map_rows(fn: ca.Function, rows: Sequence[np.ndarray], out: int = 0,
             fixed: Sequence[np.ndarray] = ()) -> np.ndarray:  # fmt: skip
    """Output ``out`` of ``fn`` at each row of its inputs ``rows[k]`` (T, nnz_k): (T, size);
    ``fixed`` are its last inputs, the same for every row (e.g. the parameters ``p``)."""
    T = len(rows[0])
    chunk = max(1, min(T, MAP_CHUNK))
    n_rows = len(rows)
    call = mapped(fn, chunk, tuple(range(n_rows, n_rows + len(fixed))))
    fixed = [np.ascontiguousarray(f, dtype=float).ravel() for f in fixed]
    res = np.empty((T, call.res[out].size // chunk))
    for a in range(0, T, chunk):
        b = min(T, a + chunk)
        # column-major (nnz, chunk) map inputs are the rows, C-ordered; the last chunk is
        # padded with its last row (those columns are discarded)
        args = [
            np.concatenate([r[a:b], np.repeat(r[b - 1 : b], chunk - (b - a), axis=0)])
            if b - a < chunk
            else r[a:b]
            for r in rows
        ]
        res[a:b] = call(*[np.ascontiguousarray(x).ravel() for x in args], *fixed)[out].reshape(
            chunk, -1
        )[: b - a]
    return res


def time_function(fn: ca.Function, has: np.ndarray) -> Callable | None:
    """``t -> d(t)`` or ``tau(t)`` (per component), cached on ``t``, with ``.grid(ts)``: the values
    at many times in one mapped call (the solver samples the whole grid before its loop)."""
    if not np.any(has):
        return None
    call = Buffered(fn)
    cache = {"t": None, "v": None}

    def value(t: float) -> np.ndarray:
        if cache["t"] != t:
            cache["v"] = call(t)[0].copy()
            cache["t"] = t
        return cache["v"]

    def grid(ts: np.ndarray) -> np.ndarray:
        # column-major (dim, n) output = row-major (n, dim)
        n = len(ts)
        return mapped(fn, n)(ts)[0].reshape(n, -1).copy()

    value.grid = grid  # type: ignore[attr-defined]  (fodesign.fde.solve looks for it)
    # a function of t alone: the solver may reuse its samples on the same grid (fde.delay_samples)
    value.cache_token = (fn, has.tobytes())  # type: ignore[attr-defined]
    return value


def vector_function(fn: ca.Function) -> Callable:
    """``y -> fn(y)`` as a fresh numpy array."""
    call = Buffered(fn)
    arg, trigger, out = call.args[0], call.trigger, call.res[0]

    def value(y: np.ndarray) -> np.ndarray:
        arg[:] = y
        trigger()
        return out.copy()

    value.buffered = call  # type: ignore[attr-defined]  (the buffers must outlive the trigger)
    value.casadi_function = fn  # type: ignore[attr-defined]  (the solver's compiled loop)
    return value


def jacobian(jfun: ca.Function, dim: int) -> Callable:
    """``(t, y, yd, z) -> (dim, dim)`` dense Jacobian of a ``jac_y`` Function."""
    # buffered: ~0.1 ms per dense 206x206 Jacobian instead of ~2-3 ms through .full()
    call = Buffered(jfun)
    zero = np.zeros(dim)

    def jac(t, y, yd=None, z=None):
        res = call(t, y, y if yd is None else yd, zero if z is None else z)[0]
        return res.reshape((dim, dim), order="F").copy()  # CasADi is column-major

    return jac


class _CasadiController:
    """A CasADi controller Function called with named keyword inputs, returning named outputs."""

    def __init__(self, fn: ca.Function) -> None:
        missing = [k for k in CONTROLLER_INPUTS if k not in fn.name_in()]
        if missing:
            raise ValueError(f"fn: expected inputs {list(CONTROLLER_INPUTS)}, missing {missing}")
        self._order = [fn.name_in().index(k) for k in CONTROLLER_INPUTS]
        self._call = Buffered(fn)
        self._names = list(self._call.fn.name_out())

    def __call__(self, **inputs: np.ndarray) -> dict[str, np.ndarray]:
        args: list[Any] = [None] * len(self._order)
        for name, pos in zip(CONTROLLER_INPUTS, self._order, strict=True):
            args[pos] = inputs[name]
        res = self._call(*args)
        return dict(zip(self._names, res, strict=True))


def casadi_controller(fn: ca.Function) -> Callable[..., dict[str, np.ndarray]]:
    """Wrap a per-follower CasADi controller as a callable of the simulator's interface.

    Parameters
    ----------
    fn : casadi.Function
        With the named inputs :data:`~fodesign.symbolic.CONTROLLER_INPUTS` and outputs
        :data:`~fodesign.symbolic.CONTROLLER_OUTPUTS`, e.g.
        ``follower_controller(scenario, i)`` (observer (6), law (9), adaptive laws (15)).

    Returns
    -------
    callable
        ``ctrl(**inputs) -> {name: array}``, evaluated through ``Function.buffer()``; the
        returned arrays are overwritten by the next call.
    """
    if not isinstance(fn, ca.Function):
        raise TypeError(f"fn: expected a casadi.Function, got {type(fn).__name__}")
    return _CasadiController(fn)
