"""The standalone embedded C controller package (``fodesign codegen SCENARIO --out DIR``).

For every follower (prefix ``P``, e.g. ``fod_paper_f1_``) DIR holds CasADi's ``P law.c/.h``
and ``P sizes.h`` (:mod:`codegen.generate`) and the hand-written step layer rendered from
``codegen/templates/`` (``P step.h/.c``): a fixed-size ``P ctx`` owning the observer and the
adaptive states, the work vectors of the law and the bounded-memory fractional integrator
(:mod:`codegen.soe` on the kernel of :mod:`fodesign.fde.soe`), with ``P init``, ``P step``,
``P free``. No heap anywhere.
Plus an umbrella header, the toy network ``toy_network.h`` (the scenario's graph on toy plants
``ds/dt = u``), an example ``main.c`` running it, a ``bench.c`` printing ns per law evaluation
and per step on inputs recorded from that network, a ``Makefile`` and a README.

:func:`write_embedded` validates every option and sizes the memory kernel (its exact mode
count, context bytes per follower) before it generates anything, then fills a temporary
sibling of the output directory that is moved into place only when every file is written
(:func:`fodesign.atomic.staged_directory`): an invalid option or a failure leaves the output
directory as it was.
"""

from __future__ import annotations

import dataclasses
import json
import math
import os
import shlex
from dataclasses import dataclass
from pathlib import Path
from types import SimpleNamespace

import numpy as np

from codegen.c_source import c_double as _num
from codegen.c_source import template as _template
from codegen.c_source import version_stamp as _common
from codegen.embedded_programs import write_programs
from codegen.generate import (
    GeneratedController,
    _ident,
    _macro,
    check_supported,
    generate_controller,
)
from codegen.soe import (
    MAX_MODES,
    SoeKernel,
    culprit,
    integrate_full,
    integrate_soe,
    mode_count,
    soe_kernel,
    stability_limit,
)
from fodesign.atomic import check_output_dir, staged_directory, write_text
from fodesign.errors import ResourceError, ScenarioError
from fodesign.options import integer, number, positive
from fodesign.scenario.model import Scenario
from fodesign.solver_names import SOE_TOL_MAX as TOL_MAX
from fodesign.solver_names import SOE_TOL_MIN as TOL_MIN
from fodesign.symbolic.controller import in_neighbors

#: Defaults of the memory kernel: relative error and the time over which it holds.
DEFAULT_TOL = 1e-6
DEFAULT_HORIZON = 1.0e4
#: Length of the D^alpha x = -x check written into the README (seconds of simulated time)...
CHECK_TIME = 10.0
#: ... at most this many steps of it (the full-memory reference costs O(steps^2)).
CHECK_STEPS = 10_000
#: Largest ``sizeof(P ctx)`` accepted unless raised (issue 5's goal is 64 KiB; defaults: 19 KiB).
MAX_CTX_BYTES = 1 << 20
#: Largest example run and benchmark length (steps; each costs about 1-5 us).
MAX_STEPS = 10**9


@dataclass(frozen=True, eq=False)
class EmbeddedFollower:
    """One follower's part of the package."""

    name: str
    index: int
    prefix: str
    macro: str
    generated: GeneratedController
    kernel: SoeKernel
    ctx_bytes: int  # sizeof(P ctx) on an LP64 target (every member is 8 bytes wide)
    check_error: float  # max |x_soe - x_full| on D^alpha x = -x, x(0) = 1, over CHECK_TIME


@dataclass(frozen=True, eq=False)
class EmbeddedPackage:
    """What :func:`write_embedded` wrote."""

    directory: Path
    scenario: str
    name: str
    dt_min: float
    horizon: float
    tol: float
    followers: tuple[EmbeddedFollower, ...]
    files: tuple[Path, ...]
    fmus: tuple = ()  # codegen.fmu.FollowerFmu per follower with ``fmu=True``


def _table(values, per_line: int = 3) -> str:
    items = [_num(v) for v in values]
    lines = [", ".join(items[k : k + per_line]) for k in range(0, len(items), per_line)]
    return ",\n".join("  " + ln for ln in lines)


def ctx_bytes(nx: int, n_state: int, n_modes: int, sizes) -> int:
    """``sizeof(P ctx)`` on LP64 (all members are doubles, long longs or pointers)."""
    pad = (nx + 3) // 4 * 4
    fint = 4 * pad + n_modes * pad + 3 * n_modes + 9 + 2
    ctx = fint + pad + n_state + 1 + sizes.sz_arg + sizes.sz_res
    ctx += max(sizes.sz_iw, 1) + max(sizes.sz_w, 1)
    return 8 * ctx


def check_time(dt: float) -> float:
    """Simulated time of the ``D^alpha x = -x`` check: ``CHECK_TIME``, or ``CHECK_STEPS`` steps."""
    return min(CHECK_TIME, CHECK_STEPS * dt)


def _check_error(soe: SoeKernel, dt: float) -> float:
    n = min(int(round(CHECK_TIME / dt)), CHECK_STEPS)
    full = integrate_full(soe.alpha, lambda k, x: -x, [1.0], dt, n)
    fast = integrate_soe(soe, lambda k, x: -x, [1.0], dt, n)
    return float(np.max(np.abs(full - fast)))


def _step_sources(sc: Scenario, gen: GeneratedController, soe: SoeKernel, common: dict):
    i = gen.index
    nb = in_neighbors(sc, i)
    n = sc.n_state
    fol = sc.followers[i]
    mapping = dict(
        common,
        prefix=gen.prefix,
        MACRO=_macro(gen.prefix),
        follower=fol.name,
        alpha=_num(fol.order),
        n_modes=str(soe.n_modes),
        dt_min=_num(soe.dt_min),
        horizon=_num(soe.horizon),
        tol=_num(soe.tol),
        kernel_err=_num(soe.bound),
        len_obs_neighbors=str(max(1, n * len(nb.followers))),
        len_leaders=str(max(1, n * len(nb.leaders))),
        neighbor_list=", ".join(sc.followers[j].name for j in nb.followers) or "none (unused)",
        leader_list=", ".join(sc.leaders[k].name for k in nb.leaders) or "none (unused)",
        rates=_table(soe.rates),
        weights=_table(soe.weights),
        inv_gamma_a1=_num(1.0 / math.gamma(fol.order + 1.0)),
        weight_sum=_num(math.fsum(soe.weights)),
        obs0=", ".join(_num(v) for v in fol.observer_initial),
        **_initial_values(sc, i),
    )
    return (
        _template("step.h.in").substitute(mapping),
        _template("step.c.in").substitute(mapping),
        mapping,
    )


def _initial_values(sc: Scenario, i: int) -> dict[str, str]:
    """Follower ``i``'s initial adaptive states (``controller.initial``) as C literals."""
    from fodesign.symbolic.assembly import initial_adaptive

    row = initial_adaptive(sc)[i]  # beta, mu, n_hat, m_hat, xi_lower, xi_upper (Layout order)
    rn = sc.fuzzy.n_rules * sc.n_state
    return {
        "beta0": _num(row[0]), "mu0": _num(row[1]), "n_hat0": _num(row[2]),
        "m_hat0": _num(row[3]), "xi_lower0": _table(row[4 : 4 + rn], 5),
        "xi_upper0": _table(row[4 + rn :], 5),
    }  # fmt: skip


@dataclass(frozen=True)
class EmbeddedEstimate:
    """What the chosen options need, computed from scalars before anything is allocated."""

    n_modes: int  # memory-kernel modes of the largest follower (exact)
    ctx_bytes: int  # sizeof(P ctx) of that follower without the law's work vectors (<= actual)
    check_steps: int  # steps of the D^alpha x = -x check


def estimate_embedded(
    scenario: Scenario, *, dt_min: float, horizon: float, tol: float
) -> EmbeddedEstimate:
    """Modes and context bytes per follower that :func:`write_embedded` would need.

    The kernel's mode count is exact: :func:`codegen.soe.mode_count`, the size of the node set
    of :func:`fodesign.fde.soe.soe_nodes` (scalar root finding only); the context holds
    ``N_MODES x NX`` history numbers (``NX = n + 4 + 2 r n`` controller states of (6), (15))
    plus a few vectors (:func:`ctx_bytes`; the law's work vectors, known once it is generated,
    counted as empty).
    """
    modes = max(mode_count(float(f.order), dt_min=dt_min, horizon=horizon, tol=tol)
                for f in scenario.followers)  # fmt: skip
    n, r = scenario.n_state, scenario.fuzzy.n_rules
    nx = n + 4 + 2 * r * n
    no_work = SimpleNamespace(sz_arg=0, sz_res=0, sz_iw=0, sz_w=0)  # counted as empty
    return EmbeddedEstimate(
        n_modes=modes,
        ctx_bytes=ctx_bytes(nx, n, modes, no_work),
        check_steps=min(int(round(CHECK_TIME / dt_min)), CHECK_STEPS),
    )


def _validated(scenario, dt_min, horizon, tol, example_steps, bench_repeats, max_ctx_bytes):
    """Every option checked (field-named ScenarioError), and the sizes (ResourceError)."""
    check_supported(scenario)
    dt = positive(scenario.simulation.step if dt_min is None else dt_min, "dt_min")
    horizon = positive(horizon, "horizon")
    if not horizon > dt:
        raise ScenarioError("horizon", f"expected a time > dt_min ({dt:g}), got "
                                    f"{horizon:g}")  # fmt: skip
    tol = number(tol, "tol", lo=TOL_MIN, hi=TOL_MAX)
    integer(example_steps, "example_steps", lo=1, hi=MAX_STEPS)
    integer(bench_repeats, "bench_repeats", lo=1, hi=MAX_STEPS)
    limit = integer(max_ctx_bytes, "max_ctx_bytes", lo=1)
    est = estimate_embedded(scenario, dt_min=dt, horizon=horizon, tol=tol)
    ref = {"dt_ref": float(scenario.simulation.step), "horizon_ref": DEFAULT_HORIZON,
           "tol_ref": DEFAULT_TOL}  # fmt: skip
    what = (
        f"{est.n_modes} modes and at least {est.ctx_bytes / 1024:.0f} KiB of context per "
        f"follower for dt {dt:g} s, horizon {horizon:g} s, tol {tol:g}"
    )
    if est.n_modes > MAX_MODES:
        raise ResourceError(
            culprit(dt, horizon, tol, **ref),
            f"expected a memory kernel of at most {MAX_MODES} modes, got {what}",
        )
    if est.ctx_bytes > limit:
        raise ResourceError(culprit(dt, horizon, tol, **ref, default="max_ctx_bytes"),
                            f"expected at most {limit / 1024:.0f} KiB of context per follower "
                            f"(max_ctx_bytes), got {what}")  # fmt: skip
    return dt, horizon, tol, limit


def write_embedded(
    scenario: Scenario,
    out: str | os.PathLike,
    *,
    dt_min: float | None = None,
    horizon: float = DEFAULT_HORIZON,
    tol: float = DEFAULT_TOL,
    example_steps: int = 2000,
    bench_repeats: int = 50_000,
    max_ctx_bytes: int = MAX_CTX_BYTES,
    fmu: bool = False,
) -> EmbeddedPackage:
    """Write the embedded controller package of every follower into ``out``.

    Observer (6)-(7), control (9) and adaptive laws (15)-(17) per follower, with the Caputo
    states (Definitions 1-2) integrated by the bounded-memory rule of :mod:`codegen.soe`.

    Parameters
    ----------
    scenario : Scenario
    out : path
        Directory (created if missing; files of the same names are replaced, others kept).
        Checked first; filled through a temporary sibling moved into place at the end.
    dt_min : float, optional
        Smallest control period; default ``scenario.simulation.step``. ``P step`` rejects a
        shorter ``dt`` (``P_EDT``), because the memory kernel's bound holds from ``dt_min`` on.
    horizon : float
        Time over which the kernel error bound ``tol`` holds (default 1e4 s).
    tol : float
        Relative error of the memory kernel, in ``[1e-13, 1e-2]`` (default 1e-6).
    example_steps, bench_repeats : int
        Steps of the example run and of the benchmark (each in ``[1, 1e9]``).
    max_ctx_bytes : int
        Largest ``sizeof(P ctx)`` accepted (default 1 MiB); estimated before generating.
    fmu : bool
        Also write one FMI 2.0 Co-Simulation FMU per follower, ``out/fmu/<follower>.fmu``,
        compiled from these same sources (:mod:`codegen.fmu`); needs a C compiler, checked
        before anything is generated.

    Returns
    -------
    EmbeddedPackage

    Raises
    ------
    fodesign.errors.OutputPathError
        ``out`` is a file or cannot be written (field ``out``), before anything else.
    fodesign.errors.ScenarioError
        An option out of range (a ``ValueError``; the field is the keyword's name).
    fodesign.errors.ResourceError
        :func:`estimate_embedded` exceeds ``MAX_MODES`` kernel modes or ``max_ctx_bytes`` per
        follower (the message gives the sizes), or the exact context, known once the law is
        generated, exceeds ``max_ctx_bytes``; nothing is written.
    fodesign.errors.ScenarioError
        Field ``fmu``: ``fmu=True`` without a C compiler (or on a platform without an FMI 2.0
        binary folder); nothing is written.
    """
    out = check_output_dir(out, "out")
    dt, horizon, tol, limit = _validated(
        scenario, dt_min, horizon, tol, example_steps, bench_repeats, max_ctx_bytes
    )
    if not isinstance(fmu, bool):
        raise ScenarioError("fmu", f"expected True or False, got {fmu!r}")
    if fmu:
        from codegen.fmu import fmu_compiler, write_fmus

        cc = shlex.join(fmu_compiler())
    with staged_directory(out) as stage:
        followers = _write_followers(scenario, stage, dt=dt, horizon=horizon, tol=tol,
                                     max_ctx_bytes=limit)  # fmt: skip
        fmus = write_fmus(scenario, stage, followers, dt=dt, horizon=horizon, tol=tol,
                          cc=cc) if fmu else ()  # fmt: skip
        name = f"fod_{_ident(scenario.name)}"
        write_programs(scenario, stage, name, followers, dt=dt, steps=example_steps,
                        repeats=bench_repeats)  # fmt: skip
        _write_docs(scenario, stage, name, followers, dt=dt, horizon=horizon, tol=tol)
        files = sorted(p.relative_to(stage) for p in stage.iterdir() if p.is_file())
    moved = tuple(dataclasses.replace(f, generated=_relocated(f.generated, out))
                  for f in followers)  # fmt: skip
    return EmbeddedPackage(
        directory=out, scenario=scenario.name, name=name, dt_min=dt, horizon=float(horizon),
        tol=float(tol), followers=moved, files=tuple(out / f for f in files),
        fmus=tuple(dataclasses.replace(m, path=out / m.path.relative_to(stage)) for m in fmus),
    )  # fmt: skip


def _relocated(gen: GeneratedController, out: Path) -> GeneratedController:
    """``gen`` with its paths in ``out`` (it was generated in the staging directory)."""
    return dataclasses.replace(
        gen, directory=out, source=out / gen.source.name, header=out / gen.header.name,
        sizes_header=out / gen.sizes_header.name, manifest=out / gen.manifest.name,
    )  # fmt: skip


def _write_followers(sc: Scenario, stage: Path, *, dt: float, horizon: float, tol: float,
                     max_ctx_bytes: int):  # fmt: skip
    common = dict(_common(), scenario=sc.name)
    followers: list[EmbeddedFollower] = []
    kernels: dict[float, tuple[SoeKernel, float]] = {}
    for i in range(sc.n_followers):
        gen = generate_controller(sc, i, directory=stage)
        alpha = float(sc.followers[i].order)
        if alpha not in kernels:
            soe = soe_kernel(alpha, dt_min=dt, horizon=horizon, tol=tol)
            kernels[alpha] = (soe, _check_error(soe, dt))
        soe, check = kernels[alpha]
        h_text, c_text, mapping = _step_sources(sc, gen, soe, common)
        write_text(stage / f"{gen.prefix}step.h", h_text)
        write_text(stage / f"{gen.prefix}step.c", c_text)
        size = ctx_bytes(gen.sizes.n_ctrl_state, sc.n_state, soe.n_modes, gen.sizes)
        if size > max_ctx_bytes:  # the estimate left out the law's work vectors
            raise ResourceError("max_ctx_bytes", f"expected at most {max_ctx_bytes} bytes of "
                                f"context per follower, got {size} for {gen.follower}")  # fmt: skip
        followers.append(
            EmbeddedFollower(
                name=gen.follower, index=i, prefix=gen.prefix, macro=mapping["MACRO"],
                generated=gen, kernel=soe,
                ctx_bytes=size,
                check_error=check,
            )
        )  # fmt: skip
    return followers


def _write_docs(sc: Scenario, stage: Path, name: str, followers, *, dt: float, horizon: float,
                tol: float) -> None:  # fmt: skip
    """README.md and the package manifest."""
    common = dict(_common(), scenario=sc.name)
    names_f = [f.name for f in sc.followers]
    names_l = [ld.name for ld in sc.leaders]
    rows = []
    for f in followers:
        nb = in_neighbors(sc, f.index)
        rows.append(
            f"| {f.name} | `{f.prefix}` | {', '.join(names_f[j] for j in nb.followers) or '-'} | "
            f"{', '.join(names_l[k] for k in nb.leaders) or '-'} | {_num(f.kernel.alpha)} | "
            f"{f.generated.sizes.n_ctrl_state} | {f.kernel.n_modes} | "
            f"{f.kernel.bound:.2e} | {f.check_error:.2e} | {f.ctx_bytes} |"
        )
    first = followers[0]
    write_text(stage / "README.md", _template("README.md.in").substitute(
        common, name=name, umbrella=f"{name}.h", rows="\n".join(rows), dt=_num(dt),
        horizon=_num(horizon), tol=f"{tol:g}", check_time=_num(check_time(dt)), p=first.prefix,
        P=first.macro, follower=first.name, stability=_num(round(stability_limit(
            float(sc.followers[0].order)), 3)),
    ))  # fmt: skip
    manifest = {
        "scenario": sc.name, "scenario_hash": sc.hash, "name": name,
        "fodesign": common["fodesign_version"], "casadi": common["casadi_version"],
        "dt_min": dt, "horizon": horizon, "tol": tol,
        "followers": [
            {"name": f.name, "prefix": f.prefix, "alpha": f.kernel.alpha,
             "n_modes": f.kernel.n_modes, "kernel_error": f.kernel.bound,
             "check_error": f.check_error, "ctx_bytes": f.ctx_bytes,
             "n_ctrl_state": f.generated.sizes.n_ctrl_state,
             "function_hash": f.generated.function_hash}
            for f in followers
        ],
    }  # fmt: skip
    write_text(stage / f"{name}_manifest.json", json.dumps(manifest, indent=2) + "\n")
