"""Computational cost: time per controller update and simulation runtime versus agents.

Section 6 claims "average computation time per update was < 1 ms in MATLAB" and Fig. 12 a
"nearly linear" growth of the total simulation runtime with the number of agents. Here:

- :func:`per_update_time` times one evaluation of every follower's controller (observer (6),
  law (9), adaptive laws (15)-(17)) -- the compiled C controller of :mod:`codegen` called through
  ctypes when a C compiler is available (the call overhead of ctypes is included, so it is an
  upper bound on the C time), else the symbolic CasADi Function (buffered call);
- :func:`runtime_scaling` simulates synthetic networks
  (:func:`fodesign.scenario.synthetic.scaled_scenario`) of Q = 5 ... 1000 followers with the
  short-memory history (``history="soe"``, memory O(K) per state, independent of the steps)
  in the compiled time loop for every size (``engine="c"``, what ``"auto"`` runs: the same
  loop at every Q; generating and compiling it is build time, not solver time),
  fits the solver's measured wall time linearly in the number of followers, and measures the
  containment quality of each run: the RMSE of the containment error (eqs. (11)-(12)) on the
  full solver grid (every step; no plotting stride) after the transient
  (:data:`fodesign.metrics.TRANSIENT`), or -- when the horizon is shorter than the transient,
  where that RMSE is undefined -- over the last :data:`TAIL_FRACTION` of the horizon, labelled
  as such;
- :func:`scaling_horizon` picks the sweep's default horizon: the longest one whose estimated
  total cost (:func:`sweep_seconds`) fits :data:`SCALING_BUDGET` seconds.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from fodesign.errors import ScenarioError
from fodesign.metrics import TRANSIENT
from fodesign.scenario.model import Scenario

#: Followers of the full report's sweep (issue 14: 5 ... 1000), and of ``--quick``.
SIZES = (5, 10, 20, 50, 100, 200, 500, 1000)
QUICK_SIZES = (5, 10, 20, 40)
#: Total seconds the default horizon of the full sweep aims at (:func:`scaling_horizon`).
SCALING_BUDGET = 60.0
#: Horizon of the ``--quick`` sweep (s) when ``--scaling-horizon`` is not given.
QUICK_HORIZON = 0.2
#: Window of the quality measure when the horizon is shorter than the transient: its last 20 %.
TAIL_FRACTION = 0.2
#: A size is timed again (``repeats``) only while its runs are this short (s): cheap runs are
#: the noisy ones, and repeating Q = 1000 would double the sweep.
REPEAT_BELOW = 1.0
#: Rows each sweep run keeps (``save_every`` from it); the RMSE itself is taken on every step
#: as the solver hands them over (``simulate(observe=...)``), so memory does not grow with T.
SCALING_ROWS = 1000
#: Longest estimated sweep ``--scaling-horizon`` may ask for [s].
MAX_SWEEP_SECONDS = 24 * 3600.0
#: Cost of a run besides the solver (:func:`sweep_seconds`), measured on synthetic ``repaired``
#: networks (40 states per follower) of 200, 500 and 1000 followers on the shared 2-core
#: machine (load 1-4): generating and building it, ~0.5 s + 3.75e-5 s per state;
#: post-processing each grid row (controls, the observer error with the dense Laplacian blocks
#: -- O(Q^2) per row --, the containment error), 7.5e-8 s per state and 2.2e-8 s per follower
#: pair (23 ms per row at Q = 1000).
BUILD_SECONDS = 0.5
BUILD_SECONDS_PER_STATE = 3.75e-5
POST_SECONDS_PER_ROW_STATE = 7.5e-8
POST_SECONDS_PER_ROW_PAIR = 2.2e-8


@dataclass(frozen=True)
class UpdateTiming:
    """Seconds per controller call of each follower (``per_follower``) and per network update
    (``per_update``, their sum); ``backend`` ``"c"`` or ``"symbolic"``, ``how`` one line,
    ``fallback_reason`` why not C (None when C was timed)."""

    backend: str
    how: str
    per_follower: dict[str, float]
    per_update: float
    fallback_reason: str | None


@dataclass(frozen=True)
class LinearFit:
    """``y = slope x + intercept`` with its R² and the log-log exponent (nan unless y > 0)."""

    slope: float
    intercept: float
    r2: float
    exponent: float


@dataclass(frozen=True)
class RuntimeScaling:
    """Solver wall time and containment quality of synthetic networks against their number of
    followers (Fig. 12).

    ``rmse[k]``: the RMSE of the containment error of size ``k`` over ``rmse_window`` on the
    full solver grid (``grid_points[k]`` samples, every step), None when the run blew up;
    ``after_transient``: whether that window starts at the end of the transient (else it is the
    last :data:`TAIL_FRACTION` of a horizon shorter than the transient, and the RMSE after the
    transient is undefined); ``horizon_rule`` says how ``t_end`` was chosen.
    """

    base: str
    seed: int
    t_end: float
    step: float | None
    repeats: int
    followers: tuple[int, ...]
    agents: tuple[int, ...]
    wall_time: tuple[float, ...]
    build_time: tuple[float, ...]
    completed: tuple[bool, ...]
    fit: LinearFit
    history: str
    horizon_rule: str
    transient: float
    after_transient: bool
    rmse_window: tuple[float, float]
    rmse: tuple[float | None, ...]
    grid_points: tuple[int, ...]
    soe_modes: tuple[int | None, ...]
    engine: str = "c"


def _time_calls(fn: Callable[[], object], calls: int, repeats: int) -> float:
    """Smallest mean time per call over ``repeats`` blocks of ``calls`` calls (seconds)."""
    best = math.inf
    for _ in range(repeats):
        t0 = time.perf_counter()
        for _ in range(calls):
            fn()
        best = min(best, (time.perf_counter() - t0) / calls)
    return best


def per_update_time(scenario: Scenario, *, calls: int = 5000, repeats: int = 5) -> UpdateTiming:
    """Seconds per network controller update (all followers once), and per follower call.

    Inputs are the controller arguments at the initial state (``NetworkModel.controller_args``).

    Returns
    -------
    UpdateTiming
    """
    from fodesign.simulation import casadi_controller
    from fodesign.symbolic.controller import controller_law, follower_controller
    from fodesign.symbolic.network import build_network

    model = build_network(scenario, faults=True)
    args = [model.controller_args(0.0, model.y0, i) for i in range(scenario.n_followers)]
    backend, reason, calls_fn = "c", None, []
    try:
        import codegen

        ctrls = [codegen.compile_controller(scenario, i) for i in range(scenario.n_followers)]
        for c, a in zip(ctrls, args, strict=True):
            np.copyto(c.input_buffer, c.pack(**a))
            calls_fn.append(c.evaluate)
        how = "compiled C controller (codegen) through ctypes; ctypes overhead included"
    except Exception as exc:  # no compiler / codegen unavailable: time the symbolic Function
        backend, reason = "symbolic", f"{type(exc).__name__}: {exc}"
        law = controller_law(scenario)
        calls_fn = []
        for i, a in enumerate(args):
            ctrl = casadi_controller(follower_controller(scenario, i, law=law))
            calls_fn.append(lambda ctrl=ctrl, a=a: ctrl(**a))
        how = "symbolic CasADi Function (buffered call); codegen unavailable"
    per = {f.name: _time_calls(fn, calls, repeats)
           for f, fn in zip(scenario.followers, calls_fn, strict=True)}  # fmt: skip
    return UpdateTiming(backend=backend,
                        how=f"{how}; best of {repeats} blocks of {calls} calls per follower",
                        per_follower=per, per_update=float(sum(per.values())),
                        fallback_reason=reason)  # fmt: skip


def linear_fit(x: Sequence[float], y: Sequence[float]) -> LinearFit:
    """Least-squares line ``y = slope x + intercept`` with its R^2, and the log-log exponent."""
    x, y = np.asarray(x, dtype=float), np.asarray(y, dtype=float)
    slope, intercept = np.polyfit(x, y, 1)
    resid = y - (slope * x + intercept)
    ss_tot = float(np.sum((y - y.mean()) ** 2))
    r2 = 1.0 - float(np.sum(resid**2)) / ss_tot if ss_tot > 0 else 1.0
    exponent = float(np.polyfit(np.log(x), np.log(y), 1)[0]) if np.all(y > 0) else math.nan
    return LinearFit(float(slope), float(intercept), r2, exponent)


def quality_window(t_end: float, transient: float = TRANSIENT) -> tuple[float, float, bool]:
    """``(start, end, after_transient)`` of the RMSE window of a sweep run on ``[0, t_end]``.

    ``[transient, t_end]`` when the horizon is longer than the transient; else the RMSE after
    the transient is undefined and the window is the last :data:`TAIL_FRACTION` of the horizon,
    ``[(1 - TAIL_FRACTION) t_end, t_end]`` (``after_transient`` False says so).
    """
    if t_end > transient:
        return float(transient), float(t_end), True
    # rounded: a start of 0.16000000000000003 would drop the grid sample at 0.16
    return round((1.0 - TAIL_FRACTION) * float(t_end), 9), float(t_end), False


def _states(base: str | Path, seed: int) -> tuple[float, float, float]:
    """``(states at Q = 0, states per follower, step)`` of ``base``'s synthetic copies: affine
    in Q, measured on one and two cycles of the base followers (no network is built)."""
    from fodesign.scenario.synthetic import scaled_scenario
    from fodesign.symbolic.network import layout_of

    sc = _base(base)  # its copies keep its simulation settings
    q0 = sc.n_followers
    s1 = layout_of(scaled_scenario(q0, seed=seed, base=base)).size
    s2 = layout_of(scaled_scenario(2 * q0, seed=seed, base=base)).size
    per = (s2 - s1) / q0
    return s1 - per * q0, per, float(sc.simulation.step)


def _base(base: str | Path) -> Scenario:
    from fodesign.scenario import load_scenario

    return load_scenario(base)


def sweep_seconds(
    t_end: float, sizes: Sequence[int], *, states0: float, per_follower: float, step: float
) -> float:
    """Estimated wall seconds of a sweep over ``sizes`` followers on ``[0, t_end]``.

    Per size with ``S = states0 + per_follower Q`` states and ``N = t_end / step`` steps: the
    simulator's own estimate of the solver (:func:`fodesign.simulation.resources.estimate_run`,
    ``history="soe"``, every step kept) plus the measured rest, ``BUILD_SECONDS +
    BUILD_SECONDS_PER_STATE S + (N + 1) (POST_SECONDS_PER_ROW_STATE S +
    POST_SECONDS_PER_ROW_PAIR Q^2)`` (build, then the post-processing, measured when every
    row was kept; now only the containment error is computed on every row, so this is an
    upper bound).
    """
    from fodesign.simulation.resources import estimate_run

    total = 0.0
    rows = math.ceil(t_end / step) + 1
    for q in sizes:
        states = int(round(states0 + per_follower * q))
        solver = estimate_run(t_end, step, states, history="soe", save_every=1,
                              compiled=True).seconds  # fmt: skip
        rest = BUILD_SECONDS + BUILD_SECONDS_PER_STATE * states
        rest += rows * (POST_SECONDS_PER_ROW_STATE * states + POST_SECONDS_PER_ROW_PAIR * q * q)
        total += solver + rest
    return total


def scaling_horizon(
    base: str | Path, sizes: Sequence[int], *, budget: float = SCALING_BUDGET, seed: int = 0
) -> tuple[float, str]:
    """The default horizon of the sweep and the rule that gave it.

    The longest horizon, rounded down to 0.1 s (at least 0.1 s, at most the base scenario's
    ``t_end``), whose estimated total :func:`sweep_seconds` is at most ``budget`` seconds:
    the cost is nearly affine in the horizon, so ``(budget - fixed) / per_second``, then
    shortened by 0.1 s while the estimate exceeds the budget.
    """
    s0, per, h = _states(base, seed)
    kw = {"states0": s0, "per_follower": per, "step": h}
    fixed = sweep_seconds(h, sizes, **kw)  # one step: the build part, and one row
    per_second = (sweep_seconds(1.0 + h, sizes, **kw) - fixed) / 1.0
    cap = float(_base(base).simulation.t_end)
    raw = (budget - fixed) / per_second if per_second > 0 else cap
    horizon = min(cap, max(0.1, math.floor(raw * 10.0 + 1e-9) / 10.0))
    est = sweep_seconds(horizon, sizes, **kw)
    while est > budget and horizon > 0.1 + 1e-9:  # the SOE modes grow like log T: not affine
        horizon = round(horizon - 0.1, 1)
        est = sweep_seconds(horizon, sizes, **kw)
    rule = (f"default: the longest horizon (a multiple of 0.1 s) whose estimated sweep cost -- "
            f"the simulator's solver estimate (fodesign.simulation.resources.estimate_run, "
            f"history soe) plus the measured build and per-row post-processing -- fits "
            f"{budget:g} s; estimated {est:.0f} s for Q = {min(sizes)}..{max(sizes)}")  # fmt: skip
    return horizon, rule


def scaling_every(t_end: float, step: float) -> int:
    """``save_every`` of a sweep run: about :data:`SCALING_ROWS` kept rows."""
    return max(1, math.ceil(math.ceil(t_end / step) / SCALING_ROWS))


def check_scaling_horizon(
    base: str | Path, sizes: Sequence[int], t_end: float, *, limit: float | None = None,
    seed: int = 0,
) -> None:  # fmt: skip
    """Refuse (``ScenarioError`` on ``--scaling-horizon``) a horizon whose largest network
    would not fit ``limit`` bytes (default: half the machine's memory) with its
    :func:`scaling_every` rows, or whose sweep is estimated (:func:`sweep_seconds`) to take
    more than :data:`MAX_SWEEP_SECONDS`."""
    from fodesign.simulation.resources import default_memory_limit, estimate_run, format_bytes

    lim = default_memory_limit() if limit is None else float(limit)
    s0, per, h = _states(base, seed)
    q = max(sizes)
    states = int(round(s0 + per * q))
    est = estimate_run(t_end, h, states, history="soe", save_every=scaling_every(t_end, h))
    if est.bytes > lim:
        raise ScenarioError("--scaling-horizon", (
            f"expected a shorter horizon: Q = {q} followers ({states} states) need "
            f"{format_bytes(est.bytes)} at {t_end:g} s, more than {format_bytes(lim)}",
        ))  # fmt: skip
    secs = sweep_seconds(t_end, sizes, states0=s0, per_follower=per, step=h)
    if secs > MAX_SWEEP_SECONDS:
        most = MAX_SWEEP_SECONDS / secs * t_end
        raise ScenarioError("--scaling-horizon", (
            f"expected at most ~{most:.3g} s: the sweep over Q = {min(sizes)}..{q} is estimated "
            f"at {secs / 3600:.3g} h, more than {MAX_SWEEP_SECONDS / 3600:g} h"))  # fmt: skip


def runtime_scaling(
    base: str | Path,
    sizes: Sequence[int],
    *,
    t_end: float,
    seed: int = 0,
    repeats: int = 1,
    horizon_rule: str = "",
    engine: str = "c",
    progress: Callable[[str], object] | None = None,
) -> RuntimeScaling:
    """Solver wall time and containment quality of synthetic networks with ``sizes`` followers
    cycling ``base``'s models, on ``[0, t_end]`` with ``history="soe"``.

    A size is simulated again, up to ``repeats`` times, while its runs take less than
    :data:`REPEAT_BELOW` solver seconds, and the smallest wall time kept (the machine is shared:
    the minimum is the least disturbed measurement). The first run hands over the containment
    error of every solver step (``simulate(observe=...)``), whose RMSE
    (:func:`fodesign.metrics.rmse`, streamed) is taken on the full grid over
    :func:`quality_window`, while the run keeps about :data:`SCALING_ROWS` rows. ``engine``
    is the solver's time loop at every size: ``"c"`` (what ``"auto"`` runs for a user) or
    ``"python"`` (the ``--quick`` report's: compiling one loop per size would cost more than
    its 0.2 s sweep).

    Returns
    -------
    RuntimeScaling
        ``wall_time`` is solver seconds (model build, compiling the loop and post-processing
        excluded, in ``build_time``); ``fit`` is :func:`linear_fit` of wall time on followers.
    """
    from fodesign.scenario.synthetic import scaled_scenario

    start, end, after = quality_window(float(t_end))
    rows: list[dict] = []
    step = None
    for q in sizes:
        if progress is not None:
            progress(f"runtime sweep: Q = {q} followers, {t_end:g} s, history soe, {engine} loop")
        sc = scaled_scenario(int(q), seed=seed, base=base)
        step = sc.simulation.step
        rows.append(_time_size(sc, float(t_end), start, repeats, engine))
    walls = [r["wall"] for r in rows]
    return RuntimeScaling(
        base=str(base), seed=seed, t_end=float(t_end), step=step, repeats=int(repeats),
        followers=tuple(int(q) for q in sizes), agents=tuple(r["agents"] for r in rows),
        wall_time=tuple(walls), build_time=tuple(r["build"] for r in rows),
        completed=tuple(r["done"] for r in rows), fit=linear_fit(list(sizes), walls),
        history="soe", engine=engine, horizon_rule=horizon_rule, transient=float(TRANSIENT),
        after_transient=after, rmse_window=(start, end), rmse=tuple(r["rmse"] for r in rows),
        grid_points=tuple(r["grid"] for r in rows), soe_modes=tuple(r["modes"] for r in rows),
    )  # fmt: skip


def prepare_size(base: str | Path, followers: int, *, seed: int = 0) -> str:
    """Compile (into the cache) the loop :func:`runtime_scaling` runs at ``followers``, by a
    two-step run of the same synthetic network: the report does this in its pool, beside the
    simulations, so the sweep, which runs alone, compiles nothing on a machine's first run.
    Returns what was prepared (the pool's label)."""
    from fodesign.scenario.synthetic import scaled_scenario
    from fodesign.simulation import simulate

    sc = scaled_scenario(int(followers), seed=seed, base=base)
    simulate(sc, t_end=2 * sc.simulation.step, history="soe", engine="c")
    return f"Q = {followers}"


def _time_size(sc: Scenario, t_end: float, start: float, repeats: int, engine: str) -> dict:
    """Best solver wall time of ``sc`` over its runs, and the quality of the first run: the
    RMSE of every solver step, streamed (:class:`fodesign.metrics.RmseStream`) while only
    :func:`scaling_every` rows are kept."""
    from fodesign.metrics import RmseStream
    from fodesign.simulation import containment_rows, simulate
    from fodesign.symbolic.network import layout_of

    lay = layout_of(sc)
    every = scaling_every(t_end, sc.simulation.step)
    out = {"wall": math.inf, "build": math.inf, "agents": sc.n_followers + sc.n_leaders}
    for k in range(max(1, int(repeats))):
        stream, seen = RmseStream(after=start), [0]

        def observe(t, Y, stream=stream, seen=seen):
            stream.add(t, containment_rows(lay, Y))
            seen[0] += len(t)

        t0 = time.perf_counter()
        # one loop at every size (a fit across two loops would bend); a build is not solver time
        tr = simulate(sc, t_end=t_end, history="soe", save_every=every, engine=engine,
                      observe=observe if k == 0 else None)  # fmt: skip
        if k == 0:  # the trajectory is the same every time: its quality once, on every step
            out["done"] = tr.blowup is None
            out["grid"] = seen[0]
            stats = tr.options.solver_stats
            out["modes"] = stats.soe_modes if stats.was_reported("soe_modes") else None
            out["rmse"] = stream.value() if out["done"] else None
        total = time.perf_counter() - t0
        out["wall"] = min(out["wall"], float(tr.wall_time))
        out["build"] = min(out["build"], float(total - tr.wall_time))
        del tr
        if out["wall"] >= REPEAT_BELOW:
            break
    return out
