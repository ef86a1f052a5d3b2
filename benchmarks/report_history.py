"""The report's runs on the short-memory history and the compiled loop, against fft's Python loop.

    python benchmarks/report_history.py [--scenario repaired] [--t-end 50]

Prints, per run (the proposed controller with and without faults), both wall times, the largest
state difference relative to max |y| and the largest relative difference of any metric of
:func:`fodesign.metrics.trajectory_metrics` -- what justifies ``REPORT_HISTORY`` in
:mod:`fodesign.report.run`.
"""

from __future__ import annotations

import argparse
import math
import time

import numpy as np


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenario", default="repaired")
    ap.add_argument("--t-end", type=float, default=None)
    args = ap.parse_args()

    import fodesign
    from fodesign.metrics import trajectory_metrics
    from fodesign.scenario.load import load_scenario

    sc = load_scenario(args.scenario)
    for faults in (True, False):
        kw = dict(faults=faults, save_every=1, t_end=args.t_end)
        t0 = time.perf_counter()
        a = fodesign.simulate(sc, history="soe", **kw)
        ta = time.perf_counter() - t0
        t0 = time.perf_counter()
        b = fodesign.simulate(sc, history="fft", engine="python", **kw)
        tb = time.perf_counter() - t0
        dy = float(np.max(np.abs(a.y - b.y)) / np.max(np.abs(b.y)))
        ma, mb = trajectory_metrics(a).as_dict(), trajectory_metrics(b).as_dict()
        worst, which = 0.0, None
        for k, v in ma.items():
            w = mb[k]
            if isinstance(v, float) and isinstance(w, float) and math.isfinite(v) and w != 0:
                if abs(v - w) / abs(w) > worst:
                    worst, which = abs(v - w) / abs(w), k
        print(f"{sc.name}, faults {faults}: soe/{a.options.solver_stats.engine} "
              f"{ta:.1f} s, fft/python {tb:.1f} s ({tb / ta:.1f}x); max|dy|/max|y| {dy:.2e}; "
              f"worst metric {worst:.2e} relative ({which})")  # fmt: skip


if __name__ == "__main__":
    main()
