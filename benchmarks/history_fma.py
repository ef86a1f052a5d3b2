"""The compiled history's lag sums and mode fold with and without FMA contraction.

    python benchmarks/history_fma.py [--states 40006] [--steps 400]

``c/history_kernel.c`` holds the loops of ``fodesign/fde/c/loop.c``'s lag sums and fold; it is
compiled twice with the loop's flags, once as shipped (``-ffp-contract=off``: the element-wise
operations stay those of the Python loop) and once with ``-ffp-contract=fast`` (FMA where the
CPU has it, which makes the sums depend on the CPU), and the two are timed alternately in one
process at 2000 states (in cache) and at ``--states``. Prints the time per step of each and
their ratio.
"""

from __future__ import annotations

import argparse
import subprocess
import tempfile
from pathlib import Path

HERE = Path(__file__).with_name("c")


def main() -> None:
    from fodesign.fde.compiled_build import loop_cflags

    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--states", type=int, default=40006)
    ap.add_argument("--steps", type=int, default=400)
    args = ap.parse_args()
    flags = [f for f in loop_cflags(("gcc",)) if f not in ("-ffp-contract=off", "-pedantic")]
    with tempfile.TemporaryDirectory() as tmp:
        objs = []
        for tag, contract in (("off", "-ffp-contract=off"), ("fma", "-ffp-contract=fast")):
            obj = Path(tmp) / f"k_{tag}.o"
            subprocess.run(["gcc", *flags, contract, f"-DNAME=lags_{tag}", f"-DFOLD=fold_{tag}",
                            "-c", str(HERE / "history_kernel.c"), "-o", str(obj)],
                           check=True)  # fmt: skip
            objs.append(str(obj))
        exe = Path(tmp) / "history_fma"
        subprocess.run(["gcc", "-O2", str(HERE / "history_fma_main.c"), *objs, "-o", str(exe)],
                       check=True)  # fmt: skip
        print("flags:", " ".join(flags), "+ -ffp-contract=off | fast")
        for states, steps in ((2000, 50 * args.steps), (args.states, args.steps)):
            subprocess.run([str(exe), str(states), str(steps)], check=True)


if __name__ == "__main__":
    main()
