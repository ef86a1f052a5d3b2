"""The report's runtime sweep (issue 14): ``--scaling-horizon``, both series, the full grid."""

from __future__ import annotations

import math
from types import SimpleNamespace

import pytest

from fodesign.cli import main
from fodesign.errors import ScenarioError
from fodesign.metrics import TRANSIENT, rmse
from fodesign.report import evaluators as ev
from fodesign.report.timing import (
    QUICK_SIZES,
    TAIL_FRACTION,
    check_scaling_horizon,
    quality_window,
    runtime_scaling,
    scaling_horizon,
    sweep_seconds,
)
from fodesign.scenario.synthetic import scaled_scenario
from fodesign.simulation import simulate

BASE = "repaired"


@pytest.fixture(scope="module")
def tiny():
    """Three small networks on 60 steps."""
    return runtime_scaling(BASE, (2, 3, 4), t_end=0.06, horizon_rule="test")


@pytest.mark.parametrize("value", ["-1", "0", "nan", "inf"])
def test_bad_scaling_horizon_exits_2_with_one_line_naming_the_option(tmp_path, capsys, value):
    out = tmp_path / "nothing"
    rc = main(["report", "--quick", "--scaling-horizon", value, "--out", str(out)])
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 2 and len(err) == 1 and "--scaling-horizon" in err[0], err
    assert err[0].startswith("fodesign: error:")
    assert not out.exists()


def test_a_horizon_too_long_for_the_memory_is_refused_before_any_work(
    tmp_path, capsys, monkeypatch
):
    import fodesign.cli
    import fodesign.report.build

    def work(*args, **kwargs):
        raise AssertionError("the refusal must come before any work")

    monkeypatch.setattr(fodesign.cli, "_fair_comparison", work, raising=False)
    monkeypatch.setattr(fodesign.report.build, "_certificates", work)
    out = tmp_path / "nothing"
    rc = main(["report", "--quick", "-q", "--scaling-horizon", "1e6", "--out", str(out)])
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 2 and len(err) == 1 and "--scaling-horizon" in err[0] and "estimated" in err[0]
    assert not out.exists()


def test_memory_check_names_the_largest_network_and_passes_a_short_horizon():
    check_scaling_horizon(BASE, (5, 40), 0.2)  # a few MB
    with pytest.raises(ScenarioError) as exc:
        check_scaling_horizon(BASE, (5, 40), 10.0, limit=2**20)
    assert exc.value.field == "--scaling-horizon" and "Q = 40" in str(exc.value)


def test_tiny_sweep_has_both_series_on_the_full_grid(tiny):
    n = len(tiny.followers)
    assert tiny.history == "soe" and tiny.horizon_rule == "test"
    assert len(tiny.wall_time) == len(tiny.rmse) == len(tiny.grid_points) == n
    assert all(w > 0 for w in tiny.wall_time) and all(tiny.completed)
    steps = round(tiny.t_end / tiny.step)
    assert tiny.grid_points == (steps + 1,) * n  # every solver step, no stride
    assert all(m is not None and m > 0 for m in tiny.soe_modes)


def test_rmse_equals_an_independent_full_grid_recomputation(tiny):
    start, end, after = quality_window(tiny.t_end)
    assert not after and tiny.rmse_window == (start, end)
    assert start == pytest.approx((1 - TAIL_FRACTION) * tiny.t_end) and end == tiny.t_end
    for q, got in zip(tiny.followers, tiny.rmse, strict=True):
        sc = scaled_scenario(q, seed=tiny.seed, base=BASE)
        full = simulate(sc, t_end=tiny.t_end, history="soe", save_every=1)
        want = rmse(full.t, full.containment_error, after=start)
        assert got == pytest.approx(want, rel=1e-12)
        exact = simulate(sc, t_end=tiny.t_end, history="fft")  # the full history: within tol
        assert got == pytest.approx(rmse(exact.t, exact.containment_error, after=start), rel=1e-4)
        strided = simulate(sc, t_end=tiny.t_end, history="soe", save_every=7)
        thin = rmse(strided.t, strided.containment_error, after=start)
        assert abs(thin - got) > 1e-6 * got  # a plotting stride would be detected


def test_quality_window_after_the_transient_when_the_horizon_is_longer():
    assert quality_window(TRANSIENT + 1.0) == (TRANSIENT, TRANSIENT + 1.0, True)
    a, b, after = quality_window(TRANSIENT)
    assert (a, b, after) == (pytest.approx(0.8 * TRANSIENT), TRANSIENT, False)


def test_default_horizon_is_the_longest_that_fits_the_budget():
    sizes = (5, 50, 200)
    from fodesign.report.timing import _states

    s0, per, h = _states(BASE, 0)
    kw = {"states0": s0, "per_follower": per, "step": h}
    for budget in (15.0, 40.0):
        horizon, rule = scaling_horizon(BASE, sizes, budget=budget)
        assert f"{budget:g} s" in rule
        assert sweep_seconds(horizon, sizes, **kw) <= budget
        assert sweep_seconds(horizon + 0.1, sizes, **kw) > budget
    assert sweep_seconds(2.0, sizes, **kw) > sweep_seconds(1.0, sizes, **kw) > 0


def test_runtime_linear_claim_works_on_the_new_data(tiny):
    out = ev.linear(None, SimpleNamespace(scaling=tiny))
    fit = tiny.fit
    assert out.measured == fit.r2 and "history soe" in out.evidence
    ok = fit.r2 >= ev.MIN_R2 and fit.exponent <= ev.SUPERLINEAR
    assert out.verdict == ("holds" if ok else "not reproduced")
    assert math.isfinite(fit.exponent)
    from dataclasses import replace

    blown = replace(tiny, completed=(True, False, True), rmse=(tiny.rmse[0], None, tiny.rmse[2]))
    assert ev.linear(None, SimpleNamespace(scaling=blown)).verdict == "not checkable"


def test_quick_report_records_the_sweep(quick_report):
    sw = quick_report.metrics["scaling"]
    assert sw["followers"] == list(QUICK_SIZES) and sw["history"] == "soe"
    assert len(sw["rmse"]) == len(sw["followers"]) == len(sw["grid_points"])
    assert sw["grid_points"] == [round(sw["t_end"] / sw["step"]) + 1] * len(sw["followers"])
    assert sw["after_transient"] is (sw["t_end"] > TRANSIENT)
    assert quick_report.metrics["options"]["scaling_horizon"] == sw["t_end"]
    assert "RMSE after the transient is undefined" in quick_report.html


def test_a_prepared_size_is_compiled_once_and_the_sweep_compiles_nothing(tmp_path, monkeypatch):
    # the report compiles the sweep's loops in its pool (another process, the shared cache):
    # the sweep, which runs alone and is timed, must then find every library it loads
    from fodesign.compiler import find_compiler
    from fodesign.fde import compiled_build as cb
    from fodesign.report.timing import prepare_size

    try:
        find_compiler(None)
    except Exception:
        pytest.skip("no C compiler")
    monkeypatch.setenv("FODESIGN_CACHE_DIR", str(tmp_path))
    monkeypatch.setattr(cb, "_LOADED", {})
    before = dict(cb.LOAD_STATS)
    assert [prepare_size(BASE, q) for q in (2, 3)] == ["Q = 2", "Q = 3"]
    compiled = cb.LOAD_STATS["compiled"] - before["compiled"]
    assert compiled >= 2  # each size's loop was built here
    monkeypatch.setattr(cb, "_LOADED", {})  # as a fresh process would start
    hits = cb.LOAD_STATS["cache_hits"]
    res = runtime_scaling(BASE, (2, 3), t_end=0.06, engine="c", horizon_rule="test")
    assert res.completed == (True, True)
    assert cb.LOAD_STATS["compiled"] - before["compiled"] == compiled  # nothing new
    assert cb.LOAD_STATS["cache_hits"] - hits == compiled  # every library found in the cache
