"""Public entry point :func:`solve` and the step driver shared by all methods."""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import numpy as np

from . import pece as _pece  # noqa: F401  (registers "pece")
from . import trapezoid as _trapezoid  # noqa: F401  (registers "trapezoid")
from .base import METHODS, BlowUp, Solution, StepContext, StepFailure
from .delays import Aux
from .exceptions import FdeInputError
from .history import LEAF, History
from .weights import kernels as _kernels

_HISTORIES = ("fft", "naive")
_POLICIES = ("error", "abs", "clip")


def _positive(name: str, value: Any, *, allow_inf: bool = False) -> float:
    if isinstance(value, bool):
        raise FdeInputError(name, f"expected a positive number, got {value!r}")
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise FdeInputError(name, f"expected a positive number, got {value!r}") from None
    if not (v > 0.0) or (math.isinf(v) and not allow_inf):
        raise FdeInputError(name, f"expected a positive finite number, got {value!r}")
    return v


def _optional_callable(name: str, value: Any) -> None:
    if value is not None and not callable(value):
        raise FdeInputError(name, f"expected None or a callable, got {type(value).__name__}")


def _as_output(name: str, fn: Callable, dim: int) -> Callable:
    """Wrap ``fn`` so it returns a float64 (dim,) array (only used if it does not already)."""

    def wrapped(*args):
        v = np.asarray(fn(*args), dtype=float)
        if v.size != dim:
            raise FdeInputError(name, f"expected an array of length {dim}, got shape {v.shape}")
        return v.reshape(dim)

    return wrapped


def _steps(t_end: float, h: float) -> int:
    q = t_end / h
    n = round(q)
    if abs(q - n) <= 1e-9 * max(1.0, q):
        return max(int(n), 1)
    return int(math.ceil(q))


def solve(
    f: Callable[..., Any],
    y0: Any,
    alpha: Any,
    t_end: float,
    h: float,
    *,
    delay: Callable[[float], Any] | None = None,
    window: Callable[[float], Any] | None = None,
    g: Callable[[np.ndarray], Any] | None = None,
    method: str = "pece",
    correctors: int = 1,
    jac: Callable[..., Any] | None = None,
    bound: float = 1e12,
    history: str = "fft",
    window_policy: str = "error",
    progress: Callable[[float], Any] | None = None,
) -> Solution:
    r"""Solve the Caputo system D^α y = f(t, y(t), y(t − d(t)), ∫_{t−τ(t)}^{t} g(y(r)) dr).

    Constant history y(t) = y0 for t ≤ 0, 0 < α ≤ 1 (per component; at α = 1 the Caputo
    derivative is the ordinary one and the weights reduce to the rectangle / trapezoid rules over
    the whole history, so integer-order states, e.g. a baseline controller's, can ride along),
    uniform grid t_m = m h, m = 0..N with N = t_end/h (rounded up when not an integer).  This is
    the solver behind the closed loop of the paper's fractional-order agents (eqs. (1)–(2) with
    delays as in (5)).

    Parameters
    ----------
    f
        ``f(t, y)`` when neither ``delay`` nor ``window`` is given, else
        ``f(t, y, y_delayed, z)``; 1-D float arrays of length dim.  Without ``delay``,
        ``y_delayed`` is y itself; without ``window``, z is zero.
    y0
        Initial value and history, shape (dim,) (a scalar means dim = 1).
    alpha
        Order in (0, 1], a scalar or one per component.
    t_end, h
        Final time and step, both > 0.
    delay
        ``d(t)`` ≥ 0, scalar or per component (the same shape at every t);
        y_delayed[j] = y_j(t − d_j(t)) by cubic interpolation (the current step's estimate is
        a node when d < h; t − d ≤ 0 gives y0).  Depending on t only, ``delay`` and ``window``
        are evaluated at every grid time before the time loop (:mod:`fodesign.fde.grid`):
        through their attribute ``grid`` if they have one (``grid(ts)`` for a 1-D array of
        times → shape (len(ts),) or (len(ts), dim), e.g. a mapped CasADi Function), else one
        call per time.  A bad value, or an exception of the function, is raised when the time
        loop reaches its time.
    window
        ``τ(t)``, scalar or per component; z[j] = ∫_{t−τ_j}^{t} g(y(r))_j dr.  Requires ``g``.
    g
        ``g(y)`` → array of length dim (zero where a component has no distributed delay).
    method
        A name in :data:`fodesign.fde.METHODS`: ``"pece"`` (explicit ABM) or ``"trapezoid"``
        (implicit, Newton; for stiff loops).
    correctors
        Number of corrector passes of ``pece`` (P(EC)^k E).
    jac
        ∂f/∂y with the same arguments as f, returning (dim, dim) (``trapezoid`` only; forward
        differences when None).  Delay terms are frozen at their predicted values; entries of
        y_delayed of components without a delay are y itself, also within Newton, so if f reads
        them their ∂f/∂y_delayed columns belong in ``jac`` (without, Newton converges slower).
    bound
        A step with a non-finite value or |y_j| > bound stops the run (``Solution.blowup``).
    history
        ``"fft"`` (blocked FFT, O(N log² N)) or ``"naive"`` (direct O(N²) sums, reference).
    window_policy
        What to do with τ(t) < 0: ``"error"`` raises :class:`WindowError` naming t and the
        component, ``"abs"`` uses |τ|, ``"clip"`` uses max(τ, 0); ``stats`` counts the uses.
    progress
        Called as ``progress(fraction)`` about every 1% of the steps and at the end.

    Returns
    -------
    Solution
    """
    if not callable(f):
        raise FdeInputError("f", f"expected a callable, got {type(f).__name__}")
    for name, fn in (("delay", delay), ("window", window), ("g", g), ("jac", jac),
                     ("progress", progress)):
        _optional_callable(name, fn)
    try:
        y0a = np.array(y0, dtype=float)
    except (TypeError, ValueError):
        raise FdeInputError("y0", f"expected a 1-D array of numbers, got {y0!r}") from None
    if y0a.ndim == 0:
        y0a = y0a.reshape(1)
    if y0a.ndim != 1 or y0a.size == 0:
        raise FdeInputError("y0", f"expected a 1-D array of length >= 1, got shape {y0a.shape}")
    if not np.all(np.isfinite(y0a)):
        raise FdeInputError("y0", f"expected finite values, got {y0a.tolist()}")
    dim = y0a.size
    try:
        al = np.array(alpha, dtype=float)
    except (TypeError, ValueError):
        raise FdeInputError("alpha", f"expected numbers in (0, 1], got {alpha!r}") from None
    if al.ndim == 0:
        al = np.full(dim, float(al))
    if al.shape != (dim,):
        raise FdeInputError("alpha", f"expected a scalar or {dim} values, got shape {al.shape}")
    if not np.all((al > 0.0) & (al <= 1.0)):
        raise FdeInputError("alpha", f"expected values in (0, 1], got {al.tolist()}")
    t_end = _positive("t_end", t_end)
    h = _positive("h", h)
    if h > t_end:
        raise FdeInputError("h", f"expected h <= t_end = {t_end}, got {h}")
    bound = _positive("bound", bound, allow_inf=True)
    if method not in METHODS:
        raise FdeInputError("method", f"expected one of {sorted(METHODS)}, got {method!r}")
    if isinstance(correctors, bool) or not isinstance(correctors, int | np.integer) \
            or correctors < 1:
        raise FdeInputError("correctors", f"expected an integer >= 1, got {correctors!r}")
    if history not in _HISTORIES:
        raise FdeInputError("history", f"expected one of {list(_HISTORIES)}, got {history!r}")
    if window_policy not in _POLICIES:
        raise FdeInputError(
            "window_policy", f"expected one of {list(_POLICIES)}, got {window_policy!r}"
        )
    if window is not None and g is None:
        raise FdeInputError("g", "expected a callable g(y) since window is given, got None")
    if window is None and g is not None:
        raise FdeInputError("window", "expected a window tau(t) since g is given, got None")

    N = _steps(t_end, h)
    meth = METHODS[method]
    stats: dict[str, Any] = {"steps": 0, "f_evals": 0, "g_evals": 0, "window_policy_applied": 0,
                             "history": history}
    Y = np.empty((N + 1, dim))
    F = np.empty((N + 1, dim))
    Y[0] = y0a

    # -- right-hand side in the two shapes the methods use --------------------------------------
    if delay is None and window is None:
        aux = None
        commit = None
        fu = f
        f0 = f(0.0, y0a)
        if type(f0) is not np.ndarray or f0.dtype != np.float64 or f0.shape != (dim,):
            fu = _as_output("f", f, dim)
            f0 = fu(0.0, y0a)

        def fe(m, t, y):
            return fu(t, y)

        def f4(t, y, yd, z):
            return fu(t, y)

        jac4 = None if jac is None else (lambda t, y, yd, z: jac(t, y))
    else:
        gfun = None
        if g is not None:
            g_raw = g

            def gfun(y):  # count, and convert only when needed
                stats["g_evals"] += 1
                v = g_raw(y)
                if type(v) is not np.ndarray or v.dtype != np.float64 or v.shape != (dim,):
                    v = np.asarray(v, dtype=float)
                    if v.size != dim:
                        raise FdeInputError(
                            "g", f"expected an array of length {dim}, got shape {v.shape}")
                    v = v.reshape(dim)
                return v

        aux = Aux(Y=Y, y0=y0a, h=h, delay=delay, window=window, g=gfun,
                  window_policy=window_policy, stats=stats)
        commit = aux.commit if window is not None else None
        fu = f
        yd0, z0 = aux(0, 0.0, y0a)
        f0 = f(0.0, y0a, yd0, z0)
        if type(f0) is not np.ndarray or f0.dtype != np.float64 or f0.shape != (dim,):
            fu = _as_output("f", f, dim)
            f0 = fu(0.0, y0a, yd0, z0)

        def fe(m, t, y):
            yd, z = aux(m, t, y)
            return fu(t, y, yd, z)

        f4 = fu
        jac4 = jac
    stats["f_evals"] += 1
    if not np.all(np.isfinite(f0)):
        raise FdeInputError("f", f"expected finite values at t = 0, got {f0.tolist()}")
    F[0] = f0

    # -- kernels, one per distinct order; contiguous runs of equal order share a slice ----------
    distinct: list[float] = []
    runs: list[tuple[slice, int]] = []
    start = 0
    for j in range(1, dim + 1):
        if j == dim or al[j] != al[start]:
            a = float(al[start])
            if a not in distinct:
                distinct.append(a)
            runs.append((slice(start, j), distinct.index(a)))
            start = j
    n_kernel = 2 * N + 4 if history == "fft" else N + 2
    ks = [_kernels(a, h, n_kernel) for a in distinct]
    hist = History(ks, runs, F, N, history, leaf=LEAF)
    hist.init_lags(y0a, f0)
    if len(distinct) == 1:
        a0: float | np.ndarray = ks[0].a0
    else:
        a0 = np.empty(dim)
        for sl, gi in runs:
            a0[sl] = ks[gi].a0

    ctx = StepContext(dim=dim, a0=a0, fe=fe, f4=f4, aux=aux, commit=commit, jac=jac4,
                      correctors=int(correctors), stats=stats,
                      delay_is_y=delay is None and window is not None)
    step = meth.make_stepper(ctx)

    blow = _run(step, fe, hist, Y, F, N, h, bound, progress, stats)
    n_good = N + 1 if blow is None else int(round(blow.t / h))
    stats["steps"] = n_good - 1
    stats["squares"] = hist.squares
    t = h * np.arange(n_good)
    return Solution(t=t, y=Y[:n_good].copy() if blow is not None else Y, method=meth.name,
                    order=float(meth.order(float(al.min()))), stats=stats, blowup=blow)


def _run(step, fe, hist: History, Y, F, N, h, bound, progress, stats) -> BlowUp | None:
    """The time loop: local sums, method step, blow-up check, storage, squares, progress."""
    leaf, R, W = hist.leaf, hist.R, hist.Wrev
    lag = hist.lag
    single = hist.G == 1
    sel2, cols2 = hist.sel2, hist.cols2
    square = hist.square
    bound2 = bound * bound if bound * bound < math.inf else np.finfo(float).max
    if progress is not None:
        pstep = max(1, N // 100)
        next_p = pstep
    else:
        pstep = next_p = N + 2
    n_final = 0
    try:
        with np.errstate(over="ignore", invalid="ignore", divide="ignore"):
            for m in range(1, N + 1):
                i = m % leaf
                t = m * h
                if i:
                    if single:
                        L = lag[m] + W[:, R - i :] @ F[m - i : m]
                    else:
                        S = W[:, R - i :] @ F[m - i : m]
                        L = lag[m] + S[sel2, cols2]
                else:
                    square(m)
                    L = lag[m].copy()
                try:
                    y, fy = step(m, t, L[0], L[1])
                except StepFailure as fail:
                    j = int(np.argmax(np.nan_to_num(np.abs(fail.residual), nan=np.inf)))
                    return BlowUp(t=t, index=j, value=float(fail.y[j]), reason="newton")
                if not (y.dot(y) <= bound2):
                    bad = ~np.isfinite(y)
                    if bad.any():
                        j = int(np.flatnonzero(bad)[0])
                        return BlowUp(t=t, index=j, value=float(y[j]), reason="non-finite")
                    over = np.abs(y) > bound
                    if over.any():
                        j = int(np.flatnonzero(over)[0])
                        return BlowUp(t=t, index=j, value=float(y[j]), reason="bound")
                if fy is None:
                    fy = fe(m, t, y)
                    n_final += 1
                Y[m] = y
                F[m] = fy
                if m >= next_p:
                    progress(m / N)
                    next_p += pstep
    finally:
        stats["f_evals"] += n_final
    if progress is not None and N % pstep:
        progress(1.0)
    return None
