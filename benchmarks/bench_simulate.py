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

Prints: the symbolic path's wall time and its split (inside the CasADi right-hand side vs the
solver), the per-follower callable path (follower_controller wrapped with casadi_controller:
the interface a compiled C controller goes through) and, when ``codegen`` is importable, the
compiled-C path and the symbolic / C wall-time ratio.
"""

from __future__ import annotations

import argparse
import copy
import os
import sys
import time
from pathlib import Path

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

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


def run(label, scenario, **kw):
    t0 = time.perf_counter()
    tr = fodesign.simulate(scenario, **kw)
    total = time.perf_counter() - t0
    st = tr.options["solver_stats"]
    status = "finite" if tr.blowup is None else tr.blowup.message
    print(f"{label:34s} solver {tr.wall_time:7.2f} s  total {total:7.2f} s  "
          f"({tr.wall_time / max(st['steps'], 1) * 1e6:6.1f} us/step, {st['f_evals']} f evals) "
          f"{status}")
    return tr


def split_solver_time(sc, model, t_end, h) -> None:
    """The same solver run with a constant f: history sums alone, then with the delay buffers."""
    from fodesign.fde import solve
    from fodesign.simulate import _network_companions

    y0, alpha = np.asarray(model.y0), np.asarray(model.alpha)
    const = np.zeros(len(y0))
    t0 = time.perf_counter()
    solve(lambda t, y: const, y0, alpha, t_end, h)
    t_hist = time.perf_counter() - t0
    delay, window, g = _network_companions(model)
    t0 = time.perf_counter()
    solve(lambda t, y, yd, z: const, y0, alpha, t_end, h, delay=delay, window=window, g=g,
          window_policy=sc.simulation.window_policy)
    t_aux = time.perf_counter() - t0
    print(f"  same solver with a constant f: history sums {t_hist:.2f} s; with the delay "
          f"buffers (y(t-d), running integral, g) {t_aux:.2f} s")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--t-end", type=float, default=50.0)
    ap.add_argument("--step", type=float, default=1e-3)
    ap.add_argument("--callables-t-end", type=float, default=5.0,
                    help="horizon of the (slower) per-follower callable path")
    ap.add_argument("--trapezoid", action="store_true", help="also time method='trapezoid'")
    args = ap.parse_args()
    print(f"OPENBLAS_NUM_THREADS={os.environ.get('OPENBLAS_NUM_THREADS')}")
    sc = benign_scenario(args.t_end, args.step)
    from fodesign.simulate import _Buffered, casadi_controller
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
    tr = run(f"symbolic pece T={args.t_end:g}", sc)
    evals = tr.options["solver_stats"]["f_evals"]
    print(f"  ~{per_call * evals:.2f} s of it inside the CasADi rhs ({evals} calls), the rest is "
          "the solver (history sums, delay interpolation, distributed-delay integral)")
    print(f"  final max containment error {tr.containment_error[-1].max():.3g}, "
          f"max |u| {np.abs(tr.controls).max():.3g}")
    split_solver_time(sc, model, args.t_end, args.step)
    if args.trapezoid:
        run(f"symbolic trapezoid T={args.t_end:g}", sc, method="trapezoid")

    tc = args.callables_t_end
    ctrls = [casadi_controller(follower_controller(sc, i)) for i in range(sc.n_followers)]
    ts = run(f"symbolic pece T={tc:g}", sc, t_end=tc)
    tcb = run(f"callables pece T={tc:g}", sc, t_end=tc, controller=ctrls)
    print(f"  callables / symbolic wall time: {tcb.wall_time / ts.wall_time:.2f}; "
          f"max |difference| {np.abs(tcb.y - ts.y).max():.2e}")
    sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # the repo's codegen package
    try:
        import codegen  # noqa: F401
    except ImportError:
        print("compiled C controller: codegen not importable, skipped")
        return
    try:
        tcc = run(f"C controller pece T={tc:g}", sc, t_end=tc, controller="c")
    except Exception as exc:  # report, do not hide, a broken codegen
        print(f"compiled C controller failed: {type(exc).__name__}: {exc}")
        return
    print(f"  symbolic / C wall-time ratio: {ts.wall_time / tcc.wall_time:.2f}; "
          f"max |C - symbolic| {np.abs(tcc.y - ts.y).max():.2e}")


if __name__ == "__main__":
    main()
