"""``simulate(history=...)``: the short-memory Caputo history through the simulator (issue 14)."""

from __future__ import annotations

import tracemalloc

import numpy as np
import pytest

import fodesign
from fodesign.errors import ResourceError, ScenarioError
from fodesign.simulation import estimate_run, simulate
from fodesign.symbolic.network import layout_of


@pytest.fixture(scope="module")
def repaired():
    return fodesign.load_scenario("repaired")


def test_soe_follows_fft_on_the_closed_loop(repaired):
    # same saved grid; the SOE kernel's error (tol 1e-10) is far below 1e-6 of the trajectory
    full = simulate(repaired, t_end=1.0, save_every=50)
    short = simulate(repaired, t_end=1.0, save_every=50, history="soe")
    assert full.options.history == "fft" and short.options.history == "soe"
    stats = short.options.solver_stats
    assert stats.history == "soe" and stats.soe_modes > 0 and stats.save_every == 50
    assert full.options.solver_stats.save_every == 1  # fft: thinned by the driver
    np.testing.assert_array_equal(short.t, full.t)
    scale = np.abs(full.y).max()
    assert np.abs(short.y - full.y).max() <= 1e-6 * scale
    assert np.abs(short.y - full.y).max() > 0  # two different histories were run
    np.testing.assert_allclose(short.controls, full.controls, rtol=0, atol=1e-6 * scale)


def test_a_looser_soe_tol_uses_fewer_modes(repaired):
    tight = simulate(repaired, t_end=0.2, history="soe", soe_tol=1e-12)
    loose = simulate(repaired, t_end=0.2, history="soe", soe_tol=1e-4)
    assert loose.options.solver_stats.soe_modes < tight.options.solver_stats.soe_modes


def _peak(scenario, **kw) -> int:
    tracemalloc.start()
    base = tracemalloc.get_traced_memory()[0]
    try:
        simulate(scenario, **kw)
        return tracemalloc.get_traced_memory()[1] - base
    finally:
        tracemalloc.stop()


def test_soe_memory_does_not_grow_with_the_steps(repaired):
    simulate(repaired, t_end=0.01, history="soe")  # caches outside the measurement
    soe1 = _peak(repaired, t_end=1.5, history="soe", save_every=3000)
    soe2 = _peak(repaired, t_end=3.0, history="soe", save_every=3000)
    fft1 = _peak(repaired, t_end=1.5, save_every=3000)
    fft2 = _peak(repaired, t_end=3.0, save_every=3000)
    rows = 1500 * layout_of(repaired).size * 32  # y, f and two lag sums of 1500 more steps
    assert fft2 - fft1 >= rows, (fft1, fft2)  # the full history grows with the steps
    assert soe2 - soe1 <= 0.1 * rows, (soe1, soe2)  # the short one does not


def test_auto_picks_soe_when_the_full_history_does_not_fit(repaired):
    dim, h = layout_of(repaired).size, repaired.simulation.step
    fft = estimate_run(1.5, h, dim, history="fft", save_every=500).bytes
    soe = estimate_run(1.5, h, dim, history="soe", save_every=500, n_orders=3).bytes
    assert soe < fft - 2**20
    kw = {"t_end": 1.5, "history": "auto", "save_every": 500}
    small = simulate(repaired, memory_limit=fft - 2**20, **kw)
    big = simulate(repaired, memory_limit=fft + 2**20, **kw)
    assert small.options.history == "soe" and big.options.history == "fft"


def test_refusal_names_history_soe_when_it_would_fit(repaired):
    with pytest.raises(ResourceError) as exc:
        simulate(repaired, t_end=1e4, save_every=10**6, memory_limit=2**30)
    msg = str(exc.value)
    assert exc.value.exit_code == 2 and "needs " in msg and "history: soe" in msg
    with pytest.raises(ResourceError) as exc:  # soe keeps every step here: no way out named
        simulate(repaired, t_end=1e4, save_every=1, memory_limit=2**30)
    assert "history: soe" not in str(exc.value)
    with pytest.raises(ResourceError) as exc:  # asked for soe, still too large
        simulate(repaired, t_end=1e4, history="soe", memory_limit=2**30)
    assert "history: soe" not in str(exc.value)


@pytest.mark.parametrize(("kw", "field"), [
    ({"history": "fast"}, "history"), ({"history": 3}, "history"),
    ({"soe_tol": 0.0}, "soe_tol"), ({"soe_tol": 1.0}, "soe_tol"), ({"soe_tol": "x"}, "soe_tol"),
])  # fmt: skip
def test_bad_history_options_name_the_field(repaired, kw, field):
    with pytest.raises(ScenarioError) as exc:
        simulate(repaired, t_end=0.01, **kw)
    assert exc.value.field == field


def test_unknown_keyword_is_rejected(repaired):
    with pytest.raises(TypeError):
        simulate(repaired, t_end=0.01, histroy="soe")


def test_scenario_history_is_the_default(repaired):
    from dataclasses import replace

    sc = replace(repaired, simulation=replace(repaired.simulation, history="soe", soe_tol=1e-6))
    tr = simulate(sc, t_end=0.05)
    assert tr.options.history == "soe" and tr.options.solver_stats.soe_tol == 1e-6
    assert simulate(sc, t_end=0.05, history="fft").options.history == "fft"
