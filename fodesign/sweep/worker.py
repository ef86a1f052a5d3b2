"""One case, run where Dask puts it: build the variant, validate, simulate, measure, one row.

The function :func:`run_case` is what the scheduler ships; it imports the simulator lazily, so
a worker process pays the import once. Per worker process, the base scenario's parsed YAML is
cached by its text (:func:`fodesign.sweep.draw.base_data`); sympy's expression cache makes the
repeated validation of a variant cheap. The CasADi network takes the case's numbers as
parameters (:mod:`fodesign.symbolic.parameters`): a worker builds it once per formulation and
the machine compiles its loop once per formulation (the cache, shared by the workers), so cases
that vary gains, fault values or initial states only bind new numbers. Each row says which
loop ran (``engine``), its formulation (``engine_key``) and whether the case compiled it
(``engine_compiled``) or built the network (``model_built``).
"""

from __future__ import annotations

import hashlib
import json
import math
import time

from fodesign.metrics import trajectory_metrics
from fodesign.sweep.draw import apply, parsed_base
from fodesign.sweep.job import CaseJob, case_row

#: Statuses of a case: completed, stopped by a blow-up (a result), or raised (with a message).
STATUSES = ("ok", "blowup", "error")
#: Longest error message kept in a row.
MAX_MESSAGE = 500
#: Bytes of delay stencils a worker keeps across its cases (they share d(t) and the grid).
STENCIL_CACHE_BYTES = 256 * 2**20


def save_every(t_end: float, step: float, samples: int) -> int:
    """Keep every k-th step so that at most ``samples`` are saved (``ceil(steps / samples)``)."""
    return max(1, math.ceil(math.ceil(t_end / step) / samples))


def scenario_sha256(data: object) -> str:
    """SHA-256 of a scenario's data as canonical JSON (what the case ran)."""
    blob = json.dumps(data, sort_keys=True, separators=(",", ":"), default=str)
    return hashlib.sha256(blob.encode()).hexdigest()


def variant_data(job: CaseJob) -> dict:
    """The case's scenario data: the (cached) base with the case's values set."""
    return apply(parsed_base(job.options.base_text), job.assignments)


def failed_row(job: CaseJob, exc: BaseException) -> dict:
    """The ``status: error`` row of a task that failed outside :func:`run_case`."""
    message = f"not saved, rerun to retry: {type(exc).__name__}: {exc}"[:MAX_MESSAGE]
    return case_row(job, message=message)


def warm_up() -> None:
    """Import the simulator (casadi, the solver, the metrics): what a worker's first case would
    pay, run by :func:`fodesign.sweep.cluster.dask_client` as its workers start, so it overlaps
    the caller's preparation of the cases instead of delaying the first of them."""
    import fodesign.simulation  # noqa: F401


def run_case(job: CaseJob) -> dict:
    """Run one case and return its row (never raises for a bad case: ``status`` says).

    ``job`` holds the case and the campaign's run options (:class:`~fodesign.sweep.job.CaseJob`;
    ``options.samples``: at most this many saved samples, on which the controls are recomputed
    and the metrics taken). A blow-up is a result (``status: blowup`` with time, agent and
    variable); an exception is ``status: error`` with its message. ``success`` is a completed
    run whose final containment error ``max_i dist(s_i, Co{v_k})`` (eqs. (11)-(12)) is within
    the settling band. The row is :func:`~fodesign.sweep.job.case_row`'s.
    """
    t0 = time.perf_counter()
    opts = job.options
    got: dict = {}  # the row's columns known so far (an exception keeps them)
    try:
        import fodesign
        from fodesign.fde import compiled_loop
        from fodesign.scenario.load import scenario_from_data
        from fodesign.symbolic.network import BUILD_STATS

        before, compiled_loop.STENCIL_CACHE_BYTES = (compiled_loop.STENCIL_CACHE_BYTES,
                                                     STENCIL_CACHE_BYTES)  # fmt: skip

        data = variant_data(job)
        got["scenario_sha256"] = scenario_sha256(data)
        scenario = scenario_from_data(data)
        every = save_every(opts.t_end, opts.step, opts.samples)
        built = BUILD_STATS["built"]
        try:
            traj = fodesign.simulate(scenario, controller=opts.controller, faults=opts.faults,
                                     t_end=opts.t_end, step=opts.step, method=opts.method,
                                     save_every=every, history=opts.history,
                                     soe_tol=opts.soe_tol, engine=job.engine)  # fmt: skip
        finally:  # only a campaign's cases share stencils (an in-process client, a test)
            compiled_loop.STENCIL_CACHE_BYTES = before
        stats = traj.options.solver_stats
        got.update(engine=stats.engine if stats.was_reported("engine") else "",
                   engine_key=str(stats.engine_key),
                   engine_compiled=bool(stats.engine_compiled),
                   model_built=BUILD_STATS["built"] > built)  # fmt: skip
        got["solver_s"] = float(traj.wall_time)
        got["t_last"] = float(traj.t[-1])
        if traj.blowup is not None:
            b = traj.blowup
            got.update(status="blowup", message=str(b.message)[:MAX_MESSAGE],
                       blowup_time=float(b.t), blowup_agent=str(b.agent),
                       blowup_variable=_component(b))  # fmt: skip
        else:
            m = trajectory_metrics(traj, faults=opts.faults, band=opts.band,
                                   transient=opts.transient)  # fmt: skip
            got.update(status="ok", metrics=m.as_dict(),  # the row is the JSON edge
                       success=bool(m.final_error <= opts.band))  # fmt: skip
    except Exception as exc:  # a case that raises is a result, not the end of the campaign
        got.update(status="error", message=f"{type(exc).__name__}: {exc}"[:MAX_MESSAGE])
    return case_row(job, **got, wall_s=time.perf_counter() - t0)


def _component(b) -> str:
    """``"s1"`` from the record's name ``"F4.s1"`` (the variable with its component)."""
    name, agent = str(b.name), str(b.agent)
    return name[len(agent) + 1 :] if name.startswith(agent + ".") else str(b.variable)
