"""Metrics on cases with known answers."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.optimize import minimize

from fodesign.metrics import (
    RmseStream,
    chatter_index,
    containment_metrics,
    decay_fit,
    error_overshoot,
    hull_distance,
    named_windows,
    observer_true_error,
    overshoot,
    rmse,
    settling_time,
)

TRI = np.array([[0.0, 0.0, 0.0], [2.0, 0.0, 0.0], [0.0, 2.0, 0.0]])


def test_point_inside_a_known_hull_has_distance_zero():
    assert hull_distance(np.array([0.5, 0.5, 0.0]), TRI) == pytest.approx(0.0, abs=1e-12)


def test_points_outside_a_known_hull():
    # above the triangle's plane: distance = height
    assert hull_distance(np.array([0.5, 0.5, 3.0]), TRI) == pytest.approx(3.0)
    # beyond the hypotenuse x + y = 2: distance to the line
    assert hull_distance(np.array([2.0, 2.0, 0.0]), TRI) == pytest.approx(math.sqrt(2.0))
    # beyond a vertex
    assert hull_distance(np.array([-1.0, -1.0, 0.0]), TRI) == pytest.approx(math.sqrt(2.0))


def test_two_leaders_segment_and_one_leader_point():
    seg = np.array([[0.0, 0.0], [4.0, 0.0]])
    pts = np.array([[2.0, 1.0], [-3.0, 4.0], [5.0, 0.0]])
    assert np.allclose(hull_distance(pts, seg), [1.0, 5.0, 1.0])
    assert hull_distance(np.array([3.0, 4.0]), np.array([[0.0, 0.0]])) == pytest.approx(5.0)


@settings(max_examples=40, deadline=None)
@given(st.integers(1, 5), st.integers(0, 10_000))
def test_hull_distance_matches_a_generic_qp(r, seed):
    rng = np.random.default_rng(seed)
    v = rng.normal(size=(r, 3))
    p = rng.normal(size=3) * 2

    def obj(lam):
        return np.sum((p - lam @ v) ** 2)

    cons = [{"type": "eq", "fun": lambda lam: lam.sum() - 1.0}]
    res = minimize(obj, np.full(r, 1.0 / r), bounds=[(0, 1)] * r, constraints=cons, tol=1e-14)
    assert hull_distance(p, v) == pytest.approx(math.sqrt(max(res.fun, 0.0)), abs=1e-6)


def test_vectorised_over_time_with_moving_vertices():
    t = np.linspace(0, 1, 11)
    leaders = np.stack([np.stack([t, 0 * t], 1), np.stack([t + 1, 0 * t], 1)], 1)  # (T, 2, 2)
    follower = np.stack([t + 0.5, 0 * t + 2.0], 1)
    assert np.allclose(hull_distance(follower, leaders), 2.0)


def test_first_order_step_settling_time():
    t = np.linspace(0, 10, 100_001)
    err = np.exp(-t)  # error of y = 1 - exp(-t)
    assert settling_time(t, err, 0.02) == pytest.approx(math.log(50), abs=1e-4)
    assert overshoot(1 - err, initial=0.0, final=1.0) == 0.0


def test_second_order_overshoot_formula():
    zeta, wn = 0.3, 2.0
    t = np.linspace(0, 20, 200_001)
    wd = wn * math.sqrt(1 - zeta**2)
    y = 1 - np.exp(-zeta * wn * t) * (
        np.cos(wd * t) + zeta / math.sqrt(1 - zeta**2) * np.sin(wd * t)
    )
    expected = 100 * math.exp(-zeta * math.pi / math.sqrt(1 - zeta**2))
    assert overshoot(y, initial=0.0, final=1.0) == pytest.approx(expected, rel=1e-6)


def test_never_settling_is_inf_and_rmse_is_a_time_average():
    t = np.linspace(0, 1, 11)
    assert settling_time(t, np.ones_like(t), 0.5) == math.inf
    e = np.where(t < 0.5, 2.0, 0.0)
    assert rmse(t, e, after=0.5) == 0.0
    # trapezoid of e^2: 4 on [0, 0.4], a ramp 4 -> 0 on [0.4, 0.5]
    assert rmse(t, e) == pytest.approx(math.sqrt(4 * 0.4 + 2 * 0.1))


def _static_segment_run(t, d):
    """One follower at distance d(t) from the static segment [(0,0,0), (1,0,0)]."""
    leaders = np.broadcast_to(np.array([[0.0, 0, 0], [1.0, 0, 0]]), (t.size, 2, 3))
    follower = np.stack([0.5 + 0 * t, d, 0 * t], 1)[:, None, :]
    return follower, leaders


def test_rmse_and_effort_equal_the_exact_integrals_and_ignore_the_stride():
    T = 4.0
    t = np.linspace(0, T, 40_001)
    F, L = _static_segment_run(t, np.exp(-t))
    u = np.stack([np.exp(-t), np.cos(t), 0 * t], 1)[:, None, :]
    exact_rmse = math.sqrt((1 - math.exp(-2 * T)) / (2 * T))
    exact_effort = (1 - math.exp(-2 * T)) / 2 + T / 2 + math.sin(2 * T) / 4
    got = {k: containment_metrics(t[::k], F[::k], L[::k], controls=u[::k]) for k in (1, 5, 10)}
    assert got[1].rmse == pytest.approx(exact_rmse, rel=1e-7)
    assert got[1].effort == pytest.approx(exact_effort, rel=1e-7)
    for k in (5, 10):
        for key in ("rmse", "effort", "max_abs_u", "rmse_after_transient"):
            assert getattr(got[k], key) == pytest.approx(getattr(got[1], key), rel=1e-3), (k, key)
    # a uniform-sample mean would be a different number: the time weighting is what is tested
    assert got[1].rmse != pytest.approx(math.sqrt(np.mean(np.exp(-t[::400]) ** 2)), rel=1e-3)


def test_windows_follow_the_fault_schedule():
    w = named_windows(50.0, (20.0, 40.0), transient=5.0)
    assert w == {"transient": (0.0, 5.0), "pre_fault": (5.0, 20.0), "fault": (20.0, 40.0),
                 "post_fault": (40.0, 50.0)}  # fmt: skip
    w = named_windows(10.0, (20.0, 40.0), transient=5.0)
    assert w["fault"] is None and w["post_fault"] is None and w["pre_fault"] == (5.0, 10.0)


def _fault_bump(t):
    return np.exp(-5 * t) + np.where((t >= 10) & (t <= 20), 0.2 * np.sin(np.pi * (t - 10) / 10)
                                     ** 2, 0.0)  # fmt: skip


def test_recovery_and_peak_excursion_with_and_without_the_fault():
    t = np.linspace(0, 30, 30_001)
    F, L = _static_segment_run(t, _fault_bump(t))
    on = containment_metrics(t, F, L, band=0.05, schedule=(10.0, 20.0), faults=True)
    off = containment_metrics(t, F, L, band=0.05, schedule=(10.0, 20.0), faults=False)
    # last exit of 0.2 sin^2(pi s / 10) from 0.05: sin^2 = 1/4 at s = 10 - 10/6
    assert on.recovery_time == pytest.approx(10 - 10 / 6, abs=1e-3)
    assert on.peak_excursion == pytest.approx(0.2, abs=1e-6)
    assert off.recovery_time == 0.0 and off.peak_excursion == 0.0 and off.fault is None
    assert on.settling_band_sensitivity.bands == (0.02, 0.05, 0.1)
    # with the bump the whole-record settling is its last exit, and grows as the band shrinks
    sens = on.settling_band_sensitivity
    assert sens.at(0.02) > sens.at(0.05) > sens.at(0.1) > 10
    assert on.rmse_windows.fault > on.rmse_windows.post_fault
    assert on.overshoot_percent == pytest.approx(100 * 0.2, rel=1e-3)  # e(0) = 1


def test_error_overshoot_is_the_largest_re_excursion_after_entry():
    e = np.array([1.0, 0.5, 0.01, 0.3, 0.01, 0.0])
    assert error_overshoot(np.arange(6.0), e, 0.05) == pytest.approx(29.0)
    t = np.linspace(0, 5, 501)
    assert error_overshoot(t, np.exp(-t), 0.05) == 0.0  # monotone decay: no re-excursion


@pytest.mark.parametrize("law", ["exponential", "power"])
def test_decay_law_is_classified(law):
    t = np.linspace(0.01, 50, 5001)
    e = np.exp(-0.4 * t) if law == "exponential" else 2.0 * t**-0.71
    fit = decay_fit(t, e, (2.0, 50.0))
    assert fit.law == law
    if law == "exponential":
        assert fit.exp_rate == pytest.approx(0.4, rel=1e-9)
    else:
        assert fit.power_exponent == pytest.approx(0.71, rel=1e-9)


def test_observer_true_error_against_the_hull_point():
    rng = np.random.default_rng(1)
    v = rng.normal(size=(7, 2, 3))
    xi = np.array([[0.25, 0.75], [1.0, 0.0]])
    target = np.stack([0.25 * v[:, 0] + 0.75 * v[:, 1], v[:, 0]], 1)
    obs = target + 0.1  # every component off by 0.1
    assert np.allclose(observer_true_error(obs, v, xi), 0.1 * math.sqrt(6))


def test_chatter_index_tells_a_smooth_input_from_a_chattering_one():
    t = np.linspace(0, 10, 10_001)
    assert chatter_index(t, np.sin(t)) < 0.01
    assert chatter_index(t, np.sin(t) + 0.1 * (-1.0) ** np.arange(t.size)) > 1.5


def test_metric_functions_reject_unknown_keywords():
    t = np.linspace(0, 1, 11)
    F, L = _static_segment_run(t, np.exp(-t))
    with pytest.raises(TypeError):
        containment_metrics(t, F, L, bandd=0.05)
    with pytest.raises(TypeError):
        rmse(t, np.exp(-t), start=0.5)


@settings(max_examples=40, deadline=None)
@given(
    cuts=st.lists(st.integers(1, 400), min_size=0, max_size=6),
    after=st.floats(0.0, 3.5),
    until=st.one_of(st.none(), st.floats(3.6, 5.0)),
)
def test_rmse_stream_equals_rmse_of_the_whole_record(cuts, after, until):
    t = np.linspace(0.0, 4.0, 401)
    err = np.stack([np.sin(3 * t) + 0.1, np.exp(-t)], axis=1)
    stream = RmseStream(after=after, until=until)
    edges = [0, *sorted(set(cuts)), len(t)]
    for a, b in zip(edges[:-1], edges[1:], strict=True):
        stream.add(t[a:b], err[a:b])
    assert stream.value() == pytest.approx(rmse(t, err, after=after, until=until), rel=1e-12)


def test_rmse_stream_without_a_sample_in_the_window_names_after():
    stream = RmseStream(after=9.0)
    stream.add(np.linspace(0, 1, 5), np.ones(5))
    with pytest.raises(ValueError, match="after"):
        stream.value()
