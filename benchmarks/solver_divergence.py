"""How far two solver paths drift apart on one held-out case of the fair comparison.

    python benchmarks/solver_divergence.py --case 23 --case 15
    python benchmarks/solver_divergence.py --case 23 --variant no_fuzzy

Builds the case the report's fair comparison evaluates (``repaired``, the shipped tuned gains
of the proposed law, held-out draw ``1000 + case``; ``--variant`` one of the ablations of
:func:`fodesign.compare.fair._variants`), runs it on three paths -- ``soe`` on the compiled
loop, ``soe`` on the Python loop, ``fft`` on the Python loop -- and prints each run's blow-up
and, over time, the largest difference between the paths relative to max |y| (on the
solver's full grid). Exponential growth of that difference from rounding level is a closed
loop that amplifies any perturbation: a metric on such a case is not determined to better
than the solver's rounding.
"""

from __future__ import annotations

import argparse

import numpy as np

PATHS = (("soe", "c"), ("soe", "python"), ("fft", "python"))
TIMES = (0.5, 1.0, 1.5, 2.0, 2.5, 3.0, 3.5, 4.0, 4.5, 5.0, 7.5, 10.0)


def _case(index: int, variant: str | None):
    from fodesign.compare import fair
    from fodesign.controller_names import PROPOSED
    from fodesign.progress import PlannedProgress
    from fodesign.scenario.load import scenario_from_data
    from fodesign.sweep.draw import apply, case_at

    opts = fair.FULL
    tuning, evaluation = fair.seed_sets(opts)
    files = fair.shipped_files(["repaired"])
    contents = fair.check_tune_files(files, opts, None)
    loaded = {k: {"content": contents[k], "source": "shipped", "file": str(f)}
              for k, f in files.items()}  # fmt: skip
    bar = PlannedProgress(1, lambda s: None)
    prep = fair._scenario_tune("repaired", opts, tuning, evaluation, None, loaded, None, bar, {},
                               None, "solver_divergence")  # fmt: skip
    camp = fair.draws_campaign("repaired", controller="symbolic", t_end=opts.horizon,
                               step=opts.step, data=prep["data"])  # fmt: skip
    gains = prep["results"][PROPOSED].variant
    if variant is not None:
        gains = fair._variants(gains, {})[variant]
    seed = evaluation[index]
    data = apply(fair._apply(prep["data"], gains), case_at(camp, seed).assignments)
    return seed, scenario_from_data(data), opts


def main() -> None:
    from fodesign.simulation import simulate

    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--case", type=int, action="append", help="held-out case index (0..29)")
    ap.add_argument("--variant", default=None, help="an ablation (default: the full law)")
    args = ap.parse_args()
    for index in args.case or [23]:
        seed, sc, opts = _case(index, args.variant)
        runs = {}
        for hist, eng in PATHS:
            tr = simulate(sc, controller="symbolic", faults=True, t_end=opts.horizon,
                          step=opts.step, history=hist, engine=eng)  # fmt: skip
            runs[(hist, eng)] = tr
            b = tr.blowup
            what = "none" if b is None else f"{b.reason} at t = {b.t:.3f} s (state {b.index})"
            print(f"case {index} (draw {seed}), {hist} / {eng} loop: blow-up {what}")
        ref = runs[PATHS[0]]
        for other in PATHS[1:]:
            tr = runs[other]
            n = min(len(ref.t), len(tr.t))
            scale = np.maximum(np.abs(ref.y[:n]).max(axis=1), 1e-300)
            d = np.abs(ref.y[:n] - tr.y[:n]).max(axis=1) / scale
            cells = [f"t={t:g}: {d[int(round(t / opts.step))]:.1e}" for t in TIMES
                     if int(round(t / opts.step)) < n]  # fmt: skip
            print(
                f"  {'/'.join(PATHS[0])} vs {'/'.join(other)}, max |dy| / max |y|: "
                + ", ".join(cells)
            )


if __name__ == "__main__":
    main()
