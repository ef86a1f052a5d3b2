"""Symbolic model costs: per-follower instruction counts and network build times.

Run: ``python benchmarks/bench_symbolic.py [--quick]``. Prints measured numbers and their ratio to
the goals (network build for Q = 100 in <= 2 s, Q = 1000 in <= 20 s); not a test.
"""

from __future__ import annotations

import argparse
import time

import casadi as ca
import numpy as np

import fodesign
from fodesign.scenario.synthetic import scaled_scenario
from fodesign.symbolic import (
    basis_function,
    build_network,
    controller_law,
    follower_controller,
    follower_plant,
)

GOALS = {100: 2.0, 1000: 20.0}


def timed(fn, *args, **kwargs):
    t0 = time.perf_counter()
    out = fn(*args, **kwargs)
    return out, time.perf_counter() - t0


def eval_time(f: ca.Function, args, repeats: int) -> float:
    args = [ca.DM(a) for a in args]  # numpy -> DM conversion is the caller's, not the model's
    f(*args)
    t0 = time.perf_counter()
    for _ in range(repeats):
        f(*args)
    return (time.perf_counter() - t0) / repeats


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--quick", action="store_true", help="skip Q = 1000")
    opts = parser.parse_args()

    sc = fodesign.load_scenario("paper")
    print("paper scenario: per-follower Function.n_instructions()")
    law = controller_law(sc)
    for i, f in enumerate(sc.followers):
        c = follower_controller(sc, i, law=law)
        p = follower_plant(sc, i)
        print(f"  {f.name}: controller {c.n_instructions():5d}   plant {p.n_instructions():4d}")
    print(f"  shared controller_law {law.n_instructions()}, "
          f"fuzzy basis {basis_function(sc.fuzzy).n_instructions()} "
          f"({sc.fuzzy.n_rules} {sc.fuzzy.rule_base} rules)")  # fmt: skip

    sizes = [5, 100] if opts.quick else [5, 100, 1000]
    print("\nnetwork build (synthetic scenarios cycling the paper's followers)")
    cols = [
        ("Q", 5), ("states", 7), ("scenario s", 10), ("build s", 8), ("goal", 5), ("ratio", 6),
        ("jac s", 7), ("expand s", 8), ("rhs eval ms", 11), ("jac eval ms", 11),
    ]  # fmt: skip
    print(" ".join(f"{name:>{w}}" for name, w in cols))
    for q in sizes:
        scen, t_scen = timed(scaled_scenario, q, seed=0) if q != 5 else (sc, 0.0)
        model, t_build = timed(build_network, scen)
        _, t_jac = timed(lambda m: m.jac_y, model)
        _, t_exp = timed(build_network, scen, expand=True)
        y = model.y0
        args = (0.5, y, y, np.zeros_like(y))
        reps = max(3, 2000 // q)
        t_rhs = eval_time(model.rhs, args, reps)
        t_j = eval_time(model.jac_y, args, max(2, reps // 20))
        goal = GOALS.get(q)
        ratio = f"{t_build / goal:6.3f}" if goal else f"{'':6}"
        print(f"{q:5d} {model.layout.size:7d} {t_scen:10.2f} {t_build:8.3f} "
              f"{goal if goal else '':>5} {ratio} {t_jac:7.3f} {t_exp:8.3f} "
              f"{1e3 * t_rhs:11.3f} {1e3 * t_j:11.3f}")  # fmt: skip
    print("\nbuild = build_network (rhs, open plant model, g, delays); jac = first use of jac_y;")
    print("expand = build_network(expand=True); ratio = build / goal (< 1 meets the goal).")


if __name__ == "__main__":
    main()
