"""Does the fair comparison's verdict move with the tuning budget? (issue 21)

Runs the fair comparison twice on the same held-out seeds: once with the stopping rule (each
controller stops at its converged budget ``B``), once with a fixed budget of ``2B`` per
controller (or, with ``--second-seed``, the same rule from a second optimiser seed), and prints
every verdict that changes: the paired tests (Holm-adjusted), ``outperforms_baselines`` per
scenario and the IT2 verdict. ``--out FILE`` writes the record; ``--ship`` writes it to
``fodesign/tuned/stability.json``, where ``fodesign report`` reads it (metrics.json
``fair_comparison.stability``).

    python benchmarks/fair_stability.py            # the full protocol (hours at today's speed)
    python benchmarks/fair_stability.py --quick    # the --quick protocol
    python benchmarks/fair_stability.py --tiny     # 1 tuning seed, 3 held-out seeds, T = 1 s:
                                                   # proves the script works, measures nothing
    python benchmarks/fair_stability.py --b-from-shipped --ship
                                                   # B = the shipped tune files (made by
                                                   # make_tuned.py with the full protocol and
                                                   # the stopping rule); only 2B is tuned
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path
from types import SimpleNamespace

ROOT = Path(__file__).resolve().parents[1]


def verdicts(fc) -> dict[str, str]:
    """``{what: verdict}`` of one comparison: tests, outperforms_baselines, IT2."""
    from fodesign.compare.fair import GATE_ASIDE
    from fodesign.report.evaluators_fair import fair_outperforms

    out = {}
    for t in fc.tests:
        out[f"{t.scenario}: proposed vs {t.against} on {t.metric}"] = t.verdict
    for a in fc.ablations:
        for t in a.tests:
            out[f"{t.scenario}: full vs {t.against} on {t.metric}"] = t.verdict
    aside = gate_aside(fc)
    for sc in fc.scenarios:
        o = fair_outperforms(SimpleNamespace(name=sc), None, fc)
        out[f"{sc}: outperforms_baselines"] = o.verdict
        # a fixed 2B is not "converged" by the rule, so the claim itself is "not checkable"
        # there; what its tests say is the verdict with that gate lifted
        o = fair_outperforms(SimpleNamespace(name=sc), None, aside)
        out[f"{sc}: outperforms_baselines ({GATE_ASIDE})"] = o.verdict
        out[f"{sc}: IT2"] = fc.it2_verdict[sc].verdict
    return out


def gate_aside(fc):
    """``fc`` with every tuning marked converged: the claim read from its tests alone."""
    from dataclasses import replace

    def converged(arm):
        prov = arm.result.provenance
        prov = None if prov is None else replace(prov, provisional=False)
        return replace(arm, result=replace(arm.result, converged=True, provenance=prov))

    tuned = {sc: {c: converged(arm) for c, arm in per.items()} for sc, per in fc.tuned.items()}
    return replace(fc, tuned=tuned)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    size = ap.add_mutually_exclusive_group()
    size.add_argument("--quick", action="store_true")
    size.add_argument("--tiny", action="store_true")
    ap.add_argument(
        "--second-seed",
        action="store_true",
        help="compare against a second optimiser seed instead of 2B",
    )
    ap.add_argument(
        "--b-from-shipped",
        action="store_true",
        help="take the arm at B from the shipped tune files instead of tuning it again",
    )
    ap.add_argument("--scenario", action="append", metavar="NAME")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--out", metavar="FILE.json")
    ap.add_argument("--ship", action="store_true", help="write fodesign/tuned/stability.json")
    args = ap.parse_args(argv)
    if args.b_from_shipped and (args.tiny or args.quick):
        ap.error("--b-from-shipped: expected the full protocol (the shipped files' own)")

    import distributed

    from fodesign.atomic import write_json
    from fodesign.compare.fair import (
        FULL,
        GATE_ASIDE,
        QUICK,
        FairOptions,
        fair_comparison,
        fair_scenarios,
        shipped_files,
    )
    from fodesign.tune import OPTIMISER_SEED, json_ready

    if args.tiny:
        opts = FairOptions(tuning_seeds=1, evaluation_seeds=3, min_budget=2, max_budget=4,
                           horizon=1.0)  # fmt: skip
    else:
        opts = QUICK if args.quick else FULL
    scenarios = args.scenario or (["repaired"] if args.tiny else fair_scenarios("paper"))
    t0 = time.perf_counter()
    say = lambda s: print(s, flush=True)  # noqa: E731
    with distributed.LocalCluster(n_workers=args.workers, threads_per_worker=1, processes=True,
                                  dashboard_address=":0", silence_logs=40) as cluster:  # fmt: skip
        with distributed.Client(cluster) as client:
            if args.b_from_shipped:  # the same rule and protocol, already run: reuse it
                files = shipped_files(scenarios)
                first = fair_comparison(scenarios, options=opts, client=client, say=say,
                                        tuned_files=files, shipped=True)  # fmt: skip
            else:
                first = fair_comparison(scenarios, options=opts, client=client, say=say)
            budgets = {(sc, c): arm.result.simulations for sc, per in first.tuned.items()
                       for c, arm in per.items()}  # fmt: skip
            if args.second_seed:
                how = f"optimiser seed {OPTIMISER_SEED} vs {OPTIMISER_SEED + 1}, same rule"
                second = fair_comparison(scenarios, options=opts, client=client, say=say,
                                         optimiser_seed=OPTIMISER_SEED + 1)  # fmt: skip
            else:
                how = "converged budget B vs a fixed 2B per controller"
                if args.b_from_shipped:
                    how += " (B: the shipped tune files)"
                fixed = {k: (2 * b, 2 * b) for k, b in budgets.items()}
                second = fair_comparison(scenarios, options=opts, client=client, say=say,
                                         fixed_budgets=fixed)  # fmt: skip
    a, b = verdicts(first), verdicts(second)
    changed = [{"what": k, "at_b": a[k], "at_2b": b.get(k)} for k in a if a[k] != b.get(k)]
    converged = {f"{sc}/{c}": arm.result.converged for sc, per in first.tuned.items()
                 for c, arm in per.items()}  # fmt: skip
    record = {
        "how": how, "options": {"tuning_seeds": opts.tuning_seeds,
                                "evaluation_seeds": opts.evaluation_seeds,
                                "horizon": opts.horizon, "rule": opts.rule().as_dict()},
        "budgets": {f"{sc}/{c}": v for (sc, c), v in budgets.items()},
        "converged_at_b": converged, "compared": len(a), "changed": changed,
        "gate_aside": {sc: {"at_b": a[f"{sc}: outperforms_baselines ({GATE_ASIDE})"],
                            "at_2b": b.get(f"{sc}: outperforms_baselines ({GATE_ASIDE})")}
                       for sc in first.scenarios},
        "tiny": bool(args.tiny), "wall_time_s": time.perf_counter() - t0,
    }  # fmt: skip
    print(
        f"{how}: {len(a)} verdicts compared, {len(changed)} change ({record['wall_time_s']:.0f} s)"
    )
    for c in changed:
        print(f"  {c['what']}: {c['at_b']} -> {c['at_2b']}")
    if args.out:
        write_json(Path(args.out), json_ready(record))
    if args.ship:
        write_json(ROOT / "fodesign" / "tuned" / "stability.json", json_ready(record))
    print(json.dumps({k: record[k] for k in ("budgets", "converged_at_b")}))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
