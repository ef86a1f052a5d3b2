"""The standalone embedded C controller package (``fodesign codegen SCENARIO --out DIR``).

For every follower (prefix ``P``, e.g. ``fod_paper_f1_``) DIR holds CasADi's ``P law.c/.h``
and ``P sizes.h`` (:mod:`codegen.generate`) and the hand-written step layer rendered from
``codegen/templates/`` (``P step.h/.c``): a fixed-size ``P ctx`` owning the observer and the
adaptive states, the work vectors of the law and the bounded-memory fractional integrator
(:mod:`codegen.soe`), with ``P init``, ``P step``, ``P free``. No heap anywhere.
Plus an umbrella header, an example ``main.c`` (the scenario's network on toy plants), a
``bench.c`` printing ns per law evaluation and per step, a ``Makefile`` and a README.
"""

from __future__ import annotations

import json
import math
import os
from dataclasses import dataclass
from importlib import resources
from pathlib import Path
from string import Template

import casadi
import numpy as np

from codegen.generate import GeneratedController, _ident, _macro, generate_controller
from codegen.soe import SoeKernel, integrate_full, integrate_soe, soe_kernel
from fodesign.scenario.model import Scenario
from fodesign.symbolic.controller import in_neighbors

#: Defaults of the memory kernel: relative error and the time over which it holds.
DEFAULT_TOL = 1e-6
DEFAULT_HORIZON = 1.0e4
#: Length of the D^alpha x = -x check written into the README (seconds of simulated time).
CHECK_TIME = 10.0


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


def _template(name: str) -> Template:
    text = resources.files("codegen").joinpath("templates", name).read_text(encoding="utf-8")
    return Template(text)


def _num(x: float) -> str:
    """A C double literal that reads back exactly."""
    x = float(x)
    if not math.isfinite(x):
        raise ValueError(f"value: expected a finite number, got {x!r}")
    r = repr(x)
    return r if any(ch in r for ch in ".en") else r + ".0"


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


def _check_error(soe: SoeKernel, dt: float) -> float:
    n = int(round(CHECK_TIME / dt))
    full = integrate_full(soe.alpha, lambda k, x: -x, [1.0], dt, n)
    fast = integrate_soe(soe, lambda k, x: -x, [1.0], dt, n)
    return float(np.max(np.abs(full - fast)))


def _step_sources(sc: Scenario, gen: GeneratedController, soe: SoeKernel, common: dict):
    i = gen.index
    nb = in_neighbors(sc, i)
    c = sc.controller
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
        kernel_err=_num(soe.max_rel_error),
        len_obs_neighbors=str(max(1, n * len(nb.followers))),
        len_leaders=str(max(1, n * len(nb.leaders))),
        neighbor_list=", ".join(sc.followers[j].name for j in nb.followers) or "none (unused)",
        leader_list=", ".join(sc.leaders[k].name for k in nb.leaders) or "none (unused)",
        rates=_table(soe.rates),
        weights=_table(soe.weights),
        inv_gamma_a1=_num(1.0 / math.gamma(fol.order + 1.0)),
        weight_sum=_num(math.fsum(soe.weights)),
        obs0=", ".join(_num(v) for v in fol.observer_initial),
        beta0=_num(c.initial_beta),
        mu0=_num(c.initial_mu),
        n_hat0=_num(c.initial_n_hat),
        m_hat0=_num(c.initial_m_hat),
        xi0=_num(c.initial_xi),
    )
    return (
        _template("step.h.in").substitute(mapping),
        _template("step.c.in").substitute(mapping),
        mapping,
    )


def _offsets(sizes) -> tuple[str, str]:
    offs, acc = [], 0
    for s in sizes:
        offs.append(acc)
        acc += s
    return ", ".join(map(str, offs)), ", ".join(map(str, sizes))


def _main_blocks(sc: Scenario, followers: list[EmbeddedFollower]) -> dict[str, str]:
    contexts, init, body, report = [], [], [], []
    for f in followers:
        p, m, i = f.prefix, f.macro, f.index
        nb = in_neighbors(sc, i)
        contexts.append(f"static {p}ctx ctx_{i}; /* {f.name} */\n"
                        f"static {p}inputs in_{i};\nstatic {p}outputs out_{i};")  # fmt: skip
        init.append(
            f"  status = {p}init(&ctx_{i}, 0);\n"
            f"  if (status != {m}_OK) {{\n"
            f'    printf("{f.name}: init returned %d\\n", status);\n'
            f"    return 1;\n  }}\n"
            f"  for (k = 0; k < N; ++k) obs[{i}][k] = {p}observer(&ctx_{i})[k];"
        )
        copy = [f"      in_{i}.s[k] = s[{i}][k];"]
        copy += [f"      in_{i}.obs_neighbors[{mm} * N + k] = obs[{j}][k];"
                 for mm, j in enumerate(nb.followers)]  # fmt: skip
        copy += [f"      in_{i}.leaders[{mm} * N + k] = v[{kk}][k];"
                 for mm, kk in enumerate(nb.leaders)]  # fmt: skip
        body.append(
            f"    /* {f.name} hears "
            f"{', '.join([sc.followers[j].name for j in nb.followers] + [sc.leaders[k].name for k in nb.leaders]) or 'nobody'} */\n"  # noqa: E501
            "    for (k = 0; k < N; ++k) {\n" + "\n".join(copy) + "\n    }\n"
            f"    status = {p}step(&ctx_{i}, &in_{i}, &out_{i}, DT);\n"
            f"    if (status != {m}_OK) failures += 1;\n"
            f"    for (k = 0; k < N; ++k) {{\n"
            f"      u[{i}][k] = out_{i}.u[k];\n      obs_next[{i}][k] = out_{i}.obs[k];\n    }}"
        )
        report.append(
            f'  printf("{f.name}: beta %.6g mu %.6g N %.6g M %.6g\\n", {p}state(&ctx_{i})[N], '
            f"{p}state(&ctx_{i})[N + 1], {p}state(&ctx_{i})[N + 2], {p}state(&ctx_{i})[N + 3]);"
        )
    init.append(
        "  for (i = 0; i < Q; ++i) {\n"
        "    for (k = 0; k < N; ++k) err0 = fmax(err0, fabs(s[i][k] - obs[i][k]));\n  }"
    )
    return {
        "contexts": "\n".join(contexts),
        "init": "\n".join(init),
        "body": "\n".join(body),
        "report": "\n".join(report),
    }


def _write(path: Path, text: str) -> Path:
    tmp = path.with_name(f".{path.name}.tmp")
    tmp.write_text(text, encoding="utf-8")
    os.replace(tmp, path)
    return path


def write_embedded(
    scenario: Scenario,
    out: str | os.PathLike,
    *,
    dt_min: float | None = None,
    horizon: float = DEFAULT_HORIZON,
    tol: float = DEFAULT_TOL,
    example_steps: int = 2000,
    bench_repeats: int = 50_000,
) -> EmbeddedPackage:
    """Write the embedded controller package of every follower into ``out``.

    Parameters
    ----------
    scenario : Scenario
    out : path
        Directory (created if missing; files of the same names are replaced).
    dt_min : float, optional
        Smallest control period; default ``scenario.simulation.step``. ``P step`` rejects a
        shorter ``dt`` (``P_EDT``), because the memory kernel is fitted from ``dt_min`` on.
    horizon : float
        Time over which the kernel error bound ``tol`` holds (default 1e4 s).
    tol : float
        Relative error of the memory kernel (default 1e-8).
    example_steps, bench_repeats : int
        Steps of the example run and repetitions of the benchmark.

    Returns
    -------
    EmbeddedPackage
    """
    dt = float(scenario.simulation.step if dt_min is None else dt_min)
    for name, v in (("example_steps", example_steps), ("bench_repeats", bench_repeats)):
        if isinstance(v, bool) or not isinstance(v, int) or v < 1:
            raise ValueError(f"{name}: expected a positive integer, got {v!r}")
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    from fodesign import __version__

    name = f"fod_{_ident(scenario.name)}"
    common = {
        "scenario": scenario.name,
        "fodesign_version": __version__,
        "casadi_version": casadi.__version__,
    }
    files: list[Path] = []
    followers: list[EmbeddedFollower] = []
    kernels: dict[float, tuple[SoeKernel, float]] = {}
    for i in range(scenario.n_followers):
        gen = generate_controller(scenario, i, directory=out)
        files += [gen.source, gen.header, gen.sizes_header, gen.manifest]
        alpha = float(scenario.followers[i].order)
        if alpha not in kernels:
            soe = soe_kernel(alpha, dt_min=dt, horizon=horizon, tol=tol)
            kernels[alpha] = (soe, _check_error(soe, dt))
        soe, check = kernels[alpha]
        h_text, c_text, mapping = _step_sources(scenario, gen, soe, common)
        files.append(_write(out / f"{gen.prefix}step.h", h_text))
        files.append(_write(out / f"{gen.prefix}step.c", c_text))
        nx = gen.sizes.n_ctrl_state
        followers.append(
            EmbeddedFollower(
                name=gen.follower, index=i, prefix=gen.prefix, macro=mapping["MACRO"],
                generated=gen, kernel=soe,
                ctx_bytes=ctx_bytes(nx, scenario.n_state, soe.n_modes, gen.sizes),
                check_error=check,
            )
        )  # fmt: skip

    umbrella = f"{name}.h"
    guard = name.upper()
    includes = "\n".join(f'#include "{f.prefix}step.h" /* {f.name} */' for f in followers)
    files.append(_write(out / umbrella, (
        f"/* All embedded controllers of scenario {scenario.name}; generated by fodesign "
        f"{__version__}. */\n#ifndef {guard}_H\n#define {guard}_H\n\n{includes}\n\n"
        f"#endif /* {guard}_H */\n"
    )))  # fmt: skip

    blocks = _main_blocks(scenario, followers)
    s0 = ", ".join("{" + ", ".join(_num(v) for v in f.initial) + "}" for f in scenario.followers)
    v0 = ", ".join("{" + ", ".join(_num(v) for v in ld.initial) + "}" for ld in scenario.leaders)
    files.append(_write(out / "main.c", _template("main.c.in").substitute(
        common, umbrella=umbrella, n_state=scenario.n_state, n_followers=scenario.n_followers,
        n_leaders=scenario.n_leaders, dt=_num(dt), steps=example_steps, s0=s0, v0=v0, **blocks,
    )))  # fmt: skip

    bench_fns, bench_calls = [], []
    for f in followers:
        in_off, in_len = _offsets(f.generated.sizes.input_sizes)
        out_off, out_len = _offsets(f.generated.sizes.output_sizes)
        bench_fns.append(_template("bench_follower.c.in").substitute(
            prefix=f.prefix, MACRO=f.macro, in_offsets=in_off, in_sizes=in_len,
            out_offsets=out_off, out_sizes=out_len,
        ))  # fmt: skip
        bench_calls.append(f"  failures += bench_{f.prefix}();")
    files.append(_write(out / "bench.c", _template("bench.c.in").substitute(
        common, umbrella=umbrella, repeats=bench_repeats, functions="\n".join(bench_fns),
        law_includes="\n".join(f'#include "{f.prefix}law.h"' for f in followers),
        calls="\n".join(bench_calls),
    )))  # fmt: skip

    objs = " ".join(f"{f.prefix}law.o {f.prefix}step.o" for f in followers)
    headers = " ".join(
        [umbrella] + [f"{f.prefix}{x}.h" for f in followers for x in ("law", "sizes", "step")]
    )
    files.append(_write(out / "Makefile", _template("Makefile.in").substitute(
        common, name=name, objs=objs, headers=headers,
    )))  # fmt: skip

    rows = "\n".join(
        f"| {f.name} | `{f.prefix}` | "
        f"{', '.join(scenario.followers[j].name for j in in_neighbors(scenario, f.index).followers) or '-'} | "  # noqa: E501
        f"{', '.join(scenario.leaders[k].name for k in in_neighbors(scenario, f.index).leaders) or '-'} | "  # noqa: E501
        f"{_num(f.kernel.alpha)} | {f.generated.sizes.n_ctrl_state} | {f.kernel.n_modes} | "
        f"{f.kernel.max_rel_error:.2e} | {f.check_error:.2e} | {f.ctx_bytes} |"
        for f in followers
    )
    first = followers[0]
    files.append(_write(out / "README.md", _template("README.md.in").substitute(
        common, name=name, umbrella=umbrella, rows=rows, dt=_num(dt), horizon=_num(horizon),
        tol=f"{tol:g}", check_time=_num(CHECK_TIME), p=first.prefix, P=first.macro,
        follower=first.name,
    )))  # fmt: skip

    manifest = {
        "scenario": scenario.name,
        "scenario_hash": scenario.hash,
        "name": name,
        "fodesign": __version__,
        "casadi": casadi.__version__,
        "dt_min": dt,
        "horizon": horizon,
        "tol": tol,
        "followers": [
            {"name": f.name, "prefix": f.prefix, "alpha": f.kernel.alpha,
             "n_modes": f.kernel.n_modes, "kernel_error": f.kernel.max_rel_error,
             "check_error": f.check_error, "ctx_bytes": f.ctx_bytes,
             "n_ctrl_state": f.generated.sizes.n_ctrl_state,
             "function_hash": f.generated.function_hash}
            for f in followers
        ],  # fmt: skip
    }
    files.append(_write(out / f"{name}_manifest.json", json.dumps(manifest, indent=2) + "\n"))
    return EmbeddedPackage(
        directory=out, scenario=scenario.name, name=name, dt_min=dt, horizon=float(horizon),
        tol=float(tol), followers=tuple(followers), files=tuple(files),
    )  # fmt: skip
