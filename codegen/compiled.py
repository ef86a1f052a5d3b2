"""The compiled controller of one follower, loaded with ctypes (software in the loop).

:func:`compile_controller` generates (:mod:`codegen.generate`), compiles (:mod:`codegen.build`)
and loads follower ``i``'s controller; the result is called exactly like the symbolic
``follower_controller(scenario, i)``::

    ctrl = compile_controller(scenario, i)
    out = ctrl(**model.controller_args(t, y, i))     # dict of 1-D arrays: u, d_obs, ...

and has a fast path for loops that keep their data flat::

    x_in = np.zeros(ctrl.n_in_total); x_out = np.zeros(ctrl.n_out_total)
    ctrl.call_into(x_in, x_out)                      # inputs in CONTROLLER_INPUTS order
    run = ctrl.bind(x_in, x_out); run()              # the same without the two copies

The flat layouts are ``ctrl.input_slices`` / ``ctrl.output_slices`` (name -> slice of the flat
vector); :mod:`fodesign.simulation.flat` uses them to run all followers on stacked buffers.

Memory: one contiguous input buffer, one output buffer and the work vectors ``iw``, ``w`` (sizes
from the library's ``<name>_work``) are allocated once; the ``arg``/``res`` pointer arrays have
``sz_arg``/``sz_res`` slots (not ``n_in``/``n_out``: CasADi may use the extra ones) and point
into those buffers. ``casadi_int`` is ``long long``. An instance is not thread-safe (its buffers
are shared by calls); make one per thread.
"""

from __future__ import annotations

import ctypes
import json
import os
import threading
from collections.abc import Callable
from pathlib import Path

import numpy as np

from codegen.build import STRICT_CFLAGS, build_key, compile_library, find_compiler
from codegen.errors import CodegenError
from codegen.generate import GeneratedController, generate_controller
from fodesign.atomic import write_json
from fodesign.compiler import verified_library
from fodesign.scenario.model import Scenario
from fodesign.symbolic import CONTROLLER_INPUTS, CONTROLLER_OUTPUTS

_DOUBLE_P = ctypes.POINTER(ctypes.c_double)
_LL = ctypes.c_longlong
_LOCK = threading.Lock()
_KEYS: dict[tuple[str, ...], str] = {}


def _dense_nnz(sp) -> int:
    """Non-zeros of a CasADi compact sparsity ``[nrow, ncol, colind..., row...]``.

    The dense form is abbreviated ``[nrow, ncol, 1]`` (a real ``colind[0]`` is always 0).
    """
    nrow, ncol = int(sp[0]), int(sp[1])
    if int(sp[2]) == 1:
        return nrow * ncol
    return int(sp[2 + ncol])


class CompiledController:
    """A generated controller library loaded in this process.

    Call with the keyword names of :data:`~fodesign.symbolic.CONTROLLER_INPUTS` (missing ones
    are 0, as for a CasADi Function); returns a dict of the
    :data:`~fodesign.symbolic.CONTROLLER_OUTPUTS` as new 1-D float arrays.
    """

    def __init__(self, library: str | os.PathLike, generated: GeneratedController) -> None:
        self.library = Path(library)
        self.generated = generated
        self.prefix = generated.prefix
        self.name = generated.function_name
        self._lib = ctypes.CDLL(str(self.library))
        lib, name = self._lib, self.name
        sizes = generated.sizes

        for suffix, expected in (("int_size", 8), ("real_size", 8)):
            fn = getattr(lib, f"{self.prefix}cg_casadi_{suffix}")
            fn.restype, fn.argtypes = ctypes.c_int, []
            if fn() != expected:
                raise CodegenError(name, f"expected casadi {suffix} {expected}, got {fn()}")
        n_in, n_out = self._ll_fn("n_in")(), self._ll_fn("n_out")()
        if (n_in, n_out) != (len(sizes.input_sizes), len(sizes.output_sizes)):
            raise CodegenError(
                name,
                f"expected {len(sizes.input_sizes)} inputs and "
                f"{len(sizes.output_sizes)} outputs, got {n_in} and {n_out}",
            )
        for kind, expected_sizes in (("in", sizes.input_sizes), ("out", sizes.output_sizes)):
            sp_fn = getattr(lib, f"{name}_sparsity_{kind}")
            sp_fn.restype, sp_fn.argtypes = ctypes.POINTER(_LL), [_LL]
            got = tuple(_dense_nnz(sp_fn(k)) for k in range(len(expected_sizes)))
            if got != tuple(expected_sizes):
                raise CodegenError(name, f"expected {kind}put sizes {expected_sizes}, got {got}")

        work = getattr(lib, f"{name}_work")
        work.restype = ctypes.c_int
        work.argtypes = [ctypes.POINTER(_LL)] * 4
        sz = [_LL() for _ in range(4)]
        if work(*(ctypes.byref(v) for v in sz)) != 0:
            raise CodegenError(f"{name}_work", "expected status 0, got an error")
        self.sz_arg, self.sz_res, self.sz_iw, self.sz_w = (int(v.value) for v in sz)

        self.input_names = tuple(CONTROLLER_INPUTS)
        self.output_names = tuple(CONTROLLER_OUTPUTS)
        self.input_sizes = tuple(sizes.input_sizes)
        self.output_sizes = tuple(sizes.output_sizes)
        self.input_slices = flat_slices(self.input_names, self.input_sizes)
        self.output_slices = flat_slices(self.output_names, self.output_sizes)
        self._in_slices = tuple(self.input_slices.values())
        self._out_slices = tuple(self.output_slices.values())
        self.n_in_total = sum(self.input_sizes)
        self.n_out_total = sum(self.output_sizes)

        # one contiguous buffer each for inputs and outputs, allocated once
        self._in = np.zeros(self.n_in_total)
        self._out = np.zeros(self.n_out_total)
        self._arg = self._pointers(self._in, self.input_names, self.input_slices, self.sz_arg)
        self._res = self._pointers(self._out, self.output_names, self.output_slices, self.sz_res)
        self._iw = (_LL * max(self.sz_iw, 1))()
        self._w = (ctypes.c_double * max(self.sz_w, 1))()

        incref = getattr(lib, f"{name}_incref")
        incref.restype, incref.argtypes = None, []
        incref()
        checkout = getattr(lib, f"{name}_checkout")
        checkout.restype, checkout.argtypes = ctypes.c_int, []
        self._mem = checkout()
        self._fn = getattr(lib, name)
        self._fn.restype = ctypes.c_int
        self._fn.argtypes = None  # the prebuilt ctypes objects below need no conversion
        self._cargs = (self._arg, self._res, self._iw, self._w, ctypes.c_int(self._mem))
        self._closed = False

    @staticmethod
    def _pointers(buf: np.ndarray, names, slices, slots: int):
        """``arg``/``res`` pointer array into ``buf``, one pointer per named block."""
        arr = (_DOUBLE_P * max(slots, 1))()
        base = buf.ctypes.data
        for k, nm in enumerate(names):
            sl = slices[nm]
            # zero-length blocks get NULL (CasADi reads a NULL input as zeros)
            arr[k] = ctypes.cast(base + 8 * sl.start, _DOUBLE_P) if sl.stop > sl.start else None
        return arr

    def _ll_fn(self, suffix: str):
        fn = getattr(self._lib, f"{self.name}_{suffix}")
        fn.restype, fn.argtypes = _LL, []
        return fn

    # ------------------------------------------------------------------ calls
    @property
    def input_buffer(self) -> np.ndarray:
        """The library's input buffer (write here, then :meth:`evaluate`)."""
        return self._in

    @property
    def output_buffer(self) -> np.ndarray:
        """The library's output buffer (overwritten by every call)."""
        return self._out

    def evaluate(self) -> None:
        """Evaluate on :attr:`input_buffer` into :attr:`output_buffer` (no copies)."""
        if self._fn(*self._cargs):
            raise CodegenError(self.name, "expected status 0 from the generated code")

    def call_into(self, inputs: np.ndarray, outputs: np.ndarray) -> None:
        """Fast path: ``inputs`` (``n_in_total`` floats, inputs concatenated in
        :data:`CONTROLLER_INPUTS` order) -> ``outputs`` (``n_out_total``, preallocated)."""
        np.copyto(self._in, inputs)
        if self._fn(*self._cargs):
            raise CodegenError(self.name, "expected status 0 from the generated code")
        np.copyto(outputs, self._out)

    def bind(self, inputs: np.ndarray, outputs: np.ndarray) -> Callable[[], None]:
        """Zero-copy evaluation on caller-owned flat buffers.

        Returns ``run()``, which evaluates on ``inputs`` (laid out as :attr:`input_slices`) into
        ``outputs`` (:attr:`output_slices`) in place, e.g. views into one buffer stacked over all
        followers. ``run`` keeps both arrays alive; it shares this instance's work vectors.
        """
        for label, arr, size in (("inputs", inputs, self.n_in_total),
                                 ("outputs", outputs, self.n_out_total)):  # fmt: skip
            if not (
                isinstance(arr, np.ndarray)
                and arr.dtype == np.float64
                and arr.shape == (size,)
                and arr.flags.c_contiguous
                and arr.flags.writeable
            ):
                raise ValueError(
                    f"{label}: expected a writeable contiguous float64 array of shape ({size},), "
                    f"got {type(arr).__name__} {getattr(arr, 'dtype', '')} "
                    f"{getattr(arr, 'shape', '')}"
                )
        arg = self._pointers(inputs, self.input_names, self.input_slices, self.sz_arg)
        res = self._pointers(outputs, self.output_names, self.output_slices, self.sz_res)
        fn, name = self._fn, self.name
        cargs = (arg, res, self._iw, self._w, ctypes.c_int(self._mem))

        def run() -> None:
            if fn(*cargs):
                raise CodegenError(name, "expected status 0 from the generated code")

        run.buffers = (self, inputs, outputs)  # type: ignore[attr-defined]  (the pointers' owners)
        return run

    def __call__(
        self,
        *,
        s=None,
        obs=None,
        beta=None,
        mu=None,
        n_hat=None,
        m_hat=None,
        xi_lower=None,
        xi_upper=None,
        obs_neighbors=None,
        leaders=None,
        t=None,
    ) -> dict[str, np.ndarray]:
        """Evaluate with the symbolic controller's named inputs; returns its named outputs."""
        values = (s, obs, beta, mu, n_hat, m_hat, xi_lower, xi_upper, obs_neighbors, leaders, t)
        try:
            # the simulator's case: 1-D arrays of the right lengths, one concatenation
            if tuple(map(len, values)) != self.input_sizes:
                raise ValueError
            np.concatenate(values, out=self._in)
        except (TypeError, ValueError):
            self._fill(values)
        self.evaluate()
        out = self._out.copy()  # one copy; the returned arrays are views of it
        return {name: out[sl] for name, sl in zip(self.output_names, self._out_slices, strict=True)}

    def _fill(self, values) -> None:
        """Checked, converting copy of the named inputs into the input buffer (None -> 0)."""
        buf = self._in
        for name, value, sl, size in zip(
            self.input_names, values, self._in_slices, self.input_sizes, strict=True
        ):
            if value is None:
                buf[sl] = 0.0
                continue
            arr = np.asarray(value, dtype=float).ravel()
            if arr.size != size:
                raise ValueError(f"{name}: expected {size} values, got {arr.size}")
            buf[sl] = arr

    def pack(self, **inputs) -> np.ndarray:
        """Flat input vector (for :meth:`call_into`) from named inputs; missing ones are 0."""
        return pack_named(self.input_slices, self.n_in_total, inputs, "pack")

    def unpack(self, flat: np.ndarray) -> dict[str, np.ndarray]:
        """Named outputs (copies) from a flat output vector."""
        flat = np.asarray(flat, dtype=float)
        if flat.shape != (self.n_out_total,):
            raise ValueError(f"flat: expected shape ({self.n_out_total},), got {flat.shape}")
        return {name: flat[sl].copy() for name, sl in self.output_slices.items()}

    def close(self) -> None:
        """Release the CasADi memory slot (the library stays mapped; others may share it)."""
        if not self._closed:
            self._closed = True
            release = getattr(self._lib, f"{self.name}_release")
            release.restype, release.argtypes = None, [ctypes.c_int]
            release(self._mem)
            decref = getattr(self._lib, f"{self.name}_decref")
            decref.restype, decref.argtypes = None, []
            decref()

    def __del__(self) -> None:  # pragma: no cover - interpreter shutdown order varies
        try:
            self.close()
        except Exception:
            pass

    def __repr__(self) -> str:
        return f"CompiledController({self.name!r}, library={str(self.library)!r})"


def flat_slices(names, sizes) -> dict[str, slice]:
    """``{name: slice}`` of consecutive blocks of ``sizes`` in one flat vector."""
    out, off = {}, 0
    for name, size in zip(names, sizes, strict=True):
        out[name] = slice(off, off + size)
        off += size
    return out


def pack_named(slices: dict[str, slice], total: int, inputs: dict, what: str) -> np.ndarray:
    """The flat vector of ``total`` entries with each named input at its slice (missing ones
    0); an unknown name is a TypeError, a wrong size a ValueError naming the input."""
    unknown = set(inputs) - set(slices)
    if unknown:
        raise TypeError(f"{what}: expected names in {list(slices)}, got {sorted(unknown)}")
    flat = np.zeros(total)
    for name, value in inputs.items():
        sl = slices[name]
        arr = np.asarray(value, dtype=float).ravel()
        if arr.size != sl.stop - sl.start:
            raise ValueError(f"{name}: expected {sl.stop - sl.start} values, got {arr.size}")
        flat[sl] = arr
    return flat


def _build_key(cmd: list[str]) -> str:
    key = tuple(cmd)
    if key not in _KEYS:
        _KEYS[key] = build_key(cmd, STRICT_CFLAGS)
    return _KEYS[key]


def library_for(generated: GeneratedController, *, cc: str | None = None) -> Path:
    """Compile ``generated`` (once per compiler and flags) and return the library path."""
    cmd = find_compiler(cc)
    key = _build_key(cmd)
    lib = generated.directory / f"lib{generated.function_name}-{key}.so"
    stamp = lib.with_suffix(".json")
    want = {"function_hash": generated.function_hash, "build_key": key}
    with _LOCK:
        ok = False
        if lib.is_file() and stamp.is_file():
            try:
                ok = json.loads(stamp.read_text(encoding="utf-8")) == want
            except ValueError:
                ok = False
            # the library's bytes as built: a replaced .so (foreign ELF, empty) is rebuilt
            ok = ok and verified_library(lib)
        if not ok or not generated.reused:
            compile_library([generated.source], lib, cc=cc, include_dirs=[generated.directory])
            write_json(stamp, want)
    return lib


def compile_controller(
    scenario: Scenario,
    i: int,
    *,
    cache_dir: str | os.PathLike | None = None,
    cc: str | None = None,
) -> CompiledController:
    """Generate, compile (both cached by hash) and load follower ``i``'s controller.

    Parameters
    ----------
    scenario : Scenario
    i : int
        0-based follower index.
    cache_dir : path, optional
        Cache root (default ``$FODESIGN_CACHE_DIR``, else the platform's user cache directory,
        see :func:`codegen.generate.cache_root`).
    cc : str, optional
        C compiler command (default ``$CC`` or ``cc``).

    Returns
    -------
    CompiledController
        Same named inputs and outputs as ``follower_controller(scenario, i)`` (eqs. (6)-(7),
        (9), (15)-(17)).
    """
    gen = generate_controller(scenario, i, cache_dir=cache_dir)
    return CompiledController(library_for(gen, cc=cc), gen)


def compile_controllers(
    scenario: Scenario,
    *,
    cache_dir: str | os.PathLike | None = None,
    cc: str | None = None,
) -> list[CompiledController]:
    """:func:`compile_controller` for every follower, in order.

    The list is what the composition roots (CLI, report) pass to
    ``fodesign.simulate(scenario, controller=...)``: the simulator takes controllers as objects
    and never imports codegen.

    Raises
    ------
    fodesign.errors.OutputPathError
        The cache directory cannot be written (names ``FODESIGN_CACHE_DIR``).
    codegen.errors.CompilerNotFoundError, codegen.errors.CompileError
        No C compiler, or it rejected the generated source.
    """
    return [
        compile_controller(scenario, i, cache_dir=cache_dir, cc=cc)
        for i in range(scenario.n_followers)
    ]
