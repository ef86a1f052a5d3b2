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

The paths must give the same held-out p-values (printed: the largest relative difference).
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
    """``{(scenario, against, metric): Holm-adjusted verdict}``."""
    return {(t.scenario, t.against, t.metric): t.verdict for t in _tests(fc)}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--scenario", action="append", help="fair scenario (repeatable)")
    ap.add_argument("--paths", default=",".join(PATHS), help=f"comma-separated, of {PATHS}")
    args = ap.parse_args()
    scenarios = args.scenario or ["repaired"]
    paths = [p for p in args.paths.split(",") if p]
    if bad := set(paths) - set(PATHS):
        ap.error(f"--paths: expected names of {PATHS}, got {sorted(bad)}")
    walls, pvals, verdicts, it2 = {}, {}, {}, {}
    with tempfile.TemporaryDirectory() as tmp:
        for p in paths:
            walls[p], fc = _run(p, scenarios, Path(tmp))
            pvals[p], verdicts[p] = _p_values(fc), _verdicts(fc)
            it2[p] = {k: v.verdict for k, v in fc.it2_verdict.items()}
            print(f"{p:>10}: {walls[p]:7.1f} s  (fair comparison of {', '.join(scenarios)} "
                  f"with the shipped tune files)", flush=True)  # fmt: skip
    ref = paths[0]
    for p in paths[1:]:
        diffs = sorted(((abs(pvals[p][k] - v) / max(abs(v), 1e-300), k, v, pvals[p][k])
                        for k, v in pvals[ref].items() if v is not None and pvals[p].get(k)),
                       reverse=True)  # fmt: skip
        diff = diffs[0][0] if diffs else 0.0
        print(f"{p} / {ref}: {walls[p] / walls[ref]:.1f}x the wall time; p-values differ by "
              f"at most {diff:.1e} relative")  # fmt: skip
        for d, k, v, w in diffs[:5]:
            if d > 1e-9:
                print(f"  {' / '.join(map(str, k))}: {ref} p = {v:.3g}, {p} p = {w:.3g}")
        moved = [k for k, v in verdicts[ref].items() if verdicts[p].get(k) != v]
        print(f"  verdicts (Holm-adjusted): {len(verdicts[ref]) - len(moved)} of "
              f"{len(verdicts[ref])} the same" + "".join(
                  f"; {' / '.join(map(str, k))}: {verdicts[ref][k]} -> {verdicts[p].get(k)}"
                  for k in moved))  # fmt: skip
        print(f"  the IT2 verdict: {ref} {it2[ref]}, {p} {it2[p]}")


if __name__ == "__main__":
    main()
