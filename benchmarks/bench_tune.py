"""Tuner throughput and the fair comparison's wall time (issue 13), measured in one run.

::

    python benchmarks/bench_tune.py                      # throughput, then the quick section
    python benchmarks/bench_tune.py --section full       # the full section (30 seeds)
    python benchmarks/bench_tune.py --section none --budget 8

Prints

- **simulations per second of the tuner** through the campaign engine on a warm 1-worker and a
  warm 2-worker LocalCluster (``fodesign.tune.tune`` on ``repaired``, the same budget and
  tuning seeds in both), and their ratio;
- the **wall time of the fair-comparison section** (``fodesign.compare.fair.fair_comparison``
  on the report's scenarios with the ``quick`` or ``full`` options, tuning included), against
  the targets: under 5 minutes for ``quick`` (what ``fodesign report --quick`` runs), under 30
  minutes for ``full``, on 2 cores.
"""

from __future__ import annotations

import argparse
import os
import time


def _cluster(n: int):
    import distributed

    cluster = distributed.LocalCluster(n_workers=n, threads_per_worker=1, processes=True,
                                       dashboard_address=":0", silence_logs=40)  # fmt: skip
    client = distributed.Client(cluster)
    # warm the workers: imports and CasADi's first build are not tuner throughput
    client.run(lambda: __import__("fodesign").simulate(
        __import__("fodesign").load_scenario("repaired"), t_end=0.01, step=0.001))  # fmt: skip
    return cluster, client


def throughput(budget: int, horizon: float, controller: str) -> dict:
    """Simulations per second of :func:`fodesign.tune.tune` on 1 and 2 warm workers."""
    from fodesign.tune import tune

    out = {}
    for n in (1, 2):
        cluster, client = _cluster(n)
        try:
            t0 = time.perf_counter()
            res = tune("repaired", controller=controller, budget=budget, tuning_seeds=2,
                       t_end=horizon, client=client)  # fmt: skip
            wall = time.perf_counter() - t0
        finally:
            client.close()
            cluster.close()
        out[n] = {"wall": wall, "sims": res.simulations, "rate": res.simulations / wall,
                  "objective": (res.objective_initial, res.objective_final)}  # fmt: skip
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--budget", type=int, default=16, help="tuner budget (simulations)")
    ap.add_argument("--horizon", type=float, default=10.0, help="horizon of each run [s]")
    ap.add_argument("--controller", default="proposed", help="pid, type1 or proposed")
    ap.add_argument("--section", choices=["quick", "full", "none"], default="quick")
    ap.add_argument("--scenarios", default="repaired,moving", help="comma-separated")
    args = ap.parse_args()
    print(f"cores: {os.cpu_count()}; load average: {os.getloadavg()[0]:.2f}")
    res = throughput(args.budget, args.horizon, args.controller)
    for n, r in res.items():
        print(f"tuner, {n} worker(s): {r['sims']} simulations in {r['wall']:.1f} s = "
              f"{r['rate']:.2f} simulations/s (objective {r['objective'][0]:.4g} -> "
              f"{r['objective'][1]:.4g})")  # fmt: skip
    print(f"tuner speed-up 2 workers / 1 worker: {res[2]['rate'] / res[1]['rate']:.2f}x")
    if args.section == "none":
        return
    from fodesign.compare.fair import FULL, QUICK, fair_comparison

    opts = QUICK if args.section == "quick" else FULL
    scenarios = [s for s in args.scenarios.split(",") if s]
    t0 = time.perf_counter()
    fc = fair_comparison(scenarios, options=opts, workers=2, say=print)
    wall = time.perf_counter() - t0
    target = 300 if args.section == "quick" else 1800
    print(f"fair comparison ({args.section}: budget {opts.budget}, {opts.tuning_seeds} tuning "
          f"and {opts.evaluation_seeds} evaluation seeds, {', '.join(scenarios)}): "
          f"{wall:.1f} s wall (target < {target} s: "
          f"{'met' if wall < target else 'NOT met'}); load average "
          f"{os.getloadavg()[0]:.2f}")  # fmt: skip
    for t in fc.tests:
        print(f"  {t.scenario:>9} {t.metric:>22} proposed vs {t.against:>5}: "
              f"p = {t.p_value}, effect {t.effect}, {t.verdict}")  # fmt: skip


if __name__ == "__main__":
    main()
