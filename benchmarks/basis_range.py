"""How much the fuzzy basis varies on the states a scenario visits, IT2 (1)-(3), (10) vs type-1.

::

    python benchmarks/basis_range.py [SCENARIO] [--samples 2000]

Prints the range of every normalised basis entry (lower L, upper R of the IT2 basis, and the
type-1 basis of the principal sets, ``fuzzy.basis: type1``) over random states in the box of
the fair comparison's follower starts (the scenario's starts widened by 1, as in
``fodesign.tune.draws_campaign``), and the largest IT2 - type-1 difference. A basis that is
nearly constant there can only add an adaptive bias, whatever its type.
"""

from __future__ import annotations

import argparse
import dataclasses

import casadi as ca
import numpy as np

from fodesign.scenario import load_scenario
from fodesign.symbolic.fuzzy import fuzzy_basis


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("scenario", nargs="?", default="repaired")
    ap.add_argument("--samples", type=int, default=2000)
    args = ap.parse_args()
    sc = load_scenario(args.scenario)
    s = ca.SX.sym("s", sc.n_state)
    it2 = ca.Function("it2", [s], list(fuzzy_basis(sc.fuzzy, s)))
    t1 = ca.Function("t1", [s], [fuzzy_basis(dataclasses.replace(sc.fuzzy, basis="type1"), s)[0]])
    starts = np.array([f.initial for f in sc.followers])
    lo, hi = starts.min(axis=0) - 1.0, starts.max(axis=0) + 1.0
    S = np.random.default_rng(0).uniform(lo, hi, size=(args.samples, sc.n_state))
    L, R = (np.array([np.asarray(it2(x)[k]).ravel() for x in S]) for k in (0, 1))
    P = np.array([np.asarray(t1(x)).ravel() for x in S])
    print(f"{args.scenario}: {args.samples} states in the box {lo.tolist()} .. {hi.tolist()}")
    for name, B in (("IT2 lower L", L), ("IT2 upper R", R), ("type-1", P)):
        print(f"  {name:12s} entries in [{B.min():.4f}, {B.max():.4f}] (uniform: "
              f"{1 / B.shape[1]:.4f})")  # fmt: skip
    print(f"  max |L - type-1| = {np.abs(L - P).max():.4f}, max |R - type-1| = "
          f"{np.abs(R - P).max():.4f}")  # fmt: skip


if __name__ == "__main__":
    main()
