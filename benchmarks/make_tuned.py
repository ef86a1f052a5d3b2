"""Make the shipped tune files ``fodesign/tuned/<scenario>-<controller>.json`` (issue 21).

Tunes every controller of the fair comparison (:func:`fodesign.compare.fair.compared`) on every
scenario of ``paper``'s ``report.fair`` (``repaired``, ``moving``) with the full protocol
(:data:`fodesign.compare.fair.FULL`: 8 tuning seeds, the stopping rule with 30..150 candidates)
on one shared LocalCluster, and writes each file with its provenance (this command line,
budget, seeds, optimiser, fodesign/casadi versions, formulation hash). ``fodesign report``
evaluates these files on the held-out seeds by default.

    python benchmarks/make_tuned.py                  # converged files (the shipped ones)
    python benchmarks/make_tuned.py --quick          # the --quick protocol (3 seeds, 10..30)
    python benchmarks/make_tuned.py --provisional    # 3 seeds, a fixed 8 candidates: marked
                                                     # "provisional": true (claims not checkable)

Prints per file the objective, candidates, simulations, whether it converged and its wall time.
"""

from __future__ import annotations

import argparse
import shlex
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="the --quick protocol")
    ap.add_argument(
        "--provisional",
        action="store_true",
        help="3 tuning seeds, a fixed budget of 8 candidates, marked provisional",
    )
    ap.add_argument("--out", default=str(ROOT / "fodesign" / "tuned"), metavar="DIR")
    ap.add_argument(
        "--scenario",
        action="append",
        metavar="NAME",
        help="only this fair scenario (repeatable; default: paper's report.fair)",
    )
    ap.add_argument(
        "--controller", action="append", metavar="ID", help="only this controller (repeatable)"
    )
    ap.add_argument("--workers", type=int, default=2)
    args = ap.parse_args(argv)

    import distributed

    from fodesign.atomic import write_json
    from fodesign.compare.fair import FULL, QUICK, compared, fair_scenarios
    from fodesign.tune import json_ready, tune

    opts = QUICK if (args.quick or args.provisional) else FULL
    rule = opts.rule()
    lo, hi = (8 * opts.tuning_seeds,) * 2 if args.provisional else (rule.min_budget,
                                                                       rule.max_budget)  # fmt: skip
    command = "python benchmarks/make_tuned.py " + " ".join(
        shlex.quote(a) for a in (sys.argv[1:] if argv is None else argv))  # fmt: skip
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    t_all = time.perf_counter()
    with distributed.LocalCluster(n_workers=args.workers, threads_per_worker=1, processes=True,
                                  dashboard_address=":0", silence_logs=40) as cluster:  # fmt: skip
        with distributed.Client(cluster) as client:
            for sc in args.scenario or fair_scenarios("paper"):
                for ctrl in args.controller or compared():
                    t0 = time.perf_counter()
                    res = tune(sc, controller=ctrl, min_budget=lo, max_budget=hi,
                               rtol=opts.rtol, window=opts.window,
                               tuning_seeds=opts.tuning_seeds, t_end=opts.horizon,
                               step=opts.step, command=command.strip(),
                               provisional=args.provisional, client=client)  # fmt: skip
                    path = out / f"{Path(sc).stem}-{ctrl}.json"
                    write_json(path, json_ready(res.as_dict()))
                    print(f"{path.name}: objective {res.objective_initial:.6g} -> "
                          f"{res.objective_final:.6g}, {res.candidates} candidates, "
                          f"{res.simulations} simulations, "
                          f"{'converged' if res.converged else res.stop_reason}, "
                          f"blow-ups on tuning seeds {res.blowups_on_tuning_seeds or 'none'}"
                          f", {time.perf_counter() - t0:.1f} s", flush=True)  # fmt: skip
    print(f"total {time.perf_counter() - t_all:.1f} s")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
