"""Short-memory (sum-of-exponentials) history: kernel bound, weights, agreement with fft."""

from __future__ import annotations

import math
import tracemalloc

import numpy as np
import pytest

from fodesign.fde import HISTORIES, FdeInputError, solve
from fodesign.fde.base import HistorySetup
from fodesign.fde.soe import kernel, kernel_on, soe_kernel, soe_nodes
from fodesign.fde.soe_history import LOCAL, SoeHistory
from fodesign.fde.weights import kernels

from .fde_support import ml_relaxation
from .test_delays import (
    ALPHA,
    Y0,
    d_scalar,
    d_vector,
    g_fun,
    make_problem,
    tau_vector,
    y_exact,
)


def _dense(dt_min, horizon, n=60_000):
    return np.concatenate([[dt_min, horizon], np.geomspace(dt_min, horizon, n)])


@pytest.mark.parametrize("alpha", [0.1, 0.5, 0.85, 0.99])
@pytest.mark.parametrize("tol", [1e-4, 1e-8, 1e-12])
def test_kernel_meets_its_stated_bound_on_a_dense_grid(alpha, tol):
    dt_min, horizon = 8e-3, 300.0
    k = soe_kernel(alpha, dt_min=dt_min, horizon=horizon, tol=tol)
    tau = _dense(dt_min, horizon)
    err = np.abs(k(tau) - kernel(alpha, tau)) / kernel(alpha, tau)
    assert err.max() <= k.bound <= tol
    # not a loose bound: the measured error is within a few x of it
    assert err.max() >= k.bound / 20
    assert k.rates[0] == 0.0 and np.all(np.diff(k.rates) > 0) and np.all(k.weights > 0)


def test_modes_grow_with_accuracy_and_range_but_only_logarithmically():
    n = [soe_kernel(0.5, dt_min=1e-3, horizon=10.0**e, tol=1e-10).n_modes for e in (1, 3, 5)]
    assert n[0] < n[1] < n[2] < 2 * n[0]
    m = [soe_kernel(0.5, dt_min=1e-3, horizon=10.0, tol=t).n_modes for t in (1e-4, 1e-8, 1e-12)]
    assert m[0] < m[1] < m[2]


def test_one_node_set_serves_mixed_orders_and_alpha_one_is_exact():
    nodes = soe_nodes([0.3, 0.9, 1.0], dt_min=1e-2, horizon=50.0, tol=1e-9)
    tau = _dense(1e-2, 50.0, 20_000)
    for a in (0.3, 0.9):
        k = kernel_on(nodes, a)
        assert k.relative_error(tau).max() <= k.bound <= 1e-9
    one = kernel_on(nodes, 1.0)
    assert one.bound == 0.0 and np.array_equal(one(tau), np.ones_like(tau))


@pytest.mark.parametrize("alpha", [0.3, 0.8])
def test_product_weights_beyond_the_local_window_within_the_bound(alpha):
    # the SOE's predictor/corrector weights at distance d > LOCAL against the exact ones
    N, h = 3000, 1e-2
    setup = HistorySetup(
        orders=[alpha],
        runs=[(slice(0, 1), 0)],
        h=h,
        n_steps=N,
        y0=np.zeros(1),
        f0=np.zeros(1),
        soe_tol=1e-9,
    )
    hist = SoeHistory(setup)
    K, B = hist.K, hist.B
    d = np.arange(B + 1, N + 1)
    powers = hist.q[:, 0][None, :] ** (d - B - 1)[:, None]  # phase 0: newest source at B + 1
    approx_p = powers @ hist.W[0][0, 0, :K]
    approx_c = powers @ hist.W[0][0, 1, :K]
    ex = kernels(alpha, h, N + 1)
    bound = hist.kernels[0].bound
    assert np.max(np.abs(approx_p / ex.pred[d] - 1)) <= bound + 1e-13
    assert np.max(np.abs(approx_c / ex.corr[d] - 1)) <= bound + 1e-13
    # the exact window of step m: sources (b−1)B .. m−1 with their exact weights, in the
    # slots j mod 2B; the slots of j ≥ m (stale values) weigh nothing
    for m in (3, B + 5, 7 * B + 2):
        loc = hist.W[0][m % (2 * B), :, K : K + 2 * B]
        first = (m // B - 1) * B
        want = np.zeros((2, 2 * B))
        for j in range(first, m):
            want[:, j % (2 * B)] = ex.pred[m - j], ex.corr[m - j]
        assert np.array_equal(loc, want)
        # the modes' weights at this phase: newest source at distance B + m % B + 1
        dd = B + m % B + 1
        assert hist.W[0][m % (2 * B), 0, :K] @ np.ones(K) == pytest.approx(
            hist.W[0][0, 0, :K] @ hist.q[:, 0] ** (dd - B - 1), rel=1e-14
        )


@pytest.mark.parametrize("method", ["pece", "trapezoid"])
@pytest.mark.parametrize("alpha", [0.3, 0.5, 0.85])
def test_relaxation_against_mittag_leffler_within_fft_error_plus_tol(method, alpha):
    # D^α y = −y over a long horizon (N = 4000): the SOE error adds at most soe_tol
    T, h, tol = 40.0, 1e-2, 1e-7
    exact = ml_relaxation(h * np.arange(round(T / h) + 1), alpha)
    fft = solve(lambda t, y: -y, [1.0], alpha, T, h, method=method)
    soe = solve(lambda t, y: -y, [1.0], alpha, T, h, method=method, history="soe", soe_tol=tol)
    e_fft = np.abs(fft.y[:, 0] - exact).max()
    e_soe = np.abs(soe.y[:, 0] - exact).max()
    assert e_soe <= e_fft + tol
    # the per-step perturbation is bounded; for this dissipative problem it is not amplified
    assert np.abs(soe.y - fft.y).max() <= soe.stats["history_error_bound"]
    assert soe.stats["soe_kernel_bound"] <= tol and soe.stats["soe_modes"] < 80


@pytest.mark.parametrize("tol", [1e-4, 1e-10])
@pytest.mark.parametrize("method", ["pece", "trapezoid"])
def test_soe_agrees_with_fft_on_delay_and_window_problems(method, tol):
    f = make_problem(d_vector, tau_vector)
    kw = dict(delay=d_vector, window=tau_vector, g=g_fun, method=method)
    fft = solve(f, Y0, ALPHA, 2.0, 1 / 400, **kw)
    soe = solve(f, Y0, ALPHA, 2.0, 1 / 400, history="soe", soe_tol=tol, **kw)
    diff = np.abs(soe.y - fft.y).max()
    assert 0 < diff <= soe.stats["history_error_bound"]
    assert np.abs(soe.y - y_exact(soe.t).T).max() < 1e-4


def _tau_scalar(t):
    return 0.3 + 0.2 * np.sin(3 * t)


@pytest.mark.parametrize("method", ["pece", "trapezoid"])
@pytest.mark.parametrize("shape", ["scalar", "vector"])
def test_save_every_keeps_rows_and_ring_buffers_reproduce_the_full_run(shape, method):
    # delays read ring buffers when not every step is kept: identical arithmetic, same values
    delay, window = (d_scalar, _tau_scalar) if shape == "scalar" else (d_vector, tau_vector)
    f = make_problem(delay, window)
    kw = dict(delay=delay, window=window, g=g_fun, history="soe", method=method)
    h = 2e-3
    full = solve(f, Y0, ALPHA, 1.5, h, **kw)
    part = solve(f, Y0, ALPHA, 1.5, h, save_every=7, **kw)
    assert np.array_equal(part.t[:-1], full.t[::7]) and part.t[-1] == full.t[-1]
    assert np.array_equal(part.y[:-1], full.y[::7]) and np.array_equal(part.y[-1], full.y[-1])
    reach = max(max(np.max(delay(t)), np.max(window(t))) for t in full.t)
    rows = part.stats["delay_buffer_rows"]
    assert reach / h + 3 <= rows <= reach / h + 10 < 751 / 2  # wraps twice at least
    assert full.stats["delay_buffer_rows"] == 751  # the full output doubles as the buffer


@pytest.mark.parametrize("delayed", [False, True])
def test_soe_memory_does_not_grow_with_the_number_of_steps(delayed):
    dim = 1500 if not delayed else 400
    lam = np.linspace(0.5, 2.0, dim)
    base = np.linspace(0.02, 0.05, dim)
    kw = dict(delay=lambda t: base * (1.0 + 0.5 * np.sin(t))) if delayed else {}

    def f(t, y, *rest):
        return -lam * y + (0.1 * rest[0] if rest else 0.0)

    def peak(n):
        tracemalloc.start()
        solve(f, np.ones(dim), 0.5, n * 1e-3, 1e-3, history="soe", save_every=n, **kw)
        p = tracemalloc.get_traced_memory()[1]
        tracemalloc.stop()
        return p

    small, large = peak(1000), peak(16000)
    # 16x the steps: a full history would hold 16x the rows; the modes grow by a few (and the
    # delay's stencil blocks are bounded by LAZY_CHUNK rows, not N)
    assert large <= 1.15 * small, (small, large)
    assert large < 0.25 * HISTORIES["fft"].memory(16000, dim, 1, 1e-10)


def test_auto_picks_soe_when_the_full_history_exceeds_the_budget():
    kw = dict(history="auto")
    a = solve(lambda t, y: -y, np.ones(10), 0.5, 1.0, 1e-3, **kw)
    need = HISTORIES["fft"].memory(1000, 10, 1, 1e-10)
    b = solve(lambda t, y: -y, np.ones(10), 0.5, 1.0, 1e-3, memory_budget=need - 1, **kw)
    assert a.stats["history"] == "fft" and b.stats["history"] == "soe"
    assert b.stats["history_memory_estimate"] < need
    assert set(HISTORIES) >= {"fft", "naive", "soe"}


def test_mixed_orders_with_an_integer_order_component():
    lam = np.array([1.0, 0.5, 2.0])
    alpha = [0.4, 1.0, 0.7]
    s = solve(lambda t, y: -lam * y, np.ones(3), alpha, 30.0, 1e-2, history="soe")
    r = solve(lambda t, y: -lam * y, np.ones(3), alpha, 30.0, 1e-2)
    assert np.abs(s.y - r.y).max() <= s.stats["history_error_bound"]
    # the α = 1 component is the product trapezoid of y' = −y/2: exact SOE, no added error
    assert np.abs(s.y[:, 1] - r.y[:, 1]).max() <= 1e-13


@pytest.mark.parametrize(
    "kwargs, field",
    [
        (dict(soe_tol=0.0), "soe_tol"),
        (dict(soe_tol=0.5), "soe_tol"),
        (dict(soe_tol=1e-15), "soe_tol"),
        (dict(memory_budget=-1.0), "memory_budget"),
        (dict(save_every=0), "save_every"),
        (dict(save_every=2.5), "save_every"),
        (dict(history="SOE"), "history"),
    ],
)
def test_bad_history_options_name_the_field(kwargs, field):
    with pytest.raises(FdeInputError) as e:
        solve(lambda t, y: -y, [1.0], 0.5, 1.0, 0.1, **kwargs)
    assert e.value.field == field


def test_history_error_bound_scales_with_the_solution_size():
    # the bound is ε T^α/Γ(α+1) max|f|: ten times the data, ten times the bound
    a = solve(lambda t, y: -y, [1.0], 0.5, 10.0, 1e-2, history="soe")
    b = solve(lambda t, y: -y, [10.0], 0.5, 10.0, 1e-2, history="soe")
    ratio = b.stats["history_error_bound"] / a.stats["history_error_bound"]
    assert ratio == pytest.approx(10.0, rel=1e-12)
    eps = a.stats["soe_kernel_bound"]
    assert a.stats["history_error_bound"] == pytest.approx(
        eps * (10.0 + 1e-2) ** 0.5 / math.gamma(1.5), rel=1e-12
    )
    assert a.stats["soe_local_steps"] == LOCAL


def test_lazy_samples_reproduce_the_stored_ones():
    # short-memory runs re-evaluate vector d, τ per block instead of storing N rows
    from fodesign.fde.delay_samples import CHUNK, sample

    def tau(t):
        return np.array([0.0, 0.3 * np.sin(t), 0.2 + 0.1 * np.cos(3 * t)])

    tau.grid = lambda ts: np.stack([tau(t) for t in ts])  # the chunked path
    n = 2 * CHUNK + 123
    for fn in (tau, lambda t: tau(t)):
        kept = sample(fn, 1e-3, n, 3, "window", "abs")
        lazy = sample(fn, 1e-3, n, 3, "window", "abs", keep=False)
        assert lazy.values is None and list(lazy.cols) == list(kept.cols) == [1, 2]
        assert np.array_equal(lazy.applied, kept.applied) and lazy.vmax == kept.vmax
        for a, b in ((0, 10), (CHUNK - 5, CHUNK + 5), (2 * CHUNK, n)):
            assert np.array_equal(lazy.rows(a, b), kept.values[a:b])
