"""`fodesign check` on the paper scenario, wall time including start-up (goal <= 3 s).

Run: ``python benchmarks/bench_check.py [--repeat 5]``. Prints the median of several
subprocess runs (with and without the SDP cross-check) and the in-process time of each part,
measured in this one run. Lyapunov Q=1000 and SDP Q=100 are in ``bench_lmi.py``.
"""

from __future__ import annotations

import argparse
import statistics
import subprocess
import sys
import time


def wall(args: list[str], repeat: int) -> float:
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        subprocess.run([sys.executable, "-m", "fodesign.cli", *args], capture_output=True)
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=5)
    a = ap.parse_args()
    t_imp = wall(["--version"], a.repeat)
    full = wall(["check", "paper", "-q"], a.repeat)
    nosdp = wall(["check", "paper", "-q", "--no-sdp"], a.repeat)
    print(f"python start-up + CLI import      : {t_imp:6.2f} s (median of {a.repeat})")
    verdict = "met" if full <= 3 else "MISSED"
    print(f"fodesign check paper              : {full:6.2f} s  (goal <= 3 s: {verdict})")
    print(f"fodesign check paper --no-sdp     : {nosdp:6.2f} s")

    t0 = time.perf_counter()
    from fodesign.check import run_check
    from fodesign.scenario import load_scenario

    t1 = time.perf_counter()
    sc = load_scenario("paper")
    t2 = time.perf_counter()
    run_check(sc, sdp=True)
    t3 = time.perf_counter()
    print(f"in-process: imports {t1 - t0:.2f} s, load {t2 - t1:.2f} s, run_check {t3 - t2:.2f} s")


if __name__ == "__main__":
    main()
