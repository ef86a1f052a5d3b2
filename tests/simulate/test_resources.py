"""Sizes before allocating: the estimate, the refusal, and the estimate against a measurement."""

from __future__ import annotations

import io
import subprocess
import sys
import textwrap
import tracemalloc
from pathlib import Path

import pytest

import fodesign
from fodesign.errors import ResourceError
from fodesign.simulation import estimate_run, simulate, text_progress
from fodesign.simulation import resources as res
from fodesign.symbolic.network import layout_of

ROOT = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="module")
def paper():
    return fodesign.load_scenario("paper")


def test_estimate_is_arithmetic_on_steps_and_states():
    est = estimate_run(1e12, 1e-3, 206)
    assert est.steps == pytest.approx(1e15) and est.states == 206
    # (N + 1) rows of the per-step cost, plus the fixed part
    per_row = (res.BYTES_PER_STEP_STATE + res.BYTES_PER_KEPT_ROW_STATE) * 206 + res.BYTES_PER_STEP
    chunk = res.CHUNK_ROWS * res.BYTES_PER_CHUNK_STATE * 206
    assert est.bytes == pytest.approx((1e15 + 1) * per_row + chunk + res.BYTES_FIXED)
    tiny = estimate_run(50.0, 1e-300, 206)  # no overflow, no allocation: just a huge number
    assert tiny.steps == pytest.approx(5e301) and tiny.bytes > 1e304
    assert "EiB" in res.format_bytes(est.bytes) and res.format_bytes(512) == "512 B"


def _peak_bytes(scenario, t_end: float) -> int:
    tracemalloc.start()
    base = tracemalloc.get_traced_memory()[0]
    try:
        simulate(scenario, t_end=t_end)
        return tracemalloc.get_traced_memory()[1] - base
    finally:
        tracemalloc.stop()


def test_soe_estimate_bounds_the_measured_memory():
    # a synthetic network with the paper's delays (the ring buffer of the largest, 0.5 s)
    from fodesign.scenario.synthetic import scaled_scenario

    sc = scaled_scenario(20, seed=20, base="repaired")
    simulate(sc, t_end=0.01, history="soe")
    tracemalloc.start()
    try:
        tr = simulate(sc, t_end=0.6, history="soe", save_every=600)
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    est = estimate_run(0.6, sc.simulation.step, tr.y.shape[1], history="soe", save_every=600)
    assert peak <= est.bytes <= peak + res.BYTES_FIXED + 16 * 1024 * tr.y.shape[1], (peak, est)


def test_estimate_bounds_the_measured_memory():
    # numpy's allocations are traced. Beyond the solver's first block of rows the peak grows
    # linearly in the steps: the estimate's slope must cover the measured one without
    # overstating it by more than half, and the whole estimate must cover each peak
    sc = fodesign.load_scenario("repaired")
    simulate(sc, t_end=0.01)  # build caches outside the measurement
    h, dim = sc.simulation.step, layout_of(sc).size
    n1, n2 = res.CHUNK_ROWS + 1000, 2 * res.CHUNK_ROWS + 2000
    p1, p2 = _peak_bytes(sc, n1 * h), _peak_bytes(sc, n2 * h)
    e1, e2 = estimate_run(n1 * h, h, dim).bytes, estimate_run(n2 * h, h, dim).bytes
    slope, est = (p2 - p1) / (n2 - n1), (e2 - e1) / (n2 - n1)
    est -= res.BYTES_PER_KEPT_ROW_STATE * dim  # post-processing tracemalloc does not see
    assert slope <= est <= 1.5 * slope, (slope, est)
    assert p1 <= e1 and p2 <= e2


@pytest.mark.parametrize(("options", "field", "steps"), [
    ({"step": 1e-300}, "simulation.step", "5e+301 steps"),
    ({"t_end": 1e12}, "simulation.t_end", "1e+15 steps"),
])  # fmt: skip
def test_oversized_runs_are_refused_before_allocating(options, field, steps):
    # under a 2 GiB address-space limit: the refusal must come before any large allocation
    code = textwrap.dedent(f"""
        import resource, sys
        resource.setrlimit(resource.RLIMIT_AS, (2 * 2**30, 2 * 2**30))
        import fodesign
        from fodesign.errors import ResourceError
        sc = fodesign.load_scenario("paper")
        before = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
        try:
            fodesign.simulate(sc, **{options!r})
        except ResourceError as exc:
            grown = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss - before
            print(exc.field, "|", exc, "|", grown)
            sys.exit(0)
        sys.exit("no ResourceError")
    """)
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=ROOT,
                         timeout=300)  # fmt: skip
    assert out.returncode == 0, out.stderr[-2000:]
    got_field, message, grown_kib = out.stdout.strip().split(" | ")
    assert got_field == field
    assert "needs " in message and f"for {steps} x 206 states; at most" in message
    assert int(grown_kib) < 64 * 1024  # nothing near the estimate was touched (KiB)


def test_memory_limit_is_the_callers_to_raise(paper):
    est = estimate_run(0.05, paper.simulation.step, layout_of(paper).size)
    with pytest.raises(ResourceError) as exc:
        simulate(paper, t_end=0.05, memory_limit=est.bytes / 2)
    assert exc.value.field == "simulation.t_end" and exc.value.exit_code == 2
    tr = simulate(paper, t_end=0.05, memory_limit=est.bytes * 2)
    assert tr.t[-1] == pytest.approx(0.05)


def test_a_long_run_announces_its_estimate(paper, monkeypatch):
    import fodesign.simulation.driver as driver

    monkeypatch.setattr(driver, "ANNOUNCE_AFTER", 0.0)  # every run counts as long here
    log = io.StringIO()
    simulate(paper, t_end=0.02, progress=text_progress(log, delay=60.0))
    first = log.getvalue().splitlines()[0]
    assert first.startswith("simulate: estimated ") and "20 steps x 206 states" in first


def test_soe_estimate_is_the_solvers_history_plus_the_kept_rows():
    from fodesign.fde import HISTORIES

    a = estimate_run(50.0, 1e-3, 40_006, history="soe", save_every=50_000, n_orders=2)
    b = estimate_run(500.0, 1e-3, 40_006, history="soe", save_every=500_000, n_orders=2)
    fft = estimate_run(50.0, 1e-3, 40_006, history="fft")
    hist = HISTORIES["soe"].memory(50_000, 40_006, 2, 1e-10)
    # the history, two saved rows (first and last: solver, Trajectory, post-processing)
    # and the per-state buffers of a short run
    rest = (
        2 * res.BYTES_PER_SAVED_ROW_STATE * 40_006
        + res.BYTES_PER_STATE_SHORT * 40_006
        + res.BYTES_FIXED
    )
    assert a.bytes == pytest.approx(hist + rest, rel=1e-3)
    assert b.bytes < 1.1 * a.bytes  # ten times the steps, the same memory (modes ~ log T/h)
    assert fft.bytes > 20 * a.bytes and a.history == "soe" and fft.history == "fft"
    assert a.seconds > estimate_run(50.0, 1e-3, 40_006).seconds  # the recurrences cost time
    with pytest.raises(ValueError, match="history"):
        estimate_run(1.0, 1e-3, 206, history="fast")


def _history_peak(dim: int, n_steps: int, runs: list, orders: list) -> int:
    """Traced peak bytes of the ``fft`` history of ``dim`` states over ``n_steps`` steps: its
    make (F, the lag arrays, their start-up) and every step's lags and push (the squares)."""
    import numpy as np

    from fodesign.fde import HISTORIES
    from fodesign.fde.base import HistorySetup

    rng = np.random.default_rng(0)
    y0, f0, fm = rng.standard_normal((3, dim))
    tracemalloc.start()
    base = tracemalloc.get_traced_memory()[0]
    try:
        setup = HistorySetup(orders=orders, runs=runs, h=1e-3, n_steps=n_steps, y0=y0, f0=f0,
                             soe_tol=1e-6)  # fmt: skip
        hist = HISTORIES["fft"].make(setup)
        for m in range(1, n_steps + 1):
            hist.lags(m)
            hist.push(m, fm)
        return tracemalloc.get_traced_memory()[1] - base
    finally:
        tracemalloc.stop()


def test_fft_estimate_counts_what_the_history_allocates_on_a_wide_network():
    """Issue 25, class 10: a 1000-follower simulate picked ``fft`` (its estimate fit) and
    peaked above it. The history's own allocation, traced on a wide layout (4006 states in two
    orders, as followers and leaders; squares up to 512 rows: Toeplitz products and FFTs),
    plus the solver's stored y (8 B per row and state) must fit the per-row part of the
    estimate, and so must the same bytes per row and state at 1000 followers (40 006 states,
    T = 2 s, the run of the issue) -- arithmetic, no RSS."""
    dim, n = 4006, 1100
    runs = [(slice(0, dim - 6), 0), (slice(dim - 6, dim), 1)]  # followers, then leaders
    peak = _history_peak(dim, n, runs, [0.85, 1.0])
    rows = n + 1
    per_row_state = peak / (rows * dim)
    assert per_row_state > 24, "F and both lag arrays are allocated: the measurement is real"
    # the per-row terms alone, without BYTES_FIXED (CasADi's): they cover the scratch too
    budget = res.BYTES_PER_STEP_STATE * rows * dim + res.BYTES_PER_STEP * rows
    assert peak + 8 * rows * dim <= budget, (per_row_state, res.BYTES_PER_STEP_STATE)
    # at the size, the estimate of the whole run covers these bytes, the Trajectory's
    # copy of every kept row (8 B) and the solver's delay blocks (counted by CHUNK rows)
    wide, steps = 40_006, 2000
    est = estimate_run(2.0, 1e-3, wide)
    assert est.steps == steps and est.history == "fft"
    need = (per_row_state + 8 + 8) * (steps + 1) * wide
    assert need + min(steps + 1, res.CHUNK_ROWS) * res.BYTES_PER_CHUNK_STATE * wide <= est.bytes
