"""``simulate(scenario)``: a scenario and a controller in, a :class:`Trajectory` out.

Integrates the whole network of section 3 -- follower plants (4)-(5) with their delays, faults
and uncertainties, the fractional Lorenz leaders (40), the distributed observers (6)-(7), the
control law (9) and the adaptive laws (15)-(17) (or a baseline of section 5.2) -- with the Caputo
solver :func:`fodesign.fde.solve` on a uniform grid. Options are validated, and the memory of
the run estimated (:mod:`fodesign.simulation.resources`), before anything is built.

History (issue 14): ``history="fft"`` (the default) keeps every step of the Caputo memory of
(1); ``"soe"`` replaces the kernel beyond the last few steps by a sum of exponentials (memory
O(K) per state, independent of the steps) and is handed ``save_every``, so a 1000-follower
network runs over the paper's horizon; ``"auto"`` picks ``"soe"`` when the full history would
not fit ``memory_limit``.

Blow-up: the first non-finite value, or one beyond ``scenario.simulation.blowup_bound``, stops
the run; the :class:`Trajectory` keeps every step computed before it and a
:class:`BlowUpRecord` naming time, agent and variable, with the plant term that dominated the
last good step (:mod:`fodesign.simulation.diagnosis`).

Threads: the solver's block products are small, and multi-threaded OpenBLAS made them ~50x
slower on a shared 2-core machine (``benchmarks/bench_fde.py``): ``simulate`` limits BLAS to one
thread for the run (``threadpoolctl``), and changes nothing at import time.
"""

from __future__ import annotations

import functools
import math
import time
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np
import sympy as sp
from threadpoolctl import ThreadpoolController

from fodesign.controller_names import PROPOSED
from fodesign.errors import ScenarioError
from fodesign.fde import (
    ENGINES,
    HISTORIES,
    METHODS,
    WINDOW_POLICIES,
    DelayError,
    FdeInputError,
    WindowError,
    compiled_loop_misfit,
    compiled_loop_requirement,
    solve,
)
from fodesign.options import choice, integer, positive, soe_tol_value
from fodesign.scenario.model import Scenario
from fodesign.simulation.controllers import Callables, build_loop, resolve_controller
from fodesign.simulation.diagnosis import blowup_record
from fodesign.simulation.record import TrajectoryOptions
from fodesign.simulation.resources import (
    ANNOUNCE_AFTER,
    check_memory,
    default_memory_limit,
    estimate_run,
    resolve_history,
)
from fodesign.simulation.result import Trajectory
from fodesign.simulation.switching import observer_error_norm, routed_loop
from fodesign.solver_names import HISTORY_CHOICES
from fodesign.symbolic.network import build_network, layout_of

__all__ = ["MAX_CORRECTORS", "simulate"]

#: Corrector passes of ``pece`` accepted (each is one more evaluation per step).
MAX_CORRECTORS = 100
#: Scale of the paper's example (NOTATION 10: T >= 50 s at h = 1e-3 s): a run too large for
#: memory is blamed on whichever of t_end and step departs more from it.
_REFERENCE_T_END, _REFERENCE_STEP = 50.0, 1e-3


def simulate(
    scenario: Scenario,
    *,
    controller: str | Sequence[Callable] | Any = PROPOSED,
    faults: bool = True,
    t_end: float | None = None,
    step: float | None = None,
    method: str | None = None,
    correctors: int | None = None,
    window_policy: str | None = None,
    history: str | None = None,
    soe_tol: float | None = None,
    save_every: int = 1,
    memory_limit: float | None = None,
    progress: Callable[[float], Any] | None = None,
    engine: str = "auto",
    observe: Callable[[np.ndarray, np.ndarray], Any] | None = None,
) -> Trajectory:
    """Simulate the closed loop of ``scenario`` (eqs. (4)-(9), (13), (15)-(17)).

    Parameters
    ----------
    scenario : Scenario
    controller : str, sequence of callables or Baseline
        A registered id of :data:`fodesign.simulation.CONTROLLERS` (``"symbolic"``, the
        default, ``"pid"``, ``"type1"``, ...), ``Q`` per-follower callables with the named-input
        interface (optionally wrapped in :class:`fodesign.simulation.Callables` to name the
        run), or a :class:`fodesign.baselines.Baseline` (:mod:`fodesign.simulation.controllers`).
    faults : bool
        Apply the followers' actuator fault windows (``False``: the fault-free comparison).
    t_end, step, method, correctors, window_policy
        Override ``scenario.simulation`` (``method`` in :data:`fodesign.fde.METHODS`;
        ``correctors`` an integer in [1, 100]; ``window_policy`` for a negative ``tau(t)``, in
        :data:`fodesign.fde.WINDOW_POLICIES`).
    history : str, optional
        The solver's Caputo history (default ``scenario.simulation.history``, ``"fft"``): a
        name in :data:`fodesign.fde.HISTORIES` -- ``"fft"`` (the full history, exact product
        integration of (1)), ``"naive"``, ``"soe"`` (short memory: sum-of-exponentials
        recurrences with a certified error bound, O(1) memory in the number of steps) -- or
        ``"auto"`` (``"fft"`` when its estimate fits ``memory_limit``, else ``"soe"``).
    soe_tol : float or str, optional
        Relative kernel tolerance of ``"soe"`` (default ``scenario.simulation.soe_tol``, else
        the solver's ``fodesign.fde.solve.SOE_TOL``), or ``"auto"``: derived from the step
        and the orders, 10⁻² h^(1+α_max) for ``pece`` (:data:`fodesign.fde.SOE_TOL_RULES`);
        ``solver_stats`` records ``soe_tol`` and ``soe_tol_rule``.
    save_every : int
        Keep every ``save_every``-th step (and the last computed one) in the Trajectory; the
        solver still uses every step. For long runs, to keep files small. With ``"soe"`` the
        solver itself keeps only those rows, so the memory does not grow with the steps.
    memory_limit : float, optional
        Bytes the run may take (default: half of the machine's memory); a larger estimate is
        refused before anything is built, naming ``history: soe`` when that would fit.
    progress : callable, optional
        ``progress(fraction)`` about every 1% of the steps (e.g. :func:`text_progress`); if it
        has a ``note(text)`` method, the estimate of a run longer than ~10 s is given to it.
    engine : str
        Where the solver's time loop runs (:func:`fodesign.fde.solve`): ``"auto"`` (default)
        compiles it to C for ``history="soe"`` with ``pece`` when the loop's right-hand side
        is a CasADi Function (the symbolic controller and the baselines; cached per
        formulation), ``"python"``, or ``"c"`` (refused when it does not apply).
        ``trajectory.options.solver_stats.engine`` says which ran.
    observe : callable, optional
        ``observe(t, Y)`` gets every solver step in order, in blocks (``Y`` (k, size): rows
        of the network layout, reused after the call), whatever ``save_every`` keeps -- a
        metric on the full grid without keeping every row (e.g. with
        :func:`containment_rows` and :class:`fodesign.metrics.RmseStream`). Its time is not
        part of ``wall_time``, nor is building the compiled loop
        (``solver_stats.engine_build_seconds``: generate, compile or load, once per
        formulation).

    Returns
    -------
    Trajectory
        Cut at the first blow-up (``trajectory.blowup`` then says where and why).

    Raises
    ------
    ScenarioError
        For an invalid option or scenario value (the field names it), e.g.
        ``followers[2].delay`` for a negative delay, ``simulation.window_policy`` for a
        negative window under the policy ``error``.
    ResourceError
        The estimated memory exceeds ``memory_limit`` (the message gives the estimate).
    """
    if not isinstance(scenario, Scenario):
        raise TypeError(f"scenario: expected a Scenario, got {type(scenario).__name__}")
    sim = scenario.simulation
    opt = _options(sim, t_end=t_end, step=step, method=method, correctors=correctors,
                   window_policy=window_policy, save_every=save_every, faults=faults,
                   history=history, soe_tol=soe_tol)  # fmt: skip
    if memory_limit is None:
        memory_limit = getattr(sim, "memory_limit", None) or default_memory_limit()
    limit = positive(memory_limit, "memory_limit")
    engine = choice(engine, "engine", ENGINES)
    name, what = resolve_controller(controller, scenario)
    _check_constant_delays(scenario)
    compiled = _compiled_likely(what, scenario, opt, engine)
    opt["history"] = _check_size(scenario, opt, limit, progress, compiled)  # before building
    misfit = compiled_loop_misfit(opt["method"], opt["history"])
    if engine == "c" and misfit is not None:
        raise ScenarioError("engine", f"expected {compiled_loop_requirement()}, got {misfit}")
    # with soe the solver keeps only the saved rows (memory O(1) in the steps); else it keeps
    # every step (the delay buffer, the blow-up diagnosis) and the trajectory is thinned here
    solver_every = opt["save_every"] if opt["history"] == "soe" else 1
    tol = {} if opt["soe_tol"] is None else {"soe_tol": opt["soe_tol"]}

    loop = routed_loop(build_loop, what, scenario, faults=faults, method=opt["method"],
                       step=opt["step"], t_end=opt["t_end"])  # fmt: skip
    options = {
        "controller": name,
        **opt,
        "blowup_bound": sim.blowup_bound,
        **loop.record.as_options(),
    }
    with _blas_controller().limit(limits=1, user_api="blas"):
        t0 = time.perf_counter()
        try:
            sol = solve(
                loop.f, loop.y0, loop.alpha, opt["t_end"], opt["step"], delay=loop.delay,
                window=loop.window, g=loop.g, method=opt["method"],
                correctors=opt["correctors"], jac=loop.jac, bound=sim.blowup_bound,
                window_policy=opt["window_policy"], progress=progress,
                history=opt["history"], save_every=solver_every, engine=engine,
                observe=observe, **tol,
            )  # fmt: skip
        except (DelayError, WindowError) as exc:
            raise _scenario_error(exc, scenario) from None
        except FdeInputError as exc:
            if exc.field == "engine":
                raise ScenarioError("engine", exc.message) from None
            if exc.field != "f":
                raise
            raise _start_error(loop) from None
        wall = time.perf_counter() - t0 - sol.stats.get("observe_seconds", 0.0)
        wall -= sol.stats.get("engine_build_seconds", 0.0)
    options["solver_stats"] = sol.stats  # its numbers and text (SolverStats.from_mapping)
    options["solver_save_every"] = solver_every
    return _trajectory(scenario, loop, sol, name, TrajectoryOptions.from_dict(options), wall)


def check_run_size(scenario: Scenario, *, t_end: float | None = None,
                   history: str | None = None, save_every: int = 1,
                   memory_limit: float | None = None) -> str:  # fmt: skip
    """The size check :func:`simulate` makes before building anything, alone and cheap.

    For a caller that runs several simulations after other work (the report: its fair
    comparison first) and must refuse a run too large before any of it (issue 25, class 8).

    Returns
    -------
    str
        The history the run would use (``auto`` resolved).

    Raises
    ------
    ResourceError
        The estimate exceeds ``memory_limit`` (default as :func:`simulate`'s), on
        ``simulation.t_end`` or ``simulation.step`` as :func:`simulate` names it.
    """
    sim = scenario.simulation
    opt = _options(sim, t_end=t_end, step=None, method=None, correctors=None,
                   window_policy=None, save_every=save_every, faults=True, history=history,
                   soe_tol=None)  # fmt: skip
    if memory_limit is None:
        memory_limit = getattr(sim, "memory_limit", None) or default_memory_limit()
    return _check_size(scenario, opt, positive(memory_limit, "memory_limit"), None, False)


@functools.lru_cache(maxsize=1)
def _blas_controller() -> ThreadpoolController:
    """This process's thread pools, found once (``threadpool_limits`` scans the loaded
    libraries at every call: ~5-10 ms a run, a campaign case's share of set-up)."""
    return ThreadpoolController()


def _options(sim, *, t_end, step, method, correctors, window_policy, save_every, faults,
             history, soe_tol) -> dict[str, Any]:  # fmt: skip
    """The run's options, each validated (the scenario's ``simulation`` values by default)."""
    t_end = positive(sim.t_end if t_end is None else t_end, "t_end")
    h = positive(sim.step if step is None else step, "step")
    if h > t_end:
        raise ScenarioError("step", f"expected a step <= t_end ({t_end:g}), got {h:g}")
    h = grid_step(t_end, h)
    if not isinstance(faults, bool):
        raise ScenarioError("faults", f"expected True or False, got {faults!r}")
    return {
        "faults": faults, "t_end": t_end, "step": h,
        "method": choice(sim.method if method is None else method, "method", METHODS),
        "correctors": integer(sim.correctors if correctors is None else correctors,
                              "correctors", lo=1, hi=MAX_CORRECTORS),
        "window_policy": choice(sim.window_policy if window_policy is None else window_policy,
                                "window_policy", WINDOW_POLICIES),
        "save_every": integer(save_every, "save_every", lo=1),
        "history": choice(sim.history if history is None else history, "history",
                          list(HISTORY_CHOICES)),
        "soe_tol": _soe_tol(sim.soe_tol if soe_tol is None else soe_tol),
    }  # fmt: skip


def grid_step(t_end: float, step: float) -> float:
    """The step of the uniform grid that ends at ``t_end``: ``step`` itself when ``t_end / step``
    is an integer (to 1e-9, :func:`fodesign.fde.inputs.steps`), else ``t_end / N`` with
    ``N = ceil(t_end / step)`` -- never longer than asked, and the last step ends at ``t_end``
    (``--step 0.7 --t-end 1`` ran to 1.4 s and reported a blow-up there; issue 25, class 16)."""
    from fodesign.fde.inputs import steps

    n = steps(t_end, step)
    return step if abs(t_end / step - n) <= 1e-9 * max(1.0, n) else t_end / n


def _soe_tol(value) -> float | str | None:
    if value is None:
        return None
    return soe_tol_value(value, "soe_tol")


def _compiled_likely(what, scenario: Scenario, opt: dict, engine: str) -> bool:
    """Whether the solver will run its loop in C (for the time estimate only): a CasADi loop
    (registered controllers and baselines, a fixed graph) under soe with pece, as
    :func:`fodesign.fde.solve` decides it (a missing compiler is not foreseen)."""
    from fodesign.fde.solve import AUTO_C_MAX_DIM

    if engine == "python" or compiled_loop_misfit(opt["method"], opt["history"], auto=True):
        return False
    if isinstance(what, Callables) or (scenario.topology and scenario.topology.switches):
        return False
    return engine == "c" or AUTO_C_MAX_DIM is None or layout_of(scenario).size <= AUTO_C_MAX_DIM


def _check_size(scenario: Scenario, opt: dict, limit: float, progress, compiled: bool) -> str:
    """Refuse a run too large for ``limit``; announce a long one on the progress stream.

    Returns the history of the run (``auto`` resolved by the estimate)."""
    t_end, h = opt["t_end"], opt["step"]
    evals = METHODS[opt["method"]].evals_per_step(opt["correctors"])
    orders = {f.order for f in scenario.followers} | {ld.order for ld in scenario.leaders}

    def estimate(kind: str):
        in_c = compiled and HISTORIES[kind].compiled_loop
        return estimate_run(t_end, h, layout_of(scenario).size, evals_per_step=evals,
                            history=kind, soe_tol=opt["soe_tol"], save_every=opt["save_every"],
                            n_orders=len(orders), compiled=in_c)  # fmt: skip

    history = resolve_history(opt["history"], limit, estimate)
    est = estimate(history)
    blame = (
        "simulation.step"
        if _REFERENCE_STEP / h > max(1.0, t_end / _REFERENCE_T_END)
        else "simulation.t_end"
    )
    short = estimate("soe") if history != "soe" else None
    check_memory(est, limit, field=blame, short_memory=short)
    note = getattr(progress, "note", None)
    if callable(note) and est.seconds > ANNOUNCE_AFTER:
        note(f"estimated {est.describe()} (history {history})")
    return history


def _trajectory(scenario, loop, sol, name, options: TrajectoryOptions, wall) -> Trajectory:
    T = len(sol.t)
    every = options.save_every if options.solver_save_every == 1 else 1  # solver thinned
    keep = np.arange(0, T, every)
    if keep[-1] != T - 1:
        keep = np.append(keep, T - 1)
    # every row kept (the solver thinned, or save_every 1): the solver's arrays, not a copy
    t_s, Y_s = (sol.t, sol.y) if every == 1 else (sol.t[keep], sol.y[keep])
    lay = layout_of(scenario)
    obs_err = None
    if sol.emitted is not None and len(keep) == len(sol.emitted):
        # the compiled loop's last evaluation of each stored step gave u (and ||Ytil||)
        U, obs_err = loop.emitted_parts(sol.emitted, lay.n_followers, lay.n_state)
    else:
        with np.errstate(all="ignore"):
            U = loop.controls_fast(t_s, Y_s, compiled=options.solver_stats.engine == "c")
    # the Laplacian of the mode active at each saved time; no observer in the loop for a
    # baseline or with ideal leader information (Ytil := 0 there)
    if obs_err is None and options.proposed and scenario.controller.leader_info == "observer":
        obs_err = observer_error_norm(scenario, t_s, Y_s, step=options.step, t_end=options.t_end)
    blow = None
    if sol.blowup is not None:
        model = (
            loop.model
            if loop.model is not None
            else build_network(scenario, faults=bool(options.faults))
        )
        blow = blowup_record(
            scenario, model, loop.locate, sol.blowup, sol.t, sol.y, U, options.window_policy
        )
    return Trajectory(
        t=t_s, y=Y_s, layout=lay, controller=name, controls=U, observer_error=obs_err,
        blowup=blow, options=options, wall_time=wall, scenario=scenario,
        state_names=loop.state_names,
    )  # fmt: skip


def _check_constant_delays(scenario: Scenario) -> None:
    """A constant negative delay is an input error, found before the network is built."""
    for i, fol in enumerate(scenario.followers):
        d = fol.delay
        if isinstance(d, sp.Expr) and d.is_number and d.is_extended_real:
            v = float(d)
            if not (math.isfinite(v) and v >= 0.0):
                raise ScenarioError(
                    f"followers[{i}].delay", f"expected a delay d(t) >= 0, got {v:g}"
                )


def _start_error(loop) -> ScenarioError:
    """The right-hand side is not finite at the initial state: name the first bad component."""
    with np.errstate(all="ignore"):
        f0 = np.asarray(loop.f(0.0, np.asarray(loop.y0, dtype=float)), dtype=float)
    bad = np.flatnonzero(~np.isfinite(f0))
    k = int(bad[0]) if bad.size else 0
    agent, variable, label = loop.locate(k)
    return ScenarioError(
        label,
        f"expected a finite right-hand side at t = 0 for the initial state, got {float(f0[k])!r}: "
        "a parameter, gain or initial state is out of range",
    )


def _scenario_error(exc: DelayError | WindowError, scenario: Scenario) -> ScenarioError:
    """The solver's delay/window error in the scenario file's words (its field)."""
    n, q = scenario.n_state, scenario.n_followers
    i = exc.component // n if exc.component < q * n else None
    where = f"followers[{i}]" if i is not None else f"component {exc.component}"
    if isinstance(exc, DelayError):
        return ScenarioError(f"{where}.delay" if i is not None else "delay",
                             f"expected a finite delay d(t) >= 0, got d = {exc.value:g} at "
                             f"t = {exc.t:g} s")  # fmt: skip
    return ScenarioError(
        "simulation.window_policy",
        f"expected the window tau(t) of {where}.window to be >= 0 under the policy 'error', "
        f"got tau = {exc.value:g} at t = {exc.t:g} s; set 'window_policy: abs' (or clip) under "
        "'simulation:' in the scenario file to accept it",
    )
