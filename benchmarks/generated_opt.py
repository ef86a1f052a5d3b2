"""The optimisation level of CasADi's generated C in the compiled loop: compile cost and run time.

    python benchmarks/generated_opt.py [--scenario repaired] [--controller symbolic]
                                       [--level=-O1] [--fair]

Builds the loop twice in one process, with the generated code at -O3 and at ``--level``
(default -O2; the drivers at -O3 both times), each into a fresh cache, and prints the
compiler's CPU seconds of each build, then the run's wall time, alternating the two libraries
``--repeats`` times (minimum kept), their ratio, and the largest difference of the two
trajectories (equal bits expected: no FMA contraction, no reassociation at either level). The
type-1 baseline blows up on the built-in ``repaired`` (its gains are the fair comparison's
tuned ones): ``--fair`` times the fair comparison's held-out cases instead. What decides
:data:`fodesign.fde.compiled_build.GENERATED_OPT`.
"""

from __future__ import annotations

import argparse
import os
import resource
import tempfile
import time

import numpy as np


def _children_cpu() -> float:
    ru = resource.getrusage(resource.RUSAGE_CHILDREN)
    return ru.ru_utime + ru.ru_stime


def _fair_cases(controller: str, scenario: str, n: int) -> list:
    """The first ``n`` held-out cases of the fair comparison for ``controller`` (its shipped
    tuned gains), as campaign jobs: the type-1 baseline blows up with the built-in gains."""
    import copy

    from fodesign.compare import fair
    from fodesign.sweep.draw import parsed_base
    from fodesign.sweep.runner import _variant_payloads

    opts = fair.FULL
    _, evaluation = fair.seed_sets(opts)
    tuned = fair.check_tune_files(fair.shipped_files([scenario]), opts, None)
    base = fair.draws_campaign(scenario, t_end=opts.horizon, step=opts.step)
    raw = copy.deepcopy(parsed_base(base.base_text))
    k = int(raw.get("n_state", len(raw["followers"][0]["initial"])))
    data = fair._ablation_data(raw)
    for ctrl in fair.compared():
        data = fair.explicit_defaults(data, fair.TUNABLES.get(ctrl)(k), k)
    camp = fair.draws_campaign(scenario, controller=controller, t_end=opts.horizon,
                               step=opts.step, data=data)  # fmt: skip
    return _variant_payloads(camp, [tuned[(scenario, controller)].variant], evaluation[:n],
                             None, None)[1]  # fmt: skip


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenario", default="repaired")
    ap.add_argument("--t-end", type=float, default=10.0)
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--level", default=None, help="against -O3 (default: -O2)")
    ap.add_argument("--controller", default="symbolic", help="symbolic, pid or type1")
    ap.add_argument(
        "--fair",
        action="store_true",
        help="time the fair comparison's held-out cases of --controller instead",
    )
    args = ap.parse_args()
    os.environ["FODESIGN_CACHE_DIR"] = tempfile.mkdtemp(prefix="fodesign-opt-")

    from fodesign.fde import compiled_build as cb
    from fodesign.scenario.load import load_scenario
    from fodesign.simulation import simulate

    if args.fair:
        from fodesign.sweep.worker import run_case

        jobs = _fair_cases(args.controller, args.scenario, 4)
        per: dict[str, list[float]] = {}
        for lv in ("-O3", args.level or "-O2"):  # compile both first
            cb.GENERATED_OPT = lv
            cb._KEYS.clear()
            run_case(jobs[0])
        for _ in range(args.repeats):
            for lv in per or ("-O3", args.level or "-O2"):
                cb.GENERATED_OPT = lv
                cb._KEYS.clear()
                t0 = time.perf_counter()
                rows = [run_case(j) for j in jobs]
                per.setdefault(lv, []).append((time.perf_counter() - t0) / len(jobs))
        for lv, v in per.items():
            print(f"generated {lv}: {args.controller} held-out case of {args.scenario}, best "
                  f"of {args.repeats}: {min(v):.3f} s ({[r['status'] for r in rows]})")  # fmt: skip
        return
    sc = load_scenario(args.scenario)
    levels = ("-O3", args.level or "-O2")
    runs: dict[str, list[float]] = {lv: [] for lv in levels}
    last = {}
    for lv in levels:  # each level has its own cache key (the flags are hashed)
        cb.GENERATED_OPT = lv
        cb._KEYS.clear()  # the process keeps each Function's key: recompute it with these flags
        c0 = _children_cpu()
        simulate(
            sc, t_end=2 * sc.simulation.step, history="soe", engine="c", controller=args.controller
        )
        print(f"generated {lv}: compiler CPU {_children_cpu() - c0:.2f} s (loop and rows)")
    for _ in range(args.repeats):
        for lv in levels:
            cb.GENERATED_OPT = lv
            cb._KEYS.clear()
            t0 = time.perf_counter()
            tr = simulate(
                sc, t_end=args.t_end, history="soe", engine="c", controller=args.controller
            )
            runs[lv].append(time.perf_counter() - t0)
            last[lv] = tr.y
    best = {lv: min(v) for lv, v in runs.items()}
    for lv in levels:
        print(f"generated {lv}: {args.scenario}, {args.t_end:g} s run, best of "
              f"{args.repeats}: {best[lv]:.3f} s")  # fmt: skip
    print(f"ratio {levels[1]} / -O3: {best[levels[1]] / best['-O3']:.3f}")
    diff = float(np.max(np.abs(last[levels[1]] - last["-O3"])))
    print(f"largest trajectory difference: {diff:.3g}")


if __name__ == "__main__":
    main()
