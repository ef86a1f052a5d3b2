"""Metrics on cases with known answers."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.optimize import minimize

from fodesign.metrics import (
    containment_metrics,
    error_overshoot,
    hull_distance,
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


def test_never_settling_is_inf_and_rmse_window():
    t = np.linspace(0, 1, 11)
    assert settling_time(t, np.ones_like(t), 0.5) == math.inf
    e = np.where(t < 0.5, 2.0, 0.0)
    assert rmse(t, e, after=0.5) == 0.0
    assert rmse(t, e) == pytest.approx(math.sqrt(4 * 5 / 11))


def test_error_overshoot_counts_a_return_after_entering_the_band():
    e = np.array([1.0, 0.5, 0.01, 0.3, 0.01, 0.0])
    assert error_overshoot(np.arange(6.0), e, 0.05) == pytest.approx(25.0)


def test_containment_metrics_rejection_times():
    t = np.linspace(0, 30, 30_001)
    leaders = np.zeros((t.size, 1, 1))
    # error decays, jumps at the fault onset t=10, jumps again at clearance t=20
    e = (
        np.exp(-5 * t)
        + np.where(t >= 10, np.exp(-5 * (t - 10)), 0)
        + np.where(t >= 20, np.exp(-2 * (t - 20)), 0)
    )
    m = containment_metrics(t, e[:, None, None], leaders, band=0.05, fault_window=(10.0, 20.0))
    assert m.rejection_onset == pytest.approx(math.log(20) / 5, abs=1e-3)
    # after clearance both decaying terms matter; solve numerically
    tail = t >= 20
    ref = settling_time(t[tail], e[tail], 0.05, start=20.0)
    assert m.rejection_clearance == pytest.approx(ref, abs=1e-9)
