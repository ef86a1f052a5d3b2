"""Public entry point :func:`solve` and the step driver shared by all methods.

The argument checks are in :mod:`.inputs`, the right-hand side in its two shapes in :mod:`.rhs`,
what is kept of the trajectory in :mod:`.output`; here: set-up, the time loop and the result.
"""

from __future__ import annotations

import dataclasses
import math
import time
from collections.abc import Callable
from typing import Any

import numpy as np

from . import compiled_build as _build
from . import compiled_loop as _compiled
from . import history as _history  # noqa: F401  (registers "fft", "naive")
from . import pece as _pece  # noqa: F401  (registers "pece")
from . import soe_history as _soe_history  # noqa: F401  (registers "soe")
from . import trapezoid as _trapezoid  # noqa: F401  (registers "trapezoid")
from .base import (
    HISTORIES,
    METHODS,
    SOE_TOL_RULES,
    BlowUp,
    HistorySetup,
    Solution,
    StepContext,
    StepFailure,
    compiled_loop_misfit,
    compiled_loop_requirement,
)
from .exceptions import FdeInputError
from .inputs import Options, check_callables, check_options, check_state
from .inputs import steps as _steps  # benchmarks/bench_simulate.py imports it from here
from .output import OBSERVE_BLOCK, Output
from .rhs import make_rhs
from .weights import kernels as _kernels

MEMORY_BUDGET = 1 << 30  # bytes the full history may take before "auto" picks "soe"
SOE_TOL = 1e-10  # relative kernel tolerance: far below the methods' errors at usual h
#: Largest system "auto" compiles (None: any). The simulator's networks generate per-agent
#: Functions once and loop over agents, so their C does not grow with the network (a
#: 1000-follower network compiles in seconds), and the blocked history passes of c/loop.c run
#: at the memory bandwidth (benchmarks/bench_engine.py).
AUTO_C_MAX_DIM: int | None = None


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
    soe_tol: float | str = SOE_TOL,
    memory_budget: float = MEMORY_BUDGET,
    save_every: int = 1,
    window_policy: str = "error",
    progress: Callable[[float], Any] | None = None,
    engine: str = "auto",
    observe: Callable[[np.ndarray, np.ndarray], Any] | None = None,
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
        are evaluated at every grid time before the time loop (:mod:`fodesign.fde.delay_samples`):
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
        A name in :data:`fodesign.fde.HISTORIES` or ``"auto"``: ``"fft"`` (blocked FFT of
        the full history, O(N log² N) work, O(N) memory per state), ``"naive"`` (direct
        O(N²) sums, the reference), ``"soe"`` (short memory: sum-of-exponentials recurrences
        for the kernel beyond the last 8 steps, O(K) work and memory per state and step,
        independent of N; :mod:`fodesign.fde.soe_history`), ``"auto"``: ``"fft"`` when its
        estimated memory fits ``memory_budget``, else ``"soe"``.  ``stats['history']`` is
        the one used; with ``"soe"`` ``stats`` also holds ``soe_modes`` (K, chosen from
        ``soe_tol`` and T/h), ``soe_kernel_bound`` (certified relative error of every
        approximated weight) and ``history_error_bound`` (bound on the error of each lag sum,
        ε·T^α/Γ(α+1)·max|f|).
    soe_tol
        Relative tolerance of the SOE kernel, in [1e-13, 1e-2] (only used by ``"soe"``), or
        the name of a rule in :data:`fodesign.fde.SOE_TOL_RULES`: ``"auto"`` takes
        ε = 10⁻² h^p, p the method's order at the largest α (``pece``: 1 + α), well below
        the method's own error at step h (:func:`fodesign.fde.soe_history.auto_soe_tol`).
        ``stats['soe_tol']`` is the tolerance used, ``stats['soe_tol_rule']`` the rule
        (``"fixed"`` for a number).
    memory_budget
        Bytes the full history may take under ``"auto"`` (default 1 GiB; the estimate is
        ``HISTORIES[name].memory(N, dim, n_orders, soe_tol)``, in ``stats``).  The returned
        ``y`` takes (N/save_every + 1)·dim doubles besides.
    save_every
        Keep every k-th step in ``Solution`` (plus the last one).  With ``"soe"`` and
        ``save_every > 1`` the memory of a run does not grow with N: delays read y and the
        running integral from ring buffers covering the largest d(t), τ(t) over the horizon.
    window_policy
        What to do with τ(t) < 0: ``"error"`` raises :class:`WindowError` naming t and the
        component, ``"abs"`` uses |τ|, ``"clip"`` uses max(τ, 0); ``stats`` counts the uses.
    progress
        Called as ``progress(fraction)`` about every 1% of the steps and at the end.
    engine
        Where the time loop runs: ``"python"``; ``"c"``, a compiled loop
        (:mod:`fodesign.fde.compiled_loop`: ``pece`` with ``history="soe"`` only, and ``f``, and
        ``g`` if given, CasADi Functions -- or callables carrying one as ``casadi_function``;
        generated, compiled and cached once per formulation, see :mod:`.compiled_build`);
        ``"auto"`` (default): ``"c"`` when those hold, the system has at most
        ``AUTO_C_MAX_DIM`` (2048) states and a C compiler works, else ``"python"``.
        ``stats['engine']`` is the one used, ``stats['engine_reason']`` why ``"auto"`` ran
        Python.  Both give the same values to rounding (the lag sums add in another order).
    observe
        ``observe(t, Y)`` is handed every accepted step (t_m, y_m), m = 0, 1, ... in order,
        in blocks of at most ``OBSERVE_BLOCK`` rows (``Y`` (k, dim) is reused after the call),
        whatever ``save_every`` keeps: a metric on the full grid in bounded memory.  Its time
        is ``stats['observe_seconds']``.

    Returns
    -------
    Solution
    """
    check_callables(f, delay=delay, window=window, g=g, jac=jac, progress=progress,
                    observe=observe)  # fmt: skip
    y0a, al = check_state(y0, alpha)
    opts = check_options(
        t_end=t_end,
        h=h,
        bound=bound,
        method=method,
        correctors=correctors,
        history=history,
        soe_tol=soe_tol,
        memory_budget=memory_budget,
        save_every=save_every,
        window_policy=window_policy,
        window=window,
        g=g,
        engine=engine,
    )
    h, dim = opts.h, y0a.size
    N = _steps(opts.t_end, h)
    meth = METHODS[opts.method]
    runs, orders = _order_runs(al)
    rule = opts.soe_tol if isinstance(opts.soe_tol, str) else "fixed"
    if rule != "fixed":  # a rule of the step and the orders (SOE_TOL_RULES)
        opts = dataclasses.replace(opts, soe_tol=SOE_TOL_RULES[rule](opts.method, h, orders))
    stats = _new_stats(opts, N, dim, len(orders))
    stats["soe_tol_rule"] = rule
    lib = _compiled_loop(opts, f, g, dim, delay is not None or window is not None, stats)
    out = Output(N, y0a, opts.save_every, h, observe)
    if lib is not None and lib.fns is not None and lib.fns.n_emit:
        out.emitting(_emitted_at_start(lib.fns, y0a))
    fe, f4, jac4, aux, commit, f0 = make_rhs(
        f,
        y0a,
        h,
        N,
        delay=delay,
        window=window,
        g=g,
        jac=jac,
        window_policy=opts.window_policy,
        out=out,
        stats=stats,
        ring=lib is not None,
    )
    stats["f_evals"] += 1
    if not np.all(np.isfinite(f0)):
        raise FdeInputError("f", f"expected finite values at t = 0, got {f0.tolist()}")

    hist = HISTORIES[stats["history"]].make(
        HistorySetup(orders=orders, runs=runs, h=h, n_steps=N, y0=y0a, f0=f0, soe_tol=opts.soe_tol)
    )
    ctx = StepContext(
        dim=dim,
        a0=_corrector_weight(orders, runs, h, dim),
        fe=fe,
        f4=f4,
        aux=aux,
        commit=commit,
        jac=jac4,
        correctors=opts.correctors,
        stats=stats,
        delay_is_y=delay is None and window is not None,
    )
    if lib is not None:
        blow = _compiled.run(lib.lib, hist, aux, out, N, h, opts.bound, progress, stats,
                             a0=ctx.a0, correctors=opts.correctors,
                             params=lib.params)  # fmt: skip
    else:
        blow = _run(meth.make_stepper(ctx), fe, hist, out, N, h, opts.bound, progress, stats)
    return _solution(meth, al, blow, hist, out, N, h, stats)


def _emitted_at_start(fns, y0: np.ndarray) -> np.ndarray:
    """Row 0 of the emitted output, e(0, y0, p) (CasADi's virtual machine, once per run: the
    loop emits at its steps 1..N; e depends on t, y and p only, so y_delayed = y0, z = 0)."""
    res = fns.f(0.0, y0, y0, np.zeros(y0.size), fns.params)
    return np.asarray(res[1], dtype=float).ravel()


def _solution(
    meth,
    al: np.ndarray,
    blow: BlowUp | None,
    hist,
    out: Output,
    N: int,
    h: float,
    stats: dict[str, Any],
) -> Solution:
    """The steps up to a blow-up (or all of them) and the statistics, as a :class:`Solution`."""
    n_good = N + 1 if blow is None else int(round(blow.t / h))
    stats["steps"] = n_good - 1
    out.flush(n_good - 1)  # the rows the loops have not handed to observe yet
    stats["observe_seconds"] = out.observe_seconds
    hist.finish(stats)
    t, y = out.result(n_good, h)
    return Solution(
        t=t,
        y=y,
        method=meth.name,
        order=float(meth.order(float(al.min()))),
        stats=stats,
        blowup=blow,
        emitted=out.emitted(n_good),
    )


def _compiled_loop(opts: Options, f, g, dim: int, delayed: bool, stats: dict[str, Any]):
    """The compiled loop's library when ``opts.engine`` asks for it and it applies, else None
    (``stats['engine']``, and under ``"auto"`` ``stats['engine_reason']``)."""
    stats["engine"] = "python"
    if opts.engine == "python":
        return None
    required = opts.engine == "c"
    misfit = compiled_loop_misfit(opts.method, stats["history"])
    if misfit is not None:
        need = compiled_loop_requirement()
        if required:
            raise FdeInputError("engine", f"expected {need} for 'c', got {misfit}")
        registry = METHODS if misfit.startswith("method") else HISTORIES
        only = " or ".join(n for n in registry if registry[n].compiled_loop)
        stats["engine_reason"] = f"{misfit} (the compiled loop is {only} only)"
        return None
    if not required and AUTO_C_MAX_DIM is not None and dim > AUTO_C_MAX_DIM:
        stats["engine_reason"] = (
            f"{dim} states > {AUTO_C_MAX_DIM}: the step is bound by the O(K dim) lag sums, "
            "which numpy's BLAS does as fast (engine='c' compiles it anyway)"
        )
        return None
    t0 = time.perf_counter()
    lib = _build.compiled_loop_or_reason(f, g, dim, delayed=delayed, required=required)
    # generating, compiling or loading the loop is once per formulation, not the run's cost
    stats["engine_build_seconds"] = time.perf_counter() - t0
    if isinstance(lib, str):
        stats["engine_reason"] = lib
        return None
    stats["engine"] = "c"
    stats["engine_key"] = lib.key
    stats["engine_compiled"] = int(lib.built)
    return lib


def _new_stats(opts: Options, N: int, dim: int, n_orders: int) -> dict[str, Any]:
    """The run's counters, with the history kind (``"auto"`` resolved by the memory budget)."""
    history = opts.history
    if history == "auto":
        need = HISTORIES["fft"].memory(N, dim, n_orders, opts.soe_tol)
        history = "fft" if need <= opts.memory_budget else "soe"
    return {
        "steps": 0,
        "f_evals": 0,
        "g_evals": 0,
        "window_policy_applied": 0,
        "history": history,
        "save_every": opts.save_every,
        "history_memory_estimate": int(HISTORIES[history].memory(N, dim, n_orders, opts.soe_tol)),
    }


def _order_runs(al: np.ndarray) -> tuple[list[tuple[slice, int]], list[float]]:
    """Contiguous runs of equal order share a slice; one entry per distinct order."""
    distinct: list[float] = []
    runs: list[tuple[slice, int]] = []
    start = 0
    dim = al.size
    for j in range(1, dim + 1):
        if j == dim or al[j] != al[start]:
            a = float(al[start])
            if a not in distinct:
                distinct.append(a)
            runs.append((slice(start, j), distinct.index(a)))
            start = j
    return runs, distinct


def _corrector_weight(orders, runs, h: float, dim: int) -> float | np.ndarray:
    """a0 = h^α/Γ(α+2), the weight of f_m in the corrector (scalar for one order)."""
    w = [float(_kernels(a, h, 1).a0) for a in orders]
    if len(orders) == 1:
        return w[0]
    a0 = np.empty(dim)
    for sl, gi in runs:
        a0[sl] = w[gi]
    return a0


def _run(step, fe, hist, out: Output, N, h, bound, progress, stats) -> BlowUp | None:
    """The time loop: lag sums, method step, blow-up check, storage, history update, progress."""
    lags, push = hist.lags, hist.push
    store = out.Y.__setitem__ if out.full else out.store  # full: Output.store is Y[m] = y
    bound2 = bound * bound if bound * bound < math.inf else np.finfo(float).max
    if progress is not None:
        pstep = max(1, N // 100)
        next_p = pstep
    else:
        pstep = next_p = N + 2
    n_final = 0
    # observe: Output buffers the rows obs_next .. next_o, then hands them over
    next_o = OBSERVE_BLOCK - 1 if out.observe is not None else N + 2
    try:
        with np.errstate(over="ignore", invalid="ignore", divide="ignore"):
            for m in range(1, N + 1):
                t = m * h
                L = lags(m)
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
                store(m, y)
                push(m, fy)
                if m >= next_o:
                    out.flush(m)
                    next_o = m + OBSERVE_BLOCK
                if m >= next_p:
                    progress(m / N)
                    next_p += pstep
    finally:
        stats["f_evals"] += n_final
    if progress is not None and N % pstep:
        progress(1.0)
    return None
