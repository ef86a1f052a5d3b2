"""Controller outputs against an independent numpy implementation of (6), (7), (9), (15)-(17)."""

from __future__ import annotations

import dataclasses

import casadi as ca
import numpy as np
import pytest

from fodesign.symbolic import CONTROLLER_INPUTS, CONTROLLER_OUTPUTS, follower_controller
from fodesign.symbolic.controller import projection_expression
from tests.symbolic.reference import np_basis, np_controller


# ----------------------------------------------------------------------------- cases
def random_case(sc, i, rng, mode):
    """Random inputs; ``mode`` puts Xi outside the bound with an outward/inward update."""
    n, nr = sc.n_state, sc.fuzzy.n_rules
    c = sc.controller
    s = rng.normal(0, 8, n)
    obs_all = rng.normal(0, 8, (sc.n_followers, n))
    lead_all = rng.normal(0, 8, (sc.n_leaders, n))
    obs = obs_all[i]
    e = s - obs
    L, R = np_basis(sc.fuzzy, s)
    xs = []
    for B in (L, R):
        if mode == "random":
            x = rng.normal(0, 1, (nr, n))
        else:
            # |Xi| between xi_M and xi_M sqrt(1 + eps): 0 < g < 1
            direction = np.outer(B, e) + 0.3 * rng.normal(0, np.abs(np.outer(B, e)).mean(), (nr, n))
            direction *= 1 if mode == "outward" else -1
            radius = c.projection_bound * np.sqrt(1 + 0.5 * c.projection_tolerance)
            x = direction / np.linalg.norm(direction) * radius
        xs.append(x)
    scalars = rng.uniform(0, 3, 4)
    return s, obs, *scalars, xs[0], xs[1], obs_all, lead_all


def function_args(sc, i, case):
    s, obs, beta, mu, n_hat, m_hat, xl, xu, obs_all, lead_all = case
    fid = {f.name: k for k, f in enumerate(sc.followers)}
    lid = {ld.name: k for k, ld in enumerate(sc.leaders)}
    me = sc.followers[i].name
    srcs = {src for src, dst, _ in sc.edges if dst == me and src != me}
    nb_f = sorted(fid[x] for x in srcs if x in fid)  # documented order: ascending index
    nb_l = sorted(lid[x] for x in srcs if x in lid)
    return {
        "s": s, "obs": obs, "beta": beta, "mu": mu, "n_hat": n_hat, "m_hat": m_hat,
        "xi_lower": xl.ravel(), "xi_upper": xu.ravel(),  # row-major (rules x n)
        "obs_neighbors": np.concatenate([obs_all[j] for j in nb_f] or [np.zeros(0)]),
        "leaders": np.concatenate([lead_all[k] for k in nb_l] or [np.zeros(0)]),
        "t": 3.0,
    }  # fmt: skip


def variant(sc, **controller_changes):
    return dataclasses.replace(
        sc, controller=dataclasses.replace(sc.controller, **controller_changes)
    )


@pytest.mark.parametrize(
    "changes",
    [{}, {"sign": "sat", "sign_k": 0.7}, {"leakage": 0.05, "projection_bound": 2.0}],
    ids=["tanh", "sat", "leakage"],
)
def test_controller_matches_numpy_reference(paper, changes):
    sc = variant(paper, **changes)
    # distinct gains per follower so a mix-up of rows would show
    gamma = np.arange(1, 9)[None, :] * (1 + 0.1 * np.arange(sc.n_followers))[:, None]
    sc = variant(sc, gamma=gamma)
    rng = np.random.default_rng(7)
    active = inactive = 0
    for i in range(sc.n_followers):
        fn = follower_controller(sc, i)
        for mode in ("random", "outward", "inward", "outward"):
            case = random_case(sc, i, rng, mode)
            ref = np_controller(sc, i, *case)
            got = fn(**function_args(sc, i, case))
            for key in CONTROLLER_OUTPUTS:
                want = np.asarray(ref[key], dtype=float).ravel()
                np.testing.assert_allclose(
                    np.asarray(got[key]).ravel(), want, rtol=1e-12, atol=1e-12, err_msg=key
                )
            # count when the projection really changed the update
            L, _ = np_basis(sc.fuzzy, case[0])
            raw = sc.controller.gamma[i, 4] * np.outer(L, case[0] - case[1])
            if np.allclose(ref["d_xi_lower"], raw):
                inactive += 1
            else:
                active += 1
    assert active >= sc.n_followers and inactive >= sc.n_followers


def test_grid_rule_base_controller_matches_reference(paper):
    sc = dataclasses.replace(paper, fuzzy=dataclasses.replace(paper.fuzzy, rule_base="grid"))
    rng = np.random.default_rng(3)
    for i in (0, 3):
        fn = follower_controller(sc, i)
        case = random_case(sc, i, rng, "outward")
        ref = np_controller(sc, i, *case)
        got = fn(**function_args(sc, i, case))
        for key in CONTROLLER_OUTPUTS:
            np.testing.assert_allclose(
                np.asarray(got[key]).ravel(), np.ravel(ref[key]), rtol=1e-12, atol=1e-12
            )


def test_controller_signature(paper):
    fn = follower_controller(paper, 0)
    assert tuple(fn.name_in()) == CONTROLLER_INPUTS
    assert tuple(fn.name_out()) == CONTROLLER_OUTPUTS
    n, nr = paper.n_state, paper.fuzzy.n_rules
    # F1 hears F3 and L6; F2 hears only F1
    assert fn.size1_in("obs_neighbors") == n and fn.size1_in("leaders") == n
    assert follower_controller(paper, 1).size1_in("leaders") == 0
    assert fn.size1_in("xi_lower") == fn.size1_out("d_xi_upper") == nr * n
    with pytest.raises(ValueError, match="follower index"):
        follower_controller(paper, 5)


def test_unknown_keyword_is_rejected(paper):
    with pytest.raises(TypeError):
        follower_controller(paper, 0, faults=False)


# ----------------------------------------------------------------------------- projection
def _proj_function(dim, bound, tol):
    xi, y = ca.SX.sym("xi", dim), ca.SX.sym("y", dim)
    return ca.Function("p", [xi, y], [projection_expression(xi, y, bound=bound, tolerance=tol)])


def test_projection_keeps_norm_bounded_under_outward_update():
    bound, tol, dim = 10.0, 0.1, 15
    proj = _proj_function(dim, bound, tol)
    rng = np.random.default_rng(1)
    xi = rng.normal(size=dim)
    xi *= 0.9 * bound / np.linalg.norm(xi)
    raw = xi.copy()
    h, worst = 1e-4, 0.0
    for _ in range(3000):
        # large update: mostly outward, plus a random tangential part
        y = 500.0 * xi / np.linalg.norm(xi) + 50.0 * rng.normal(size=dim)
        xi = xi + h * np.asarray(proj(xi, y)).ravel()
        raw = raw + h * (500.0 * raw / np.linalg.norm(raw))
        worst = max(worst, np.linalg.norm(xi))
    limit = bound * np.sqrt(1 + tol)
    assert np.linalg.norm(raw) > 10 * limit  # unprojected, the update runs far away
    assert worst > bound  # ... and it did push Xi out of the inner ball
    # bounded up to the Euler step's own overshoot (h |y| ~ 0.05 here)
    assert worst <= limit + 1e-2


def test_projection_leaves_inward_and_interior_updates_unchanged():
    bound, tol, dim = 10.0, 0.1, 6
    proj = _proj_function(dim, bound, tol)
    rng = np.random.default_rng(2)
    for _ in range(50):
        xi = rng.normal(size=dim)
        y = rng.normal(size=dim) * 100
        outside = xi / np.linalg.norm(xi) * bound * 1.03
        y_in = y - (max(y @ outside, 0) + 1.0) * outside / (outside @ outside)  # inward
        assert y_in @ outside < 0
        np.testing.assert_array_equal(np.asarray(proj(outside, y_in)).ravel(), y_in)
        inside = xi / np.linalg.norm(xi) * bound * 0.97  # g < 0: any direction passes
        np.testing.assert_array_equal(np.asarray(proj(inside, y)).ravel(), y)
