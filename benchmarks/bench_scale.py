"""Scaling of the fractional solver's histories (issue 14, solver part; prints, asserts nothing).

    python benchmarks/bench_scale.py                   # everything (~3 min on 2 loaded cores)
    python benchmarks/bench_scale.py --n 64000 --memory-n 64000   # quicker

1. D^α y = −y, α = 0.5, h = 1e-3, N = 256 000 (T = 256): ``soe`` and ``fft`` against the
   Mittag-Leffler solution E_α(−t^α) on 2 000 sampled times, the bound ``soe`` reports, and
   the speed ratios: ``soe`` in the compiled loop (f a CasADi Function, ``engine="c"``) and
   in the Python loop, against ``fft`` (Python only).  For one state a Python loop is bound by
   its own overhead, so the ratio is also shown where the history dominates:
   D^α y = −Λ y with 1 000 states.
2. Memory: peak RSS of a fresh process solving D^α y = −Λ y with 4 000 states by ``soe``
   (``save_every=N``: only the final state kept) at N = 16 000 and N = ``--memory-n``; the
   full history (``fft``) would need 4·(N+1)·dim doubles, printed for comparison.

Network part (``--network``; the simulator end to end, ``fodesign.simulate(history=...)``):

3. The paper's closed loop (the ``repaired`` scenario: 206 states; the printed ``paper`` one
   blows up near t = 0.3 s) over T = ``--loop-t`` (50 s), h = 1e-3: ``soe`` in the compiled
   and the Python loop against ``fft``, solver wall time and the largest differences relative
   to max |y|.
4. Cost per step against Q (synthetic ``repaired`` networks, ``scaled_scenario``): the solver
   time of 3·``--steps`` minus that of ``--steps`` steps, over 2·``--steps`` (the start-up
   cancels; best of two each), and the log-log slope of a least-squares fit, with the split of
   a step into history (SOE recurrences), RHS (the CasADi network and the integrand g) and
   delays (the Python loop, where the timers sit; the
   interpolation of y(t − d) and the running integral), measured by timers around those calls.
5. Q = ``--big-q`` followers in a fresh process over ``--big-t`` seconds: wall time, peak RSS,
   per-step split, and the extrapolation to T = 50 s (the per-step cost times 50 000 steps).

``--compiled-q Q`` (alone): the compiled loop on a Q-follower network, 0.5 s, in a fresh
process with an empty cache: the compilation time and the speed against the Python loop.

OPENBLAS_NUM_THREADS defaults to 1 (see bench_fde.py).
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import numpy as np  # noqa: E402
from pymittagleffler import mittag_leffler  # noqa: E402

from fodesign.fde import HISTORIES, solve  # noqa: E402

ALPHA, H = 0.5, 1e-3


def ml(t: np.ndarray) -> np.ndarray:
    return np.real(mittag_leffler((-(t**ALPHA)).astype(complex), ALPHA, 1.0))


def timed(fn):
    t0 = time.perf_counter()
    out = fn()
    return time.perf_counter() - t0, out


def _relax_casadi():
    import casadi as ca

    t, y = ca.SX.sym("t"), ca.SX.sym("y")
    return ca.Function("relax", [t, y], [-y])


def bench_relaxation(n: int, tol: float) -> None:
    """fft and soe in the Python loop (f a lambda, its fastest form there) and soe in the
    compiled loop (the same f as a CasADi Function: engine="auto" picks C for it)."""
    T = n * H
    print(f"== D^a y = -y, alpha={ALPHA}, h={H}, N={n} (T={T:g}), pece")
    fc = _relax_casadi()
    runs = {
        "fft": (lambda t, y: -y, "fft", "python"),
        "soe/python": (lambda t, y: -y, "soe", "python"),
        "soe/c": (fc, "soe", "c"),
    }
    solve(fc, [1.0], ALPHA, 0.1, H, history="soe", engine="c")  # warm-up (compiles once)
    idx = np.unique(np.linspace(0, n, 2000).astype(int))
    exact = ml(idx * H)
    res = {}
    best = dict.fromkeys(runs, np.inf)
    for _ in range(3):  # interleaved best of 3: the step loop is sensitive to machine load
        for key, (f, hist, engine) in runs.items():
            t, s = timed(
                lambda f=f, hist=hist, engine=engine: solve(
                    f, [1.0], ALPHA, T, H, history=hist, soe_tol=tol, engine=engine
                )
            )
            best[key] = min(best[key], t)
            res[key] = (best[key], float(np.abs(s.y[idx, 0] - exact).max()), s)
    for key in runs:
        t, err, _ = res[key]
        print(f"{key:10s} {t:8.3f} s  {t / n * 1e6:6.2f} us/step  max |y - E_a(-t^a)| = {err:.3e}")
    st = res["soe/c"][2].stats
    gap = float(np.abs(res["soe/c"][2].y - res["fft"][2].y).max())
    loops = float(np.abs(res["soe/c"][2].y - res["soe/python"][2].y).max())
    print(
        f"soe: K={st['soe_modes']} modes, kernel bound {st['soe_kernel_bound']:.2e} "
        f"(soe_tol={tol:g}), lag-sum bound {st['history_error_bound']:.2e}, "
        f"max |soe - fft| = {gap:.2e}, max |c loop - python loop| = {loops:.2e}"
    )
    ok = all(res[k][1] <= res["fft"][1] + tol for k in ("soe/c", "soe/python"))
    print(
        f"soe error <= fft error + soe_tol: {ok}   speed ratio fft/soe: "
        f"x{res['fft'][0] / res['soe/c'][0]:.2f} with the compiled loop (target >= 3), "
        f"x{res['fft'][0] / res['soe/python'][0]:.2f} with both in the Python loop"
    )


def bench_vector(dim: int, n: int) -> None:
    lam = np.linspace(0.5, 2.0, dim)
    print(f"== D^a y = -L y, {dim} states, N={n}: where the history dominates")
    res = {}
    for hist in ("fft", "soe"):
        t, s = timed(
            lambda hist=hist: solve(
                lambda t, y: -lam * y, np.ones(dim), ALPHA, n * H, H, history=hist
            )
        )
        res[hist] = (t, s)
        print(f"{hist:4s} {t:8.3f} s  {t / n * 1e6:8.1f} us/step")
    gap = float(np.abs(res["soe"][1].y - res["fft"][1].y).max())
    print(
        f"speed ratio fft/soe = x{res['fft'][0] / res['soe'][0]:.2f}; max |soe - fft| = "
        f"{gap:.2e} (bound {res['soe'][1].stats['history_error_bound']:.2e})"
    )


def _child(dim: int, n: int) -> None:
    """Run in a fresh process: solve, then print peak RSS (KiB) and the time as JSON."""
    lam = np.linspace(0.5, 2.0, dim)
    t, s = timed(
        lambda: solve(
            lambda t, y: -lam * y, np.ones(dim), ALPHA, n * H, H, history="soe", save_every=n
        )
    )
    # VmHWM: this process image's peak RSS (ru_maxrss would keep the forking parent's peak)
    with open("/proc/self/status") as fh:
        rss = next(int(line.split()[1]) for line in fh if line.startswith("VmHWM:"))
    print(
        json.dumps(
            {"rss_kib": rss, "seconds": t, "modes": s.stats["soe_modes"], "rows": int(s.y.shape[0])}
        )
    )


def bench_memory(dim: int, ns: list[int]) -> None:
    print(f"== memory: {dim} states, soe, save_every=N (fresh process per run)")
    rss = {}
    for n in ns:
        out = subprocess.run(
            [sys.executable, __file__, "--child", str(dim), str(n)],
            capture_output=True,
            text=True,
            check=True,
        )
        r = json.loads(out.stdout.strip().splitlines()[-1])
        rss[n] = r["rss_kib"]
        full = HISTORIES["fft"].memory(n, dim, 1, 1e-10) / 2**20
        print(
            f"N={n:7d}  peak RSS {r['rss_kib'] / 1024:8.1f} MiB  {r['seconds']:7.1f} s  "
            f"K={r['modes']}   (fft would hold {full:9.0f} MiB of history)"
        )
    a, b = rss[ns[0]], rss[ns[-1]]
    print(f"RSS at N={ns[-1]} / RSS at N={ns[0]} = {b / a:.3f} (target <= 1.10)")


# ----------------------------------------------------------------------------- network
def bench_loop(t_end: float) -> None:
    import fodesign

    sc = fodesign.load_scenario("repaired")
    print(f"== closed loop {sc.name}: {sc.n_followers} followers, T={t_end:g} s, h={H:g}, pece")
    fodesign.simulate(sc, t_end=0.01, history="soe")  # warm-up (builds, compiles once)
    every = max(1, int(round(t_end / H / 1000)))
    kinds = {"soe/c": ("soe", "c"), "soe/python": ("soe", "python"), "fft": ("fft", "python")}
    runs = {k: fodesign.simulate(sc, t_end=t_end, history=h, save_every=every, engine=e)
            for k, (h, e) in kinds.items()}  # fmt: skip
    a, b = runs["soe/c"], runs["fft"]
    assert np.array_equal(a.t, b.t) and a.options.solver_stats.engine == "c"
    rel = float(np.abs(a.y - b.y).max() / np.abs(b.y).max())
    loops = float(np.abs(a.y - runs["soe/python"].y).max() / np.abs(b.y).max())
    st = a.options.solver_stats.as_dict()
    walls = "   ".join(f"{k} {r.wall_time:6.2f} s" for k, r in runs.items())
    print(f"{walls}   (K={st['soe_modes']})")
    print(
        f"fft/soe(c) x{b.wall_time / a.wall_time:.2f}   max|soe-fft|/max|y| = {rel:.2e}   "
        f"max|c loop - python loop|/max|y| = {loops:.1e}   (targets: soe <= 2 s, <= 1e-6)"
    )


class _Split:
    """Timers around the history, RHS and delay calls of one ``simulate`` (patched in)."""

    def __init__(self) -> None:
        self.t = {"history": 0.0, "f": 0.0, "g": 0.0, "aux": 0.0}

    def timed(self, key, fn):
        def wrapped(*a, **k):
            t0 = time.perf_counter()
            try:
                return fn(*a, **k)
            finally:
                self.t[key] += time.perf_counter() - t0

        return wrapped

    def run(self, sc, **kw):
        import fodesign.fde.delays as delays
        import fodesign.fde.soe_history as sh
        import fodesign.simulation.driver as driver
        from fodesign.simulation import simulate

        real_solve = driver.solve
        saved = (sh.SoeHistory.lags, sh.SoeHistory.push, delays.Aux.__call__)

        def solve(f, *a, g=None, **k):
            return real_solve(self.timed("f", f), *a, g=None if g is None else
                              self.timed("g", g), **k)  # fmt: skip

        driver.solve = solve
        sh.SoeHistory.lags = self.timed("history", saved[0])
        sh.SoeHistory.push = self.timed("history", saved[1])
        delays.Aux.__call__ = self.timed("aux", saved[2])
        try:
            return simulate(sc, engine="python", **kw)  # the timers sit in the Python loop
        finally:
            driver.solve = real_solve
            sh.SoeHistory.lags, sh.SoeHistory.push, delays.Aux.__call__ = saved

    def per_step(self, steps: int) -> dict[str, float]:
        # g runs inside the delay code (the running integral): counted as RHS, not delays
        t = self.t
        return {"history": t["history"] / steps, "rhs": (t["f"] + t["g"]) / steps,
                "delays": (t["aux"] - t["g"]) / steps}  # fmt: skip


def _split_text(split: dict[str, float], total: float) -> str:
    rest = total - sum(split.values())
    return "  ".join(f"{k} {v * 1e3:.3f}" for k, v in (*split.items(), ("other", rest))) + " ms"


def _step_cost(q: int, steps: int) -> tuple[float, dict[str, float], int, bool]:
    from fodesign.scenario.synthetic import scaled_scenario

    sc = scaled_scenario(q, seed=q, base="repaired")
    walls, split = {}, {}
    for _ in range(2):  # best of two per length: the machine is shared
        for n in (steps, 3 * steps):
            sp = _Split()
            tr = sp.run(sc, t_end=n * H, history="soe", save_every=n)
            if tr.wall_time < walls.get(n, np.inf):
                walls[n] = tr.wall_time
                if n == 3 * steps:
                    split = sp.per_step(n)
    dim = tr.y.shape[1]
    return (walls[3 * steps] - walls[steps]) / (2 * steps), split, dim, tr.blowup is None


def bench_per_step(sizes: list[int], steps: int) -> None:
    print(f"== cost per step against Q (repaired models, soe, pece; best of 2 of {steps} and "
          f"{3 * steps} steps; split of the longer run, ms per step)")  # fmt: skip
    _step_cost(5, 20)  # warm-up
    qs, costs = [], []
    for q in sizes:
        c, split, dim, ok = _step_cost(q, steps)
        qs.append(q)
        costs.append(c)
        print(f"Q={q:5d} ({dim:6d} states)  {c * 1e3:8.3f} ms/step   {_split_text(split, c)}"
              f"{'' if ok else '   (blew up)'}", flush=True)  # fmt: skip
    slope = np.polyfit(np.log(qs), np.log(costs), 1)[0]
    tail = np.polyfit(np.log(qs[-3:]), np.log(costs[-3:]), 1)[0]
    print(f"log-log slope over Q={qs[0]}..{qs[-1]}: {slope:.3f}; over the last three sizes: "
          f"{tail:.3f} (target <= 1.1)")  # fmt: skip


def _big_child(q: int, t_end: float) -> None:
    from fodesign.scenario.synthetic import scaled_scenario

    t0 = time.perf_counter()
    sc = scaled_scenario(q, seed=q, base="repaired")
    sp = _Split()
    tr = sp.run(sc, t_end=t_end, history="soe", save_every=max(1, int(round(t_end / H / 100))))
    with open("/proc/self/status") as fh:
        rss = next(int(line.split()[1]) for line in fh if line.startswith("VmHWM:"))
    steps = tr.options.solver_stats.steps
    print(json.dumps({"rss_kib": rss, "wall": tr.wall_time, "total": time.perf_counter() - t0,
                      "steps": steps, "states": int(tr.y.shape[1]), "split": sp.per_step(steps),
                      "ok": tr.blowup is None}))  # fmt: skip


def bench_big(q: int, t_ends: list[float]) -> None:
    from fodesign.simulation import estimate_run

    print(f"== Q={q} followers, soe, h={H:g} (fresh process per horizon)")
    for t_end in t_ends:
        out = subprocess.run([sys.executable, __file__, "--big-child", str(q), str(t_end)],
                             capture_output=True, text=True, check=True)  # fmt: skip
        r = json.loads(out.stdout.strip().splitlines()[-1])
        per = r["wall"] / max(r["steps"], 1)
        est = estimate_run(50.0, H, r["states"], history="soe", save_every=500, n_orders=3)
        print(f"T={t_end:g} s: {r['steps']} steps x {r['states']} states, solver {r['wall']:.1f} s "
              f"(with build {r['total']:.1f} s), peak RSS {r['rss_kib'] / 2**20:.2f} GiB"
              f"{'' if r['ok'] else ' (blew up)'}")  # fmt: skip
        print(f"  per step {per * 1e3:.2f} ms: {_split_text(r['split'], per)}")
        print(f"  extrapolated to T=50 s: {per * 50_000 / 60:.1f} min (target <= 15 min); the "
              f"simulator's own estimate: {est.describe()}")  # fmt: skip


def _compiled_child(q: int, t_end: float) -> None:
    from fodesign.scenario.synthetic import scaled_scenario
    from fodesign.simulation import simulate

    sc = scaled_scenario(q, seed=q, base="repaired")
    kw = dict(t_end=t_end, history="soe", save_every=100)
    first = simulate(sc, engine="c", **kw).wall_time  # generates and compiles (empty cache)
    again = simulate(sc, engine="c", **kw).wall_time
    py = simulate(sc, engine="python", **kw).wall_time
    print(json.dumps({"first": first, "c": again, "python": py}))


def bench_compiled(q: int, t_end: float) -> None:
    """What engine="c" costs and gains on a large network (why auto stops at 2048 states)."""
    import tempfile

    print(f"== compiled loop at Q={q} followers, T={t_end:g} s (fresh cache, fresh process)")
    with tempfile.TemporaryDirectory() as cache:
        env = dict(os.environ, FODESIGN_CACHE_DIR=cache)
        out = subprocess.run([sys.executable, __file__, "--compiled-child", str(q), str(t_end)],
                             capture_output=True, text=True, check=True, env=env)  # fmt: skip
    r = json.loads(out.stdout.strip().splitlines()[-1])
    print(
        f"compile + first run {r['first']:.1f} s (so ~{r['first'] - r['c']:.0f} s of "
        f"compilation); compiled loop {r['c']:.2f} s, Python loop {r['python']:.2f} s: "
        f"x{r['python'] / r['c']:.2f}"
    )


def main() -> None:
    if len(sys.argv) == 4 and sys.argv[1] == "--child":
        _child(int(sys.argv[2]), int(sys.argv[3]))
        return
    if len(sys.argv) == 4 and sys.argv[1] == "--compiled-child":
        _compiled_child(int(sys.argv[2]), float(sys.argv[3]))
        return
    if len(sys.argv) == 4 and sys.argv[1] == "--big-child":
        _big_child(int(sys.argv[2]), float(sys.argv[3]))
        return
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=256_000, help="steps of the scalar run")
    ap.add_argument("--soe-tol", type=float, default=1e-10)
    ap.add_argument("--vector-dim", type=int, default=1000)
    ap.add_argument("--vector-n", type=int, default=8000)
    ap.add_argument("--memory-dim", type=int, default=4000)
    ap.add_argument("--memory-n", type=int, default=256_000)
    ap.add_argument("--skip-memory", action="store_true")
    ap.add_argument("--network", action="store_true", help="only the simulator benchmarks 3-5")
    ap.add_argument("--loop-t", type=float, default=50.0, help="horizon of the closed loop [s]")
    ap.add_argument("--sizes", type=int, nargs="+", default=[5, 20, 50, 100, 200, 500, 1000])
    ap.add_argument("--steps", type=int, default=200, help="steps per size (and twice that)")
    ap.add_argument("--big-q", type=int, default=1000)
    ap.add_argument(
        "--big-t",
        type=float,
        nargs="+",
        default=[2.0, 4.0],
        help="horizons of the big run (the paper's: 50)",
    )
    ap.add_argument(
        "--compiled-q",
        type=int,
        default=0,
        help="only: compile time and speed-up of engine='c' at this many followers",
    )
    args = ap.parse_args()
    print(f"OPENBLAS_NUM_THREADS={os.environ.get('OPENBLAS_NUM_THREADS')}")
    if args.compiled_q:
        bench_compiled(args.compiled_q, 0.5)
        return
    if args.network:
        bench_loop(args.loop_t)
        bench_per_step(args.sizes, args.steps)
        bench_big(args.big_q, args.big_t)
        return
    bench_relaxation(args.n, args.soe_tol)
    bench_vector(args.vector_dim, args.vector_n)
    if not args.skip_memory:
        bench_memory(args.memory_dim, [16_000, args.memory_n])


if __name__ == "__main__":
    main()
