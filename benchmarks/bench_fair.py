"""The report's fair comparison with the shipped tune files, measured side by side in one run.

    python benchmarks/bench_fair.py                          # repaired, the three paths
    python benchmarks/bench_fair.py --scenario repaired --scenario moving
    python benchmarks/bench_fair.py --paths one_of,forms     # skip the slow pre-issue-20 path

What runs is what ``fodesign report`` runs for the fair comparison when it evaluates the shipped
converged tune files (``fodesign.compare.fair.fair_comparison`` with :data:`FULL` options: the
three controllers and the five ablations on the 30 held-out seeds), on a fresh 2-worker
LocalCluster and a cold compile cache per path:

one_of
    today: the tuner's draw of each follower's fault bias (``choice: [0.2, "cos(2.5*t)"]``)
    is written ``{one_of: forms, pick: k}``, so all seeds of a controller share one
    formulation and run on its compiled loop (``history: soe``, ``engine: auto``).
forms
    the same, but each drawn form written as it is (the path before ``one_of``): a seed's five
    biases are its own structure, so most seeds run on the Python loop (``plan_engines``
    compiles only structures two cases share).
python_fft
    the path before issue 20: ``history: fft``, ``engine: python``.

The script prints the largest relative difference of the held-out p-values and every
Holm-adjusted verdict that differs between the paths (on seeds where the closed loop amplifies
a rounding-level difference, they do: ``benchmarks/solver_divergence.py``). ``--ship`` records
the verdicts that change between the first two paths in ``fodesign/tuned/solver_sensitivity
.json``, with the digests of the shipped tune files it ran; the report's "Solver sensitivity"
note cites it while those files are unchanged.
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import tempfile
import time
from contextlib import ExitStack
from pathlib import Path
from unittest import mock

PATHS = ("one_of", "forms", "python_fft")


def _run(path: str, scenarios: list[str], tmp: Path) -> tuple[float, dict]:
    from distributed import Client, LocalCluster

    from fodesign.compare import fair
    from fodesign.sweep import draw

    os.environ["FODESIGN_CACHE_DIR"] = str(tmp / f"cache-{path}")  # cold, for the workers
    with ExitStack() as stack:
        if path == "forms":
            stack.enter_context(mock.patch.object(draw, "_as_set", lambda leaf, d, v: v))
        if path == "python_fft":
            real = fair.draws_campaign

            def old(*a, **k):
                return dataclasses.replace(real(*a, **k).with_run(history="fft"), engine="python")

            stack.enter_context(mock.patch.object(fair, "draws_campaign", old))
        cl = stack.enter_context(LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                              dashboard_address=":0", silence_logs=40))  # fmt: skip
        client = stack.enter_context(Client(cl))
        client.run(lambda: __import__("fodesign.simulation"))  # imports before the clock
        t0 = time.perf_counter()
        fc = fair.fair_comparison(scenarios, options=fair.FULL, client=client, shipped=True,
                                  tuned_files=fair.shipped_files(scenarios))  # fmt: skip
        return time.perf_counter() - t0, fc


def _tests(fc) -> list:
    """Every test of a :class:`fodesign.compare.fair.FairComparison`, ablations included."""
    return [*fc.tests, *(t for a in fc.ablations for t in a.tests)]


def _p_values(fc) -> dict:
    """``{(scenario, against, metric): p}``."""
    return {(t.scenario, t.against, t.metric): t.p_value for t in _tests(fc)}


def _verdicts(fc) -> dict:
    """``{(scenario, against, metric): (Holm-adjusted verdict, "<scenario>: <arm> vs <other> on
    <metric>")}``."""
    return {(t.scenario, t.against, t.metric):
            (t.verdict, f"{t.scenario}: {t.controller} vs {t.against} on {t.metric}")
            for t in _tests(fc)}  # fmt: skip


#: What each path runs, as the shipped record names it.
DESCRIBED = {
    "one_of": "soe history, compiled loop (the campaign default)",
    "forms": "soe history, mostly the Python loop (the drawn bias forms as structure)",
    "python_fft": "fft history, Python loop (the path before issue 20)",
}


def _ship(paths: list[str], scenarios: list[str], walls: dict, verdicts: dict,
          diff: float) -> Path:  # fmt: skip
    """Write ``fodesign/tuned/solver_sensitivity.json`` (atomically)."""
    import datetime
    import sys

    from fodesign.atomic import write_json
    from fodesign.compare.tune_files import SHIPPED, SOLVER_SENSITIVITY, tune_file_digests

    a, z = paths[:2]
    changed = [
        {
            "what": verdicts[a][k][1],
            "at_first": verdicts[a][k][0],
            "at_second": verdicts[z].get(k, ("missing", ""))[0],
        }
        for k in verdicts[a]
        if verdicts[z].get(k, (None,))[0] != verdicts[a][k][0]
    ]
    rec = {
        "paths": [DESCRIBED[a], DESCRIBED[z]], "scenarios": [Path(s).stem for s in scenarios],
        "compared": len(verdicts[a]), "changed": changed, "p_value_max_relative_difference": diff,
        "wall_time_s": {DESCRIBED[a]: walls[a], DESCRIBED[z]: walls[z]},
        "tune_files": tune_file_digests(scenarios),
        "command": "python benchmarks/bench_fair.py " + " ".join(sys.argv[1:]),
        "measured": {"date": datetime.date.today().isoformat(),
                     "machine": f"{os.cpu_count()} cores, 2 LocalCluster workers"},
    }  # fmt: skip
    import fodesign

    out = Path(fodesign.__file__).parent / SHIPPED / SOLVER_SENSITIVITY
    write_json(out, rec)
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--scenario", action="append", help="fair scenario (repeatable)")
    ap.add_argument("--paths", default=",".join(PATHS), help=f"comma-separated, of {PATHS}")
    ap.add_argument("--ship", action="store_true",
                    help="record the verdicts that change between the first two paths in "
                         "fodesign/tuned/solver_sensitivity.json")  # fmt: skip
    args = ap.parse_args()
    scenarios = args.scenario or ["repaired"]
    paths = [p for p in args.paths.split(",") if p]
    if bad := set(paths) - set(PATHS):
        ap.error(f"--paths: expected names of {PATHS}, got {sorted(bad)}")
    if args.ship and len(paths) < 2:
        ap.error(f"--ship: expected at least two --paths, got {paths}")
    walls, pvals, verdicts, it2 = {}, {}, {}, {}
    with tempfile.TemporaryDirectory() as tmp:
        for p in paths:
            walls[p], fc = _run(p, scenarios, Path(tmp))
            pvals[p], verdicts[p] = _p_values(fc), _verdicts(fc)
            it2[p] = {k: v.verdict for k, v in fc.it2_verdict.items()}
            print(f"{p:>10}: {walls[p]:7.1f} s  (fair comparison of {', '.join(scenarios)} "
                  f"with the shipped tune files)", flush=True)  # fmt: skip
    ref = paths[0]
    first_diff = 0.0
    for p in paths[1:]:
        diffs = sorted(((abs(pvals[p][k] - v) / max(abs(v), 1e-300), k, v, pvals[p][k])
                        for k, v in pvals[ref].items() if v is not None and pvals[p].get(k)),
                       reverse=True)  # fmt: skip
        diff = diffs[0][0] if diffs else 0.0
        first_diff = first_diff if p != paths[1] else diff
        print(f"{p} / {ref}: {walls[p] / walls[ref]:.1f}x the wall time; p-values differ by "
              f"at most {diff:.1e} relative")  # fmt: skip
        for d, k, v, w in diffs[:5]:
            if d > 1e-9:
                print(f"  {' / '.join(map(str, k))}: {ref} p = {v:.3g}, {p} p = {w:.3g}")
        moved = [k for k, v in verdicts[ref].items() if verdicts[p].get(k, (None,))[0] != v[0]]
        print(f"  verdicts (Holm-adjusted): {len(verdicts[ref]) - len(moved)} of "
              f"{len(verdicts[ref])} the same" + "".join(
                  f"; {verdicts[ref][k][1]}: {verdicts[ref][k][0]} -> "
                  f"{verdicts[p].get(k, ('missing',))[0]}" for k in moved))  # fmt: skip
        print(f"  the IT2 verdict: {ref} {it2[ref]}, {p} {it2[p]}")
    if args.ship:
        print(f"recorded: {_ship(paths, scenarios, walls, verdicts, first_diff)}")


if __name__ == "__main__":
    main()
