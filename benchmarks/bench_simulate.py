"""Benchmark of fodesign.simulate (run on demand; prints measured numbers, asserts nothing).

    python benchmarks/bench_simulate.py                  # T = 50 s, h = 1e-3, pece
    python benchmarks/bench_simulate.py --t-end 10 --trapezoid

The paper scenario escapes at t ~ 0.33 s (README of the simulator / report), so the full
horizon is measured on a *benign* variant built in memory: the paper's five followers (same A,
nonlinearities, delays, uncertainties and the fault window [20, 40] s), topology, fuzzy sets and
controller constants, but leaders that stay near the origin (a damped fractional oscillator
instead of the Lorenz system) and small initial states, so that e^{s1}, s1^2, s1^3 of the
followers stay moderate. The closed loop has the same 206 states and the same CasADi graph
sizes as the paper's.

Prints: the symbolic path's wall time (median of ``--repeat`` runs, with the CPU time: the
machine is shared, and wall minus CPU is time spent waiting for a core) and its split by part,
measured in the same run: the history sums alone (the same solver with a constant f), the delay
buffers on top (sampling d(t), tau(t) on the grid, y(t-d) lookups, running integral of g and
the g calls), the CasADi right-hand side (calls x the per-call time) and the rest (time loop,
PECE arithmetic).  Then the per-follower callable path (follower_controller wrapped with
casadi_controller: the keyword interface) and, when ``codegen`` is importable, the compiled-C
path (its flat fast path, fodesign.simulation.flat) against the symbolic one: the cost of one
right-hand-side evaluation of each, then ``--c-repeat`` alternated runs at ``--callables-t-end``
and ``--t-end`` with the symbolic / C wall-time ratio (of the medians and of the minima).
The fodesign and codegen of this tree are measured (not an installed copy).

For reference (not measured here): before the delay terms were precomputed on the grid and the
FFT squares moved to reused scratch arrays, the 50 s run took 17-19 s in the solver (history
sums 3-4 s, delay buffers +8-13 s); the trajectories are bit-for-bit the same.
"""

from __future__ import annotations

import argparse
import copy
import os
import sys
import time
from pathlib import Path

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))  # this tree's fodesign and codegen, not an installed copy

import numpy as np  # noqa: E402

import fodesign  # noqa: E402
from fodesign.scenario.load import parse_yaml, scenario_from_data, scenario_text  # noqa: E402

LEADERS = [
    {"name": "L6", "dynamics": ["0.5*v2", "-0.5*v1 - 0.1*v2", "-0.2*v3"],
     "initial": [1.0, 0.0, 0.5]},
    {"name": "L7", "dynamics": ["0.5*v2", "-0.5*v1 - 0.1*v2", "-0.2*v3"],
     "initial": [-0.5, 0.5, -0.5]},
]  # fmt: skip


def benign_scenario(t_end: float = 50.0, step: float = 1e-3):
    """The paper's network with bounded, slow leaders and small initial states (see above)."""
    text, origin = scenario_text("paper")
    data = copy.deepcopy(parse_yaml(text, origin))
    data["name"] = "paper_benign"
    data["leaders"] = copy.deepcopy(LEADERS)
    data.pop("parameters", None)
    for f in data["followers"]:
        f["initial"] = [0.2 * float(x) / max(1.0, abs(float(x))) for x in f["initial"]]
    data["simulation"] = dict(data["simulation"], t_end=t_end, step=step)
    import yaml

    return scenario_from_data(data, source=yaml.safe_dump(data, sort_keys=False))


def clock(fn):
    """(wall, cpu, result) of one call."""
    w, c = time.perf_counter(), time.process_time()
    out = fn()
    return time.perf_counter() - w, time.process_time() - c, out


def run(label, scenario, repeat=1, **kw):
    walls, cpus, totals = [], [], []
    for _ in range(repeat):
        c0 = time.process_time()
        total, _, tr = clock(lambda: fodesign.simulate(scenario, **kw))
        walls.append(tr.wall_time)
        cpus.append(time.process_time() - c0)
        totals.append(total)
    st = tr.options.solver_stats.as_dict()
    status = "finite" if tr.blowup is None else tr.blowup.message
    wall = float(np.median(walls))
    more = (
        (
            f" (median of {repeat}: solver min {min(walls):.2f} max {max(walls):.2f}; "
            f"whole simulate cpu {np.median(cpus):.2f} s)"
        )
        if repeat > 1
        else ""
    )
    print(
        f"{label:34s} solver {wall:7.2f} s  total {np.median(totals):7.2f} s  "
        f"({wall / max(st['steps'], 1) * 1e6:6.1f} us/step, {st['f_evals']} f evals) "
        f"{status}{more}"
    )
    if "newton_iterations" in st:  # implicit: where its extra cost per step comes from
        n = max(st["steps"], 1)
        print(
            f"  Newton sweeps {st['newton_iterations'] / n:.2f}/step, Jacobian refreshes "
            f"{st['jacobian_evals']}, steps solved twice (some d < 3h) {st['delay_resolves']}, "
            f"failures {st['newton_failures']}"
        )
    return tr, wall


def split_solver_time(sc, model, t_end, h, solver_wall, rhs_time, repeat=1) -> None:
    """The same solver with a constant f: history sums alone, then with the delay buffers."""
    from fodesign.fde import solve
    from fodesign.fde.delay_samples import sample
    from fodesign.fde.solve import _steps
    from fodesign.simulation.loops import _network_companions

    y0, alpha = np.asarray(model.y0), np.asarray(model.alpha)
    const = np.zeros(len(y0))
    delay, window, g = _network_companions(model)
    n_rows = _steps(t_end, h) + 1
    hist, aux, samp = [], [], []
    for _ in range(repeat):
        hist.append(clock(lambda: solve(lambda t, y: const, y0, alpha, t_end, h))[:2])
        aux.append(
            clock(
                lambda: solve(
                    lambda t, y, yd, z: const,
                    y0,
                    alpha,
                    t_end,
                    h,
                    delay=delay,
                    window=window,
                    g=g,
                    window_policy=sc.simulation.window_policy,
                )
            )[:2]
        )
        samp.append(
            clock(
                lambda: (
                    sample(delay, h, n_rows, len(y0), "delay"),
                    sample(window, h, n_rows, len(y0), "window", sc.simulation.window_policy),
                )
            )[0]
        )
    t_hist = float(np.median([w for w, _ in hist]))
    t_aux = float(np.median([w for w, _ in aux])) - t_hist
    rest = solver_wall - t_hist - t_aux - rhs_time
    print(
        f"  same solver with a constant f: history sums {t_hist:.2f} s (cpu "
        f"{np.median([c for _, c in hist]):.2f}); with the delay buffers (y(t-d), running "
        f"integral, g) {t_hist + t_aux:.2f} s (cpu {np.median([c for _, c in aux]):.2f})"
    )
    print(
        f"  per part of the {solver_wall:.2f} s: history sums {t_hist:.2f} | delay buffers "
        f"{t_aux:.2f} (of which sampling d, tau on the grid "
        f"{np.median(samp):.3f}) | CasADi rhs ~{rhs_time:.2f} | "
        f"rest (loop, PECE, f wrapper) {rest:.2f}"
    )


def rhs_costs(sc, calls: int = 10000, rounds: int = 5) -> None:
    """Per-evaluation cost of the two right-hand sides, the only part of the solver that differs."""
    from codegen import compile_controllers
    from fodesign.simulation.loops import callable_loop, symbolic_loop
    from fodesign.symbolic import build_network

    model = build_network(sc, expand=True)
    loops = {
        "symbolic": symbolic_loop(sc, model, "pece"),
        "C (flat path)": callable_loop(sc, model, compile_controllers(sc), None),
    }
    y = np.asarray(model.y0) + 0.01
    z = np.zeros_like(y)
    cost: dict[str, list[float]] = {name: [] for name in loops}
    for _ in range(rounds):  # alternated rounds, best of each: the machine is shared
        for name, loop in loops.items():
            t0 = time.perf_counter()
            for _ in range(calls):
                loop.f(0.1, y, y, z)
            cost[name].append((time.perf_counter() - t0) / calls)
    print(
        f"right-hand side per evaluation (best of {rounds} alternated rounds): "
        + ", ".join(f"{k} {min(v) * 1e6:.1f} us" for k, v in cost.items())
    )


def compare_c(sc, t_end: float, repeat: int) -> None:
    """Symbolic and compiled-C runs alternated (the machine is shared); medians and ratio."""
    from codegen import compile_controllers
    from fodesign.simulation import Callables

    # compiled and loaded outside the timing, wired in as the CLI does for --controller c
    ctrl = {
        "symbolic": "symbolic",
        "c": Callables(compile_controllers(sc), name="c", proposed_law=True),
    }
    walls: dict[str, list[float]] = {"symbolic": [], "c": []}
    totals: dict[str, list[float]] = {"symbolic": [], "c": []}
    runs = {}
    for _ in range(repeat):
        for kind in walls:
            total, _, runs[kind] = clock(
                lambda kind=kind: fodesign.simulate(sc, controller=ctrl[kind], t_end=t_end)
            )
            walls[kind].append(runs[kind].wall_time)
            totals[kind].append(total)
    ws, wc = (float(np.median(walls[k])) for k in walls)
    ms, mc = (min(walls[k]) for k in walls)
    ts, tc = (float(np.median(totals[k])) for k in totals)
    print(
        f"symbolic vs C controller pece T={t_end:g} ({repeat} runs each, alternated): "
        f"solver median {ws:.2f} s vs {wc:.2f} s (min {ms:.2f} vs {mc:.2f}), "
        f"whole simulate {ts:.2f} s vs {tc:.2f} s"
    )
    print(
        f"  symbolic / C wall-time ratio: {ws / wc:.2f} (of the minima {ms / mc:.2f}, whole "
        f"simulate {ts / tc:.2f}); max |C - symbolic| "
        f"{np.abs(runs['c'].y - runs['symbolic'].y).max():.2e}"
    )


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--t-end", type=float, default=50.0)
    ap.add_argument("--step", type=float, default=1e-3)
    ap.add_argument(
        "--callables-t-end",
        type=float,
        default=5.0,
        help="horizon of the (slower) per-follower callable path",
    )
    ap.add_argument("--trapezoid", action="store_true", help="also time method='trapezoid'")
    ap.add_argument(
        "--repeat", type=int, default=3, help="runs of the main measurement (medians are printed)"
    )
    ap.add_argument(
        "--c-repeat", type=int, default=5, help="alternated symbolic / C run pairs per horizon"
    )
    args = ap.parse_args()
    print(
        f"OPENBLAS_NUM_THREADS={os.environ.get('OPENBLAS_NUM_THREADS')}; "
        f"fodesign from {Path(fodesign.__file__).parent}"
    )
    sc = benign_scenario(args.t_end, args.step)
    from fodesign.simulation import casadi_controller
    from fodesign.simulation.casadi_call import Buffered as _Buffered
    from fodesign.symbolic import build_network, follower_controller

    model = build_network(sc, expand=True)
    y = np.asarray(model.y0)
    rhs = _Buffered(model.rhs)
    n = 20000
    t0 = time.perf_counter()
    for _ in range(n):
        rhs(0.0, y, y, y)
    per_call = (time.perf_counter() - t0) / n
    print(f"network rhs ({model.layout.size} states): {per_call * 1e6:.1f} us per buffered call")

    fodesign.simulate(sc, t_end=0.01)  # warm-up
    tr, wall = run(f"symbolic pece T={args.t_end:g}", sc, repeat=args.repeat)
    evals = tr.options.solver_stats.f_evals
    print(
        f"  ~{per_call * evals:.2f} s of it inside the CasADi rhs ({evals} calls), the rest is "
        "the solver (history sums, delay interpolation, distributed-delay integral)"
    )
    print(
        f"  final max containment error {tr.containment_error[-1].max():.3g}, "
        f"max |u| {np.abs(tr.controls).max():.3g}"
    )
    split_solver_time(sc, model, args.t_end, args.step, wall, per_call * evals, args.repeat)
    if args.trapezoid:
        run(f"symbolic trapezoid T={args.t_end:g}", sc, method="trapezoid")

    tc = args.callables_t_end
    ctrls = [casadi_controller(follower_controller(sc, i)) for i in range(sc.n_followers)]
    ts, _ = run(f"symbolic pece T={tc:g}", sc, t_end=tc)
    tcb, _ = run(f"callables pece T={tc:g}", sc, t_end=tc, controller=ctrls)
    print(
        f"  callables / symbolic wall time: {tcb.wall_time / ts.wall_time:.2f}; "
        f"max |difference| {np.abs(tcb.y - ts.y).max():.2e}"
    )
    try:
        import codegen  # noqa: F401
    except ImportError:
        print("compiled C controller: codegen not importable, skipped")
        return
    try:
        rhs_costs(sc)
        for horizon in sorted({tc, args.t_end}):
            compare_c(sc, horizon, args.c_repeat)
    except Exception as exc:  # report, do not hide, a broken codegen
        print(f"compiled C controller failed: {type(exc).__name__}: {exc}")


if __name__ == "__main__":
    main()
