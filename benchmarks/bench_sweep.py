"""Campaign engine speed: 2 workers vs 1, scheduler overhead per case, per-case set-up share.

Prints ratios measured in one run (targets of issue 12: speed-up >= 1.7 on 2 cores, scheduler
overhead < 5 % of a case's simulation time, set-up < 10 % of a T = 5 s case)::

    python benchmarks/bench_sweep.py                 # 40 cases of repaired, T = 5 s
    python benchmarks/bench_sweep.py --cases 8 --t-end 1   # reduced

Definitions
-----------
speed-up
    Wall time of the campaign on a warm 1-worker LocalCluster over that on a warm 2-worker one
    (workers started and their imports done before the clock starts; per-case files written).
scheduler overhead per case
    ``(wall * workers - sum(case wall)) / cases``: the time a worker is not inside
    :func:`fodesign.sweep.worker.run_case`, relative to a case's solver time.
set-up share
    In one warm process: validating the case's scenario variant plus building its closed loop
    (``simulate`` over a single step, which is set-up plus one step), over the case's wall time.
"""

from __future__ import annotations

import argparse
import copy
import os
import statistics
import tempfile
import textwrap
import time
from pathlib import Path

import fodesign
from fodesign.scenario.load import scenario_from_data
from fodesign.sweep import campaign_from_data, jobs, run
from fodesign.sweep.draw import apply, parsed_base
from fodesign.sweep.worker import run_case

CAMPAIGN = """
name: bench
base: repaired
t_end: {t_end}
step: 0.001
seed: 1
cases: {cases}
vary:
  followers.*.initial: {{uniform: [[-3, -3, 0], [3, 3, 12]]}}
  followers.*.faults.0.start: {{uniform: [{a}, {b}]}}
  followers.*.faults.0.end: {{uniform: [{c}, {d}]}}
  followers.*.faults.0.effectiveness: {{uniform: [0.4, 1.0]}}
"""


def _warm() -> None:
    import fodesign as f

    f.simulate(f.load_scenario("repaired"), t_end=0.01, step=0.001)


def campaign(cases: int, t_end: float):
    text = CAMPAIGN.format(t_end=t_end, cases=cases, a=0.4 * t_end, b=0.5 * t_end,
                           c=0.7 * t_end, d=0.8 * t_end)  # fmt: skip
    from fodesign.scenario.load import parse_yaml

    return campaign_from_data(parse_yaml(textwrap.dedent(text)))


def timed_run(camp, workers: int) -> tuple[float, object]:
    from distributed import Client, LocalCluster

    with LocalCluster(n_workers=workers, threads_per_worker=1, processes=True,
                      dashboard_address=":0", silence_logs=40) as cluster, \
            Client(cluster) as client:  # fmt: skip
        client.run(_warm)
        with tempfile.TemporaryDirectory() as tmp:
            t0 = time.perf_counter()
            df = run(camp, client=client, out=Path(tmp) / "out", progress=False, summary=False)
            wall = time.perf_counter() - t0
    return wall, df


def setup_share(camp, n: int = 5) -> tuple[float, float, float]:
    """Mean (validate, build + one step, whole case) seconds over ``n`` cases, in-process."""
    _warm()
    val, build, case = [], [], []
    for job in jobs(camp, list(range(n))):
        t0 = time.perf_counter()
        sc = scenario_from_data(apply(copy.deepcopy(parsed_base(job.options.base_text)),
                                      job.assignments))  # fmt: skip
        t1 = time.perf_counter()
        fodesign.simulate(sc, t_end=camp.step, step=camp.step)
        t2 = time.perf_counter()
        row = run_case(job)
        val.append(t1 - t0)
        build.append(t2 - t1)
        case.append(row["wall_s"])
    return statistics.mean(val), statistics.mean(build), statistics.mean(case)


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--cases", type=int, default=40)
    p.add_argument("--t-end", type=float, default=5.0)
    args = p.parse_args()
    camp = campaign(args.cases, args.t_end)
    print(f"campaign: {camp.n_cases} cases of repaired, T = {camp.t_end:g} s, h = "
          f"{camp.step:g} s")  # fmt: skip

    val, build, case = setup_share(camp)
    print(f"set-up per case (warm process): validate {val * 1e3:.1f} ms + build and one step "
          f"{build * 1e3:.1f} ms of a {case:.3f} s case = {(val + build) / case:.1%} "
          "(target < 10 %)")  # fmt: skip

    results = {}
    for k in (1, 2):
        load0 = os.getloadavg()[0]
        wall, df = timed_run(camp, k)
        results[k] = (wall, df)
        busy = df["wall_s"].sum()
        over = (wall * k - busy) / len(df)
        solver = df["solver_s"].mean()
        print(f"{k} worker(s): {wall:.2f} s wall, {busy / len(df):.3f} s per case in run_case "
              f"(solver {solver:.3f} s); scheduler overhead {over * 1e3:.1f} ms per case = "
              f"{over / solver:.1%} of the solver time (target < 5 %); cases in parallel "
              f"{busy / wall:.2f}; load average {load0:.1f} -> "
              f"{os.getloadavg()[0]:.1f}")  # fmt: skip
    (w1, df1), (w2, df2) = results[1], results[2]
    outside = 1 - df1["solver_s"].sum() / df1["wall_s"].sum()
    print(f"outside the solver (set-up + controls recomputed on the saved samples + metrics): "
          f"{outside:.1%} of run_case time (1 worker)")  # fmt: skip
    same = (df1.drop(columns=["wall_s", "solver_s"])
            .equals(df2.drop(columns=["wall_s", "solver_s"])))  # fmt: skip
    print(f"speed-up 2 workers vs 1: {w1 / w2:.2f}x wall (target >= 1.7 on 2 free cores; a "
          f"load average above ~1 means other processes share the cores); per-case time "
          f"{df2['wall_s'].mean() / df1['wall_s'].mean():.2f}x longer with 2 workers; tables "
          f"identical: {same}; statuses {df2['status'].value_counts().to_dict()}")  # fmt: skip


if __name__ == "__main__":
    main()
