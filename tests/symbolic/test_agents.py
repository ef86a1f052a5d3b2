"""Plants, faults and leaders against the paper's section-5 equations written out in numpy."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
import sympy as sp

from fodesign.scenario.model import FaultWindow
from fodesign.symbolic import distributed_integrand, fault_map, follower_plant, leader_dynamics
from fodesign.symbolic.agents import plant_function

A = np.array([[0, -1, 0], [1, 1, 0], [0, 0, -5]], dtype=float)


# The paper's example (section 5), typed from the text, not from the scenario file.
def g1(i, sd, t):
    x1, x2, x3 = sd
    return [
        [np.sin(x1), x2, x3**2],
        [np.cos(x1), x2, x3],
        [x1, np.sin(x2), x3],
        [x1**2 - 0.3 * np.cos(t) ** 2, np.sin(x2), np.log(1 + x3)],
        [np.sin(x1), x2, np.cos(x3)],
    ][i]


def g2(i, s):
    x1, x2, x3 = s
    return [
        [np.exp(-x1), np.cos(x2), x3],
        [x1**2, np.exp(-x2), np.sin(x3)],
        [np.exp(-x1), x2, np.cos(x3)],
        [np.exp(x1), x2, np.cos(x3)],
        [x1**3, np.exp(-x2), x3],
    ][i]


def delta(i, s, t):
    return [
        np.tanh(s) + [np.cos(2 * t), np.sin(2 * t), 0],
        6 * np.sin(3 * s),
        0.7 * np.sin(2.5 * s) + [0.2, -0.3, 0.02],
        np.cos(s) ** 3,
        np.cos(3 * s) * np.sin(s),
    ][i]


def u_fault(i, u, t):
    return 0.55 * u + 0.1 * (i + 1) if 20 <= t <= 40 else u


DELAYS = [
    lambda t: 0.5 * np.sin(t) ** 2, lambda t: 0.4 * np.cos(t) ** 2, lambda t: 0.3 * np.exp(-t),
    lambda t: 0.3 * np.cos(t) ** 2, lambda t: 0.2 * np.sin(t) ** 2,
]  # fmt: skip


def paper_rhs(i, t, s, sd, z, u, faults=True):
    uf = u_fault(i, u, t) if faults else u
    return A @ s + np.array(g1(i, sd, t)) + z + np.array([s[0] ** 2, 0, 0]) + uf + delta(i, s, t)


@pytest.mark.parametrize("faults", [True, False])
def test_plant_matches_paper_equations(paper, faults):
    rng = np.random.default_rng(0)
    for i in range(5):
        f = follower_plant(paper, i, faults=faults)
        for t in [*rng.uniform(0, 50, 6), 20.0, 40.0, 19.999, 40.001]:
            s, sd, z, u = (rng.normal(0, 2, 3) for _ in range(4))
            sd[2] = abs(sd[2])  # log(1 + s) of g_41 needs s > -1
            want = paper_rhs(i, t, s, sd, z, u, faults)
            got = np.asarray(f(t, s, sd, z, u)).ravel()
            np.testing.assert_allclose(got, want, rtol=1e-13, atol=1e-13)


def test_integrands_match_paper(paper):
    rng = np.random.default_rng(1)
    for i in range(5):
        f = distributed_integrand(paper, i)
        for s in rng.normal(0, 2, (5, 3)):
            np.testing.assert_allclose(np.asarray(f(s)).ravel(), g2(i, s), rtol=1e-14)
        t = 1.3
        d = float(sp.lambdify(sp.Symbol("t", real=True), paper.followers[i].delay)(t))
        assert d == pytest.approx(DELAYS[i](t), rel=1e-14)


def test_fault_map_windows(paper):
    f = fault_map(paper, 2)  # F3: 0.55 u + 0.3 on [20, 40]
    u = np.array([1.0, -2.0, 4.0])
    for t in (0.0, 19.99, 40.01, 55.0):
        np.testing.assert_array_equal(np.asarray(f(t, u)).ravel(), u)
    for t in (20.0, 31.0, 40.0):  # the window is closed
        np.testing.assert_allclose(np.asarray(f(t, u)).ravel(), 0.55 * u + 0.3, rtol=1e-15)


def test_overlapping_windows_multiply_and_add(paper):
    t_ = sp.Symbol("t", real=True)
    windows = (
        FaultWindow(start=1.0, end=3.0, effectiveness=0.5, bias=(sp.Float(1.0), 0, 0)),
        FaultWindow(start=2.0, end=float("inf"), effectiveness=0.8, bias=(sp.cos(t_),) * 3),
    )
    f0 = dataclasses.replace(paper.followers[0], faults=windows)
    sc = dataclasses.replace(paper, followers=(f0, *paper.followers[1:]))
    f = fault_map(sc, 0)
    u = np.array([2.0, 3.0, -1.0])
    cases = {
        0.5: u,
        1.5: 0.5 * u + [1, 0, 0],
        2.5: 0.4 * u + [1, 0, 0] + np.cos(2.5),
        10.0: 0.8 * u + np.cos(10.0),
    }
    for t, want in cases.items():
        np.testing.assert_allclose(np.asarray(f(t, u)).ravel(), want, rtol=1e-14)
    # the plant applies the same map; faults=False switches it off
    fp = plant_function(f0, 3, faults=True)
    fn = plant_function(f0, 3, faults=False)
    s = np.array([0.1, 0.2, 0.3])
    diff = np.asarray(fp(2.5, s, s, s, u) - fn(2.5, s, s, s, u)).ravel()
    np.testing.assert_allclose(diff, cases[2.5] - u, rtol=1e-14)


def test_leaders_are_the_fractional_lorenz_system(paper):
    rng = np.random.default_rng(2)
    for k in range(2):
        f = leader_dynamics(paper, k)
        for v in rng.normal(0, 10, (5, 3)):
            want = [10 * (v[1] - v[0]), 28 * v[0] - v[1] - v[0] * v[2], v[0] * v[1] - 8 / 3 * v[2]]
            np.testing.assert_allclose(np.asarray(f(0.0, v)).ravel(), want, rtol=1e-14)
    with pytest.raises(ValueError, match="leader index"):
        leader_dynamics(paper, 2)
