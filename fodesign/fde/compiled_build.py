"""The compiled time loop's library: CasADi's C for f (and g) linked with ``c/loop.c``.

:func:`rhs_functions` recognises a right-hand side given as a CasADi Function (``f`` itself, or
a callable with a ``casadi_function`` attribute, as the simulator's loops carry) and wraps it
with the solver's fixed signature ``(t, y, y_delayed, z) -> dy`` (dense, length dim), so the C
loop calls every f the same way. :func:`load` generates the C sources (CasADi's
``CodeGenerator``), compiles them with the driver (:mod:`fodesign.compiler`) and loads the
library with ctypes -- once per formulation: the key hashes the Functions' serialization, the
driver's text, the flags, the compiler and casadi's version, and the library is kept under
``<cache>/fde/<key>/`` (:func:`fodesign.compiler.writable_cache`) and in this process.
"""

from __future__ import annotations

import contextlib
import ctypes
import functools
import hashlib
import os
import tempfile
import threading
from collections import OrderedDict
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from fodesign.compiler import (
    STRICT_CFLAGS,
    CodegenError,
    compile_library,
    compile_object,
    compiler_identity,
    find_compiler,
    silence_unused_parameters,
    verified_library,
    writable_cache,
)
from fodesign.errors import FodesignError

from .compiled_loop import STATUS, check_abi
from .exceptions import FdeInputError

#: The driver (one call runs a block of steps) and its ABI with :mod:`.compiled_loop`.
DRIVER = Path(__file__).with_name("c") / "loop.c"
HEADER = DRIVER.with_name("loop.h")
#: Bump when the emitted text changes for the same Functions.
#: 2: f takes the parameter vector p; 3: loop.h, strict flags, native code; 4: f's second
#: output emitted at the stored steps; 5: CasADi's C compiled as its own object
LOOP_VERSION = 5
#: The foundation's strict flags at -O3, and no FMA contraction, so the element-wise
#: operations round as numpy's do (vectorising across entries reorders no sum).
CFLAGS = (*(f for f in STRICT_CFLAGS if f != "-O2"), "-O3", "-ffp-contract=off")
#: Code for this machine's vector units (AVX2 and the like: the history's passes run ~1.5x
#: faster than at the baseline ISA), with the CPU in the cache key (:func:`cpu_identity`), so a
#: cache shared by other machines never loads code they cannot run. Dropped when the compiler
#: does not know the flag.
NATIVE_FLAGS = ("-march=native",)
#: The optimisation level of CasADi's generated C (its own object, beside the drivers'):
#: -O3. -O2 saves 0.6 s of compiler time per loop (2.55 -> 1.97 s), but its effect on the
#: run time was inside the machine's noise (type-1 held-out cases 1.48x slower in one run,
#: 0.81x and 0.90x in two others: `benchmarks/generated_opt.py --fair --controller type1`).
GENERATED_OPT = "-O3"

_LOCK = threading.Lock()
_LOADED: dict[str, ctypes.CDLL] = {}


@dataclass(frozen=True)
class RhsFunctions:
    """``f(t, y, yd, z, p) -> dy`` and ``g(y) -> (dim,)`` (None without a window) as CasADi
    Functions with dense vector inputs and outputs; ``params`` the values of ``p`` (the run's
    numbers: not part of the library, so other numbers reuse it)."""

    f: Any
    g: Any | None
    params: Any = None
    #: entries of f's second output ``e(t, y, p)`` (0: f has one output), which the loop
    #: writes at the stored steps (:attr:`fodesign.fde.Solution.emitted`)
    n_emit: int = 0


@dataclass(frozen=True)
class Loaded:
    """A loaded loop library, the parameters to run it with, its cache key and whether this
    call compiled it (``built``) rather than found it in this process or the cache."""

    lib: ctypes.CDLL
    params: Any
    key: str
    built: bool
    fns: RhsFunctions | None = None


#: Libraries this process compiled, and loads served by the cache (in process or on disk).
LOAD_STATS = {"compiled": 0, "cache_hits": 0}


def casadi_of(fn: Any) -> Any | None:
    """The CasADi Function behind ``fn`` (``fn`` itself or its ``casadi_function``), else None."""
    if fn is None:
        return None
    inner = getattr(fn, "casadi_function", fn)
    mod = type(inner).__module__ or ""
    if not mod.startswith("casadi") or type(inner).__name__ != "Function":
        return None
    return inner


def _vector_in(fn, k: int, n: int) -> bool:
    sp = fn.sparsity_in(k)
    return sp.is_dense() and sp.numel() == n and (sp.size1() == 1 or sp.size2() == 1)


#: Wrapped Functions per (f's and g's CasADi Function, dim, ...): a campaign's cases hand the
#: solver the same formulation's Functions with other numbers (the entries hold fc and gc, so
#: their ids are not reused while cached).
_WRAPPED: OrderedDict = OrderedDict()
_WRAPPED_SIZE = 16


def rhs_functions(f: Any, g: Any | None, dim: int, *, delayed: bool) -> RhsFunctions | str:
    """The wrapped Functions, or a one-line reason why ``f`` / ``g`` cannot be compiled
    (wrapped once per formulation and process; ``params`` are the call's)."""
    fc, gc = casadi_of(f), casadi_of(g)
    ask = (id(fc), id(gc), g is None, dim, delayed, int(getattr(f, "casadi_emit", 0) or 0),
           np.shape(getattr(f, "casadi_params", ())))  # fmt: skip
    with _LOCK:
        hit = _WRAPPED.get(ask)
        if hit is not None and hit[0] is fc and hit[1] is gc:
            _WRAPPED.move_to_end(ask)
            fns = hit[2]
            return RhsFunctions(fns.f, fns.g, _params(f, fns.f), fns.n_emit)
    fns = _wrap(f, g, fc, dim, delayed=delayed)
    if fc is not None and not isinstance(fns, str):
        with _LOCK:
            _WRAPPED[ask] = (fc, gc, fns)
            while len(_WRAPPED) > _WRAPPED_SIZE:
                _WRAPPED.popitem(last=False)
    return fns


def _params(f: Any, F: Any) -> np.ndarray:
    raw = getattr(f, "casadi_params", None) if F.numel_in(4) else None
    return np.ascontiguousarray(np.asarray(raw if raw is not None else (), dtype=float))


def _wrap(f: Any, g: Any | None, fc: Any, dim: int, *, delayed: bool) -> RhsFunctions | str:
    import casadi as ca

    if fc is None:
        return "f is not a CasADi Function (nor carries one as .casadi_function)"
    n_in = fc.n_in()
    if n_in not in (2, 4, 5) or (delayed and n_in < 4):
        want = "(t, y, y_delayed, z[, p])" if delayed else "(t, y) or (t, y, y_delayed, z[, p])"
        return f"f: expected a CasADi Function of {want}, got {n_in} inputs"
    params = np.zeros(0)
    if n_in == 5:
        raw = getattr(f, "casadi_params", None)
        params = np.ascontiguousarray(np.asarray(raw if raw is not None else (), dtype=float))
        if raw is None or params.ndim != 1 or params.size != fc.numel_in(4):
            return (f"f: expected .casadi_params with {fc.numel_in(4)} numbers for the input p "
                    "of its CasADi Function")  # fmt: skip
    sizes = [1, dim, dim, dim, params.size][:n_in]
    if not all(_vector_in(fc, k, n) for k, n in enumerate(sizes) if n):
        return f"f: expected dense inputs of sizes {sizes}"
    if fc.n_out() < 1 or fc.numel_out(0) != dim:
        return f"f: expected a first output of {dim} entries"
    n_emit = int(getattr(f, "casadi_emit", 0) or 0)
    if n_emit and (fc.n_out() < 2 or fc.numel_out(1) != n_emit):
        return f"f: expected a second output of {n_emit} entries (.casadi_emit)"
    t, y, yd, z = (ca.MX.sym(n, k) for n, k in (("t", 1), ("y", dim), ("yd", dim), ("z", dim)))
    p = ca.MX.sym("p", params.size)
    args = [t, y, yd, z, p][:n_in]
    args = [ca.reshape(a, fc.size1_in(k), fc.size2_in(k)) for k, a in enumerate(args)]
    res = fc.call(args)
    outs = [ca.densify(ca.reshape(res[0], dim, 1))]
    if n_emit:
        outs.append(ca.densify(ca.reshape(res[1], n_emit, 1)))
    F = ca.Function("fde_f", [t, y, yd, z, p], outs)
    G = None
    if g is not None:
        gc = casadi_of(g)
        if gc is None:
            return "g is not a CasADi Function (nor carries one as .casadi_function)"
        if gc.n_in() != 1 or not _vector_in(gc, 0, dim) or gc.numel_out(0) != dim:
            return f"g: expected a CasADi Function of y ({dim} entries) returning {dim}"
        yg = ca.MX.sym("y", dim)
        arg = ca.reshape(yg, gc.size1_in(0), gc.size2_in(0))
        G = ca.Function("fde_g", [yg], [ca.densify(ca.reshape(gc.call([arg])[0], dim, 1))])
    return RhsFunctions(F, G, params, n_emit)


@functools.lru_cache(maxsize=8)
def _identity(cmd: tuple[str, ...]) -> str:
    """``cc --version`` once per process and command (a subprocess: not once per solve)."""
    return compiler_identity(list(cmd))


@functools.lru_cache(maxsize=1)
def cpu_identity() -> str:
    """This machine's CPU as native code depends on it: the architecture and, where
    ``/proc/cpuinfo`` says, the model name and the instruction-set flags."""
    import platform

    text = ""
    try:
        with open("/proc/cpuinfo", encoding="utf-8", errors="replace") as fh:
            text = fh.read(1 << 16)
    except OSError:
        pass
    wanted = ("model name", "flags", "features", "cpu part", "isa")
    lines = {ln.split(":", 1)[0].strip().lower(): ln.split(":", 1)[1].strip()
             for ln in text.splitlines() if ":" in ln}  # fmt: skip
    return " | ".join([platform.machine(), *(f"{k}: {lines[k]}" for k in wanted if k in lines)])


@functools.lru_cache(maxsize=8)
def loop_cflags(cmd: tuple[str, ...]) -> tuple[str, ...]:
    """:data:`CFLAGS` plus :data:`NATIVE_FLAGS` if the compiler ``cmd`` accepts them."""
    import subprocess

    with tempfile.TemporaryDirectory() as tmp:
        src = Path(tmp) / "probe.c"
        src.write_text("int fde_probe(void) { return 0; }\n", encoding="utf-8")
        proc = subprocess.run([*cmd, *CFLAGS, *NATIVE_FLAGS, "-c", str(src), "-o",
                               str(Path(tmp) / "probe.o")], capture_output=True, text=True,
                              check=False)  # fmt: skip
    ok = proc.returncode == 0 and not proc.stderr.strip()
    return (*CFLAGS, *NATIVE_FLAGS) if ok else CFLAGS


def _flags_key(cmd: list[str]) -> str:
    flags = loop_cflags(tuple(cmd))
    native = f" cpu {cpu_identity()}" if NATIVE_FLAGS[0] in flags else ""
    return " ".join([*cmd, *flags]) + f" generated {GENERATED_OPT}" + native


def _generated_object(src: Path, cmd: list[str], cc: str | None) -> Path:
    """CasADi's C ``src`` as its own object at :data:`GENERATED_OPT` (the driver's other
    flags), or ``src`` itself when that is the driver's level (one compiler run, not two)."""
    if GENERATED_OPT == "-O3":
        return src
    flags = tuple(GENERATED_OPT if f == "-O3" else f for f in loop_cflags(tuple(cmd)))
    return compile_object(src, src.with_suffix(".o"), cc=cc, cflags=flags)


_KEYS: OrderedDict = OrderedDict()


def _key(fns: RhsFunctions, cmd: list[str]) -> str:
    """The cache key (once per wrapped Functions and compiler: serializing f costs ~5 ms)."""
    ask = (id(fns.f), id(fns.g), tuple(cmd))
    with _LOCK:
        hit = _KEYS.get(ask)
        if hit is not None and hit[0] is fns.f and hit[1] is fns.g:
            return hit[2]
    key = _compute_key(fns, cmd)
    with _LOCK:
        _KEYS[ask] = (fns.f, fns.g, key)
        while len(_KEYS) > _WRAPPED_SIZE:
            _KEYS.popitem(last=False)
    return key


def _compute_key(fns: RhsFunctions, cmd: list[str]) -> str:
    import casadi as ca

    h = hashlib.sha256()
    for part in (
        f"loop {LOOP_VERSION} casadi {ca.__version__}",
        _identity(tuple(cmd)),
        _flags_key(cmd),
        DRIVER.read_text(encoding="utf-8"),
        HEADER.read_text(encoding="utf-8"),
    ):
        h.update(part.encode())
    for fn in (fns.f, fns.g):
        h.update(b"-" if fn is None else fn.serialize().encode())
    return h.hexdigest()[:20]


def _generate(fns: RhsFunctions, directory: Path, key: str) -> tuple[Path, list[str]]:
    """CasADi's C for the Functions (renamed per key) and the driver's -D names."""
    import casadi as ca

    names = {"f": f"fde{key[:12]}_f", "g": f"fde{key[:12]}_g"}
    cg = ca.CodeGenerator(
        "rhs",
        {"casadi_real": "double", "casadi_int": "long long", "prefix": f"fde{key[:12]}_cg"},
    )
    defs = []
    for kind, fn in (("f", fns.f), ("g", fns.g)):
        if fn is None:
            continue
        name = names[kind]
        ins = fn.mx_in()
        cg.add(ca.Function(name, ins, fn.call(ins)))
        defs += [f"-DFDE_{kind.upper()}={name}", f"-DFDE_{kind.upper()}_WORK={name}_work"]
    cg.generate(str(directory) + os.sep)
    src = directory / "rhs.c"
    src.write_text(silence_unused_parameters(src.read_text(encoding="utf-8")), encoding="utf-8")
    return src, defs


def load(fns: RhsFunctions, *, cc: str | None = None) -> Loaded:
    """Compile (or reuse) and load the loop for these Functions.

    Concurrent processes may compile the same key at once: each builds in its own temporary
    directory and renames the library into place (:func:`fodesign.compiler.compile_library`),
    so both end with a valid library and the cache never holds a partial one.

    Raises
    ------
    CompilerNotFoundError, CompileError
        No compiler, or it rejected the sources.
    fodesign.errors.OutputPathError
        The cache directory cannot be written (names ``FODESIGN_CACHE_DIR``).
    """
    cmd = find_compiler(cc)
    key = _key(fns, cmd)

    def build(tmp: Path, target: Path) -> None:
        src, defs = _generate(fns, tmp, key)
        compile_library([_generated_object(src, cmd, cc), DRIVER], target, cc=cc,
                        cflags=(*loop_cflags(tuple(cmd)), *defs),
                        include_dirs=[DRIVER.parent])  # fmt: skip

    lib, built = _cached_library(key, "libfdeloop.so", build)
    check_abi(lib)
    return Loaded(lib=lib, params=fns.params, key=key, built=built, fns=fns)


def _cached_library(key: str, name: str, build: Callable[[Path, Path], None]):
    """``(library, built)``: the library ``name`` of ``key`` from this process, else from the
    cache, else ``build(tmp, target)`` (sources generated in a temporary directory beside
    ``target``; :func:`~fodesign.compiler.compile_library` renames the result into place, so a
    reader never sees a partial library), one process at a time per key (:func:`_build_lock`).
    """
    built = False
    with _LOCK:
        lib = _LOADED.get(key)
        if lib is None:
            target = writable_cache() / "fde" / key / name
            if not cache_intact(target):
                target.parent.mkdir(parents=True, exist_ok=True)
                with _build_lock(target):  # another process building it: wait, then load
                    if not cache_intact(target):
                        with tempfile.TemporaryDirectory(dir=target.parent,
                                                         prefix=".gen.") as tmp:  # fmt: skip
                            build(Path(tmp), target)
                        built = True
            lib = ctypes.CDLL(str(target))
            _LOADED[key] = lib
        LOAD_STATS["compiled" if built else "cache_hits"] += 1
    return lib, built


@contextlib.contextmanager
def _build_lock(target: Path):
    """An exclusive ``flock`` on ``target``'s ``.lock`` file while it is built, so concurrent
    processes (two campaign workers starting cases of one formulation) compile it once: the
    second waits for the first and loads its library instead of compiling it again. Released
    by the OS if the builder dies; where ``flock`` is missing, no lock (the build-then-rename
    stays safe, only not deduplicated)."""
    try:
        import fcntl
    except ImportError:  # pragma: no cover - not POSIX
        yield
        return
    with open(target.with_name(f".{target.name}.lock"), "a+b") as fh:
        fcntl.flock(fh.fileno(), fcntl.LOCK_EX)
        try:
            yield
        finally:
            fcntl.flock(fh.fileno(), fcntl.LOCK_UN)


def cache_intact(target: Path) -> bool:
    """Whether the cached library ``target`` may be loaded: its bytes have the SHA-256 recorded
    when it was built (:func:`fodesign.compiler.verified_library`); else it is rebuilt (a
    foreign ELF, an empty or random file would fail in ``dlopen``, issue 25 class 12)."""
    return verified_library(target)


#: The row evaluator (``fde_rows``) of :func:`row_function`.
ROWS_DRIVER = Path(__file__).with_name("c") / "rows.c"


def row_function(fn: Any, params: Any, *, cc: str | None = None) -> Callable:
    """``(t (T,), Y (T, dim)) -> (T, k)``: the CasADi Function ``fn(t, y, p) -> out`` (dense
    vectors; ``p`` fixed to ``params``) compiled to C and evaluated row by row, once per
    formulation and machine (cached like the loop: the key hashes ``fn``'s serialization).

    Raises
    ------
    CompilerNotFoundError, CompileError
        No compiler, or it rejected the sources.
    """
    import casadi as ca

    dim, k = fn.numel_in(1), fn.numel_out(0)
    params = np.ascontiguousarray(np.asarray(params, dtype=float).ravel())
    t, y, p = ca.MX.sym("t"), ca.MX.sym("y", dim), ca.MX.sym("p", params.size)
    H = ca.Function("fde_h", [t, y, p], [ca.densify(ca.reshape(fn(t, y, p), k, 1))])
    cmd = find_compiler(cc)
    h = hashlib.sha256()
    for part in (f"rows {LOOP_VERSION} casadi {ca.__version__}", _identity(tuple(cmd)),
                 _flags_key(cmd), ROWS_DRIVER.read_text(encoding="utf-8"),
                 HEADER.read_text(encoding="utf-8"), H.serialize()):  # fmt: skip
        h.update(part.encode())
    key = h.hexdigest()[:20]

    def build(tmp: Path, target: Path) -> None:
        name = f"fde{key[:12]}_h"
        cg = ca.CodeGenerator("rows_fn", {"casadi_real": "double", "casadi_int": "long long",
                                          "prefix": f"fde{key[:12]}_cg"})  # fmt: skip
        ins = H.mx_in()
        cg.add(ca.Function(name, ins, H.call(ins)))
        cg.generate(str(tmp) + os.sep)
        src = tmp / "rows_fn.c"
        src.write_text(silence_unused_parameters(src.read_text(encoding="utf-8")),
                       encoding="utf-8")  # fmt: skip
        defs = (f"-DFDE_H={name}", f"-DFDE_H_WORK={name}_work")
        compile_library([_generated_object(src, cmd, cc), ROWS_DRIVER], target, cc=cc,
                        cflags=(*loop_cflags(tuple(cmd)), *defs),
                        include_dirs=[DRIVER.parent])  # fmt: skip

    lib, _ = _cached_library(key, "libfderows.so", build)
    vp, ll = ctypes.c_void_p, ctypes.c_longlong
    lib.fde_rows.restype = ctypes.c_int
    lib.fde_rows.argtypes = [vp, vp, ll, ll, vp, vp, ll, ctypes.POINTER(ll)]
    keep_p = params if params.size else np.zeros(1)

    def rows(t_rows: np.ndarray, Y: np.ndarray) -> np.ndarray:
        tt = np.ascontiguousarray(t_rows, dtype=float).ravel()
        YY = np.ascontiguousarray(Y, dtype=float)
        if YY.shape != (tt.size, dim):
            raise ValueError(f"Y: expected shape ({tt.size}, {dim}), got {YY.shape}")
        out = np.empty((tt.size, k))
        fail = ctypes.c_longlong(-1)
        status = lib.fde_rows(tt.ctypes.data, YY.ctypes.data, tt.size, dim, keep_p.ctypes.data,
                              out.ctypes.data, k, ctypes.byref(fail))  # fmt: skip
        if status == STATUS["NO_MEMORY"]:
            raise MemoryError("compiled rows: the CasADi work vectors could not be allocated")
        if status != STATUS["OK"]:
            raise FdeInputError("f", f"expected the compiled output function to evaluate, "
                                     f"got status {status} at row {fail.value}")  # fmt: skip
        return out

    rows.key = key  # type: ignore[attr-defined]
    return rows


def compiled_loop_or_reason(
    f: Callable, g: Callable | None, dim: int, *, delayed: bool, required: bool
) -> Loaded | str:
    """The loaded library, or (``required`` False) why the Python loop runs instead.

    With ``required`` (``engine="c"``) every reason is a :class:`FdeInputError` naming
    ``engine``.
    """
    fns = rhs_functions(f, g, dim, delayed=delayed)
    if isinstance(fns, str):
        if required:
            raise FdeInputError("engine", f"expected a compilable right-hand side: {fns}")
        return fns
    try:
        return load(fns)
    except (CodegenError, RuntimeError, OSError) as exc:  # no compiler, rejected source, cache
        if required and isinstance(exc, FodesignError) and not isinstance(exc, CodegenError):
            raise
        if required:
            first = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
            raise FdeInputError("engine", f"expected a working C compiler: {first}") from None
        return f"{type(exc).__name__}: {str(exc).splitlines()[0] if str(exc) else ''}"
