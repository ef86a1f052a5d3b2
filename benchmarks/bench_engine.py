"""The campaign engine with numbers as parameters (issue 20), measured side by side in one run.

    python benchmarks/bench_engine.py                    # all sections (Q = 1000 over 2 s)
    python benchmarks/bench_engine.py --section case     # one case: today's path vs the new one
    python benchmarks/bench_engine.py --section campaign # 40 cases, gains and fault values
    python benchmarks/bench_engine.py --section large --q 1000 --t-end 50
    python benchmarks/bench_engine.py --section compile  # build + compile time, Q = 5 vs 1000

Definitions
-----------
case
    One case of ``repaired`` (T = 10 s, h = 1 ms, gains and fault values varied per case) in a
    warm worker process, :func:`fodesign.sweep.worker.run_case` wall time: *old* = the network
    rebuilt per case (the process caches emptied first), ``history: fft``, the Python loop --
    the path before issue 20; *new* = the campaign default (``history: soe``, ``engine:
    auto``: the compiled loop; run right after the clearing it builds the network again (the
    protocol of the README's earlier numbers), then once more with the formulation cached (a
    campaign's warm worker), and with ``soe_tol: auto``. Median of 3 cases each, the paths
    interleaved case by case.
campaign
    40 cases of the same variation on a 2-worker LocalCluster with a cold compile cache: how many
    formulations were compiled (``run.json`` ``engine``) and the wall time, against the old
    path on the same cluster.
large
    ``fodesign scenario scale repaired --followers Q``, ``history: soe``, the compiled loop:
    wall time, peak RSS, time per step, and the memory-bandwidth bound of the SOE history --
    the bytes a step must touch (the lag sums read the K + 2B + 2 rows of the history once;
    every B steps the fold reads the B ring rows and reads and writes the K modes) over this
    machine's copy bandwidth (numpy, 256 MiB, measured in the same run), and the same bytes at
    the rate of one read-only stream (numpy's sum, 256 MiB). The history alone
    (``D^a y = -y`` of the same size) is timed too, to separate it from the network's f.
compile
    First run in a fresh cache (build the formulation, generate, compile, load) at Q = 5 and
    at Q = 1000, and the size of the generated C.
"""

from __future__ import annotations

import argparse
import os
import resource
import statistics
import tempfile
import textwrap
import time
from pathlib import Path

import numpy as np

CASES = """
name: bench-engine
base: repaired
t_end: {t_end}
step: 0.001
seed: 7
cases: {cases}
vary:
  followers.*.initial: {{uniform: [[-4, -4, 0], [4, 4, 15]]}}
  followers.*.faults.0.start: {{uniform: [3, 5]}}
  followers.*.faults.0.end: {{uniform: [6.5, 8.5]}}
  followers.*.faults.0.effectiveness: {{uniform: [0.3, 1.0]}}
  followers.*.faults.0.bias: {{uniform: [-0.5, 0.5]}}
  controller.gamma[3-8]: {{uniform: [5, 40], shared: true}}
  controller.sign_k: {{uniform: [10, 20], shared: true}}
"""


def _campaign(cases: int, t_end: float, extra: str = ""):
    from fodesign.scenario.load import parse_yaml
    from fodesign.sweep.spec import campaign_from_data

    text = CASES.format(cases=cases, t_end=t_end) + extra
    return campaign_from_data(parse_yaml(textwrap.dedent(text), "bench"))


def _clear_process_caches() -> None:
    """Forget every built formulation and shared sample (the path before issue 20)."""
    from fodesign.baselines import base
    from fodesign.fde import compiled_loop, delay_samples
    from fodesign.simulation import casadi_call
    from fodesign.symbolic import network

    network._FORMULATIONS.clear()
    base._CACHE.clear()
    casadi_call._MAPS.clear()
    delay_samples._SAMPLES.clear()
    compiled_loop._STENCILS.clear()
    compiled_loop._stencil_bytes[0] = 0


def section_case(t_end: float) -> None:
    from fodesign.sweep.runner import jobs
    from fodesign.sweep.worker import run_case

    old_c = _campaign(7, t_end, "history: fft\nengine: python\n")
    new_c = _campaign(7, t_end)
    auto_c = _campaign(7, t_end, "soe_tol: auto\n")
    old_j, new_j, auto_j = (jobs(c, list(range(7))) for c in (old_c, new_c, auto_c))
    for j in (new_j[0], auto_j[0], old_j[0]):  # warm: imports, formulation, compiled loop
        run_case(j)
    old, new, warm, auto = [], [], [], []
    for a, b, c, d in zip(old_j[1:4], new_j[1:4], auto_j[1:4], new_j[4:], strict=True):
        _clear_process_caches()
        ra = run_case(a)
        rb = run_case(b)  # after the clearing: builds the network again (the protocol so far)
        rw = run_case(d)  # another case, the formulation cached: a campaign's warm worker
        rc = run_case(c)
        assert {r["status"] for r in (ra, rb, rw, rc)} == {"ok"}, (ra["message"], rb["message"])
        for acc, r in ((old, ra), (new, rb), (warm, rw), (auto, rc)):
            acc.append(r["wall_s"])
        rel = abs(ra["rmse"] - rb["rmse"]) / abs(ra["rmse"])
        rel_auto = abs(ra["rmse"] - rc["rmse"]) / abs(ra["rmse"])
        print(f"  case {a.index}: old {ra['wall_s']:.3f} s (solver {ra['solver_s']:.3f}); new "
              f"{rb['wall_s']:.3f} s, formulation cached {rw['wall_s']:.3f} s (solver "
              f"{rw['solver_s']:.3f}, {rw['engine']} loop), soe_tol auto {rc['wall_s']:.3f} s "
              f"(solver {rc['solver_s']:.3f}); rmse differs by {rel:.1e} and {rel_auto:.1e} "
              "relative")  # fmt: skip
    mo, mn, mw, ma = (statistics.median(v) for v in (old, new, warm, auto))
    print(f"case (repaired, T = {t_end:g} s): old {mo:.3f} s; new {mn:.3f} s ({mo / mn:.1f}x); "
          f"formulation cached {mw:.3f} s ({mo / mw:.1f}x); with soe_tol: auto {ma:.3f} s "
          f"({mo / ma:.1f}x)")  # fmt: skip


def section_campaign(cases: int, t_end: float) -> None:
    import json

    from distributed import Client, LocalCluster

    from fodesign.sweep import run

    with tempfile.TemporaryDirectory() as tmp:
        os.environ["FODESIGN_CACHE_DIR"] = str(Path(tmp) / "cache")  # cold, for the workers
        with (
            LocalCluster(
                n_workers=2,
                threads_per_worker=1,
                processes=True,
                dashboard_address=":0",
                silence_logs=40,
            ) as cl,
            Client(cl) as client,
        ):
            client.run(lambda: __import__("fodesign.simulation"))  # imports before the clock
            walls = {}
            for label, extra in (("new", ""), ("old", "history: fft\nengine: python\n")):
                camp = _campaign(cases, t_end, extra)
                t0 = time.perf_counter()
                df = run(camp, client=client, out=Path(tmp) / label, progress=False,
                         summary=False)  # fmt: skip
                walls[label] = time.perf_counter() - t0
                info = json.loads((Path(tmp) / label / "run.json").read_text())["engine"]
                print(
                    f"  {label}: {len(df)} cases in {walls[label]:.1f} s, "
                    f"{(df['status'] == 'ok').sum()} ok; run.json engine = {info}"
                )
        print(f"campaign ({cases} cases, T = {t_end:g} s, 2 workers, cold cache): "
              f"{walls['old'] / walls['new']:.1f}x less wall time")  # fmt: skip


def _copy_bandwidth() -> float:
    a = np.ones(32 * 2**20)  # 256 MiB
    b = np.empty_like(a)
    best = np.inf
    for _ in range(5):
        t0 = time.perf_counter()
        np.copyto(b, a)
        best = min(best, time.perf_counter() - t0)
    return 2 * a.nbytes / best  # read + write


def _read_bandwidth() -> float:
    """Bytes per second numpy's sum reads from a 256 MiB array (one stream, no writes): what a
    read-only pass like the lag sums can reach on this core."""
    a = np.ones(32 * 2**20)
    best = np.inf
    for _ in range(5):
        t0 = time.perf_counter()
        a.sum()
        best = min(best, time.perf_counter() - t0)
    return a.nbytes / best


def _scaled(q: int, folder: Path) -> Path:
    import subprocess
    import sys

    path = folder / f"q{q}.yaml"
    text = subprocess.run(
        [
            sys.executable,
            "-m",
            "fodesign.cli",
            "scenario",
            "scale",
            "repaired",
            "--followers",
            str(q),
        ],
        capture_output=True,
        text=True,
        check=True,
    )
    path.write_text(text.stdout)
    return path


def section_large(q: int, t_end: float) -> None:
    import fodesign
    from fodesign.scenario.load import load_scenario

    with tempfile.TemporaryDirectory() as tmp:
        sc = load_scenario(_scaled(q, Path(tmp)))
    fodesign.simulate(sc, t_end=0.002, history="soe", engine="c")  # build + compile
    t0 = time.perf_counter()
    tr = fodesign.simulate(sc, t_end=t_end, history="soe", engine="c", save_every=100)
    wall = time.perf_counter() - t0
    st = tr.options.solver_stats.as_dict()
    steps, dim = int(st["steps"]), tr.y.shape[1]
    K = int(st.get("soe_modes", 0))
    rss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 2**20  # KiB -> GiB
    per_step = tr.wall_time / max(steps, 1)
    bw, rbw = _copy_bandwidth(), _read_bandwidth()
    n_h = min(steps, 2000)
    hist, kh = _history_alone(dim, n_h)
    touched = _touched(dim, kh)
    bound = touched / bw
    small = 2000  # 2000 x (K + 2B + 2) rows of 8 bytes: 1.6 MB, in this core's caches
    per_entry = _history_alone(small, n_h)[0] / small
    print(f"large (Q = {q}, {dim} states, T = {t_end:g} s, {steps} steps, K = {K} modes): wall "
          f"{wall:.1f} s (solver {tr.wall_time:.1f} s), peak RSS {rss:.2f} GiB; "
          f"{per_step * 1e3:.2f} ms per step, {per_step / _touched(dim, K) * bw:.2f}x the "
          "bandwidth bound of its history (the rest is the network's f, 2 evaluations per "
          "step)")  # fmt: skip
    print(
        f"  history alone (D^0.85 y = -y, {dim} states, {n_h} steps, K = {kh}): "
        f"{hist * 1e3:.2f} ms per step; its bandwidth bound {touched / 2**20:.1f} MiB per step / "
        f"{bw / 2**30:.1f} GiB/s copy bandwidth = {bound * 1e3:.2f} ms: {hist / bound:.2f}x"
    )
    print(
        f"  the same bytes at one read-only stream's rate ({rbw / 2**30:.1f} GiB/s): "
        f"{touched / rbw * 1e3:.2f} ms ({hist / (touched / rbw):.2f}x); the same history at "
        f"{small} states, in cache: {per_entry * 1e9:.1f} ns per entry, i.e. "
        f"{per_entry * dim * 1e3:.2f} ms of arithmetic at {dim} states = "
        f"{per_entry * dim / bound:.2f}x the bound (memory adds {hist / (per_entry * dim):.2f}x)"
    )


def _touched(dim: int, K: int) -> float:
    """Bytes a step of the SOE history touches: the lag sums read its K + 2B + 2 rows of dim
    doubles; every B steps the fold reads the B ring rows and reads and writes the K modes;
    f_m goes into the ring."""
    B = 8  # soe_history.LOCAL: steps of exact weights, the ring's half
    return 8 * dim * ((K + 2 * B + 2) + (B + 2 * K) / B + 1)


def _history_alone(dim: int, n: int) -> tuple[float, int]:
    """Seconds per step of ``D^0.85 y = -y`` with ``dim`` states on the compiled loop (its f
    is negligible), best of three, and the SOE's mode count."""
    import casadi as ca

    from fodesign.fde import solve

    y = ca.MX.sym("y", dim)
    f = ca.Function("f", [ca.MX.sym("t"), y], [-y])
    solve(f, np.ones(dim), np.full(dim, 0.85), 0.002, 1e-3, history="soe", engine="c")
    best, modes = np.inf, 0
    for _ in range(3):
        t0 = time.perf_counter()
        sol = solve(f, np.ones(dim), np.full(dim, 0.85), n * 1e-3, 1e-3, history="soe",
                    engine="c")  # fmt: skip
        best = min(best, (time.perf_counter() - t0) / n)
        modes = int(sol.stats["soe_modes"])
    return best, modes


def section_compile() -> None:
    import fodesign
    from fodesign.scenario.load import load_scenario

    with tempfile.TemporaryDirectory() as tmp:
        for q in (5, 1000):
            sc = load_scenario(_scaled(q, Path(tmp)))
            os.environ["FODESIGN_CACHE_DIR"] = str(Path(tmp) / f"cache{q}")
            t0 = time.perf_counter()
            fodesign.simulate(sc, t_end=0.002, history="soe", engine="c")
            first = time.perf_counter() - t0
            t0 = time.perf_counter()
            fodesign.simulate(sc, t_end=0.002, history="soe", engine="c")
            again = time.perf_counter() - t0
            libs = list((Path(tmp) / f"cache{q}" / "fde").glob("*/*.so"))
            size = sum(p.stat().st_size for p in libs)
            print(
                f"compile Q = {q}: first run {first:.1f} s (build + generate + compile), "
                f"again {again:.2f} s; {len(libs)} libraries, {size / 1024:.0f} KiB"
            )


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument(
        "--section", choices=["case", "campaign", "large", "compile", "all"], default="all"
    )
    ap.add_argument("--t-end", type=float, default=None)
    ap.add_argument("--cases", type=int, default=40)
    ap.add_argument("--q", type=int, default=1000)
    args = ap.parse_args()
    os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
    if args.section in ("case", "all"):
        section_case(args.t_end or 10.0)
    if args.section in ("campaign", "all"):
        section_campaign(args.cases, args.t_end or 10.0)
    if args.section in ("compile", "all"):
        section_compile()
    if args.section in ("large", "all"):
        section_large(args.q, args.t_end or 2.0)


if __name__ == "__main__":
    main()
