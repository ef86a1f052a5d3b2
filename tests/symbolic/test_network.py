"""Network assembly: layout, agreement with the per-agent Functions, Jacobian, solver pieces."""

from __future__ import annotations

import numpy as np
import pytest

from fodesign.scenario.load import scenario_from_data
from fodesign.scenario.synthetic import scaled_scenario
from fodesign.symbolic import (
    ADAPTIVE_VARIABLES,
    build_network,
    follower_controller,
    follower_plant,
    leader_dynamics,
)
from fodesign.symbolic.controller import controller_law
from tests.symbolic.reference import np_controller


@pytest.fixture(scope="module")
def synthetic():
    return {q: scaled_scenario(q, seed=q) for q in (1, 5, 100)}


def random_state(model, rng, xi_scale=0.3):
    lay = model.layout
    y = rng.normal(0, 1.5, lay.size)
    for i in range(lay.n_followers):
        y[lay.adaptive(i, "xi_lower")] *= xi_scale
        y[lay.adaptive(i, "xi_upper")] *= xi_scale
        y[lay.plant(i).start + 2] = abs(y[lay.plant(i).start + 2])  # log(1 + s3) of F4's model
    return y


def per_agent_rhs(sc, model, t, y, yd, z):
    """dy from the per-follower controller and plant Functions and the leader Functions."""
    lay = model.layout
    law = controller_law(sc)
    dy = np.empty(lay.size)
    for i in range(lay.n_followers):
        out = follower_controller(sc, i, law=law)(**model.controller_args(t, y, i))
        u = np.asarray(out["u"]).ravel()
        sl = lay.plant(i)
        dy[sl] = np.asarray(follower_plant(sc, i)(t, y[sl], yd[sl], z[sl], u)).ravel()
        dy[lay.observer(i)] = np.asarray(out["d_obs"]).ravel()
        for v in ADAPTIVE_VARIABLES:
            dy[lay.adaptive(i, v)] = np.asarray(out[f"d_{v}"]).ravel()
    for k in range(lay.n_leaders):
        dy[lay.leader(k)] = np.asarray(leader_dynamics(sc, k)(t, y[lay.leader(k)])).ravel()
    return dy


@pytest.mark.parametrize("q", [1, 5, 100])
def test_layout_sizes_and_names(synthetic, q):
    sc = synthetic[q]
    m = build_network(sc)
    lay = m.layout
    n, r, nr = sc.n_state, sc.n_leaders, sc.fuzzy.n_rules
    p = 4 + 2 * nr * n
    assert lay.n_adaptive == p
    assert lay.size == q * (2 * n + p) + r * n
    for f in (m.rhs, m.g):
        assert f.size1_out(0) == lay.size
    assert m.rhs_plant.size1_out(0) == lay.n_physical == (q + r) * n
    assert m.rhs_plant.size1_in("u") == q * n
    assert m.y0.shape == m.alpha.shape == (lay.size,)
    names = lay.names()
    assert len(set(names)) == lay.size
    # every block slice names its own agent and variable
    for i in (0, q - 1):
        fname = sc.followers[i].name
        assert [names[j] for j in range(*lay.plant(i).indices(lay.size))] == [
            f"{fname}.s{k + 1}" for k in range(n)
        ]
        assert lay.locate(lay.observer(i).start).variable == "obs"
        for v in ADAPTIVE_VARIABLES:
            loc = lay.locate(lay.adaptive(i, v).start)
            assert (loc.agent, loc.variable) == (fname, v)
        last = lay.locate(lay.adaptive(i).stop - 1)
        assert last.name == f"{fname}.xi_upper[{nr},{n}]"
    assert lay.locate(lay.leader(r - 1).stop - 1).name == f"{sc.leaders[-1].name}.v{n}"
    with pytest.raises(ValueError, match="index"):
        lay.locate(lay.size)


def test_initial_state_orders_and_solver_pieces(paper):
    m = build_network(paper)
    lay = m.layout
    c = paper.controller
    for i, f in enumerate(paper.followers):
        np.testing.assert_array_equal(m.y0[lay.plant(i)], f.initial)
        np.testing.assert_array_equal(m.y0[lay.observer(i)], f.observer_initial)
        assert m.y0[lay.adaptive(i, "beta")][0] == c.initial_beta
        assert np.all(m.y0[lay.adaptive(i, "xi_lower")] == c.initial_xi)
        assert np.all(m.alpha[lay.plant(i)] == f.order)
        assert np.all(m.alpha[lay.adaptive(i)] == f.order)
    for k, ld in enumerate(paper.leaders):
        np.testing.assert_array_equal(m.y0[lay.leader(k)], ld.initial)
    # delays, windows and integrands live in the plant slots only
    t = 0.7
    d, tau = np.asarray(m.delay(t)).ravel(), np.asarray(m.window(t)).ravel()
    np.testing.assert_allclose(d[lay.plant(0)], 0.5 * np.sin(t) ** 2, rtol=1e-15)
    np.testing.assert_allclose(tau[lay.plant(1)], 0.5 * np.sin(t), rtol=1e-15)
    assert np.all(d[lay.n_followers * 3 :] == 0) and np.all(tau[lay.n_followers * 3 :] == 0)
    assert m.has_delay[:15].all() and not m.has_delay[15:].any()
    y = random_state(m, np.random.default_rng(0))
    g = np.asarray(m.g(y)).ravel()
    s1 = y[lay.plant(0)]
    np.testing.assert_allclose(g[lay.plant(0)], [np.exp(-s1[0]), np.cos(s1[1]), s1[2]])
    assert np.all(g[15:] == 0)


@pytest.mark.parametrize("q", [1, 5, 100])
def test_network_equals_per_agent_functions(synthetic, q):
    sc = synthetic[q]
    m = build_network(sc)
    rng = np.random.default_rng(q)
    y = random_state(m, rng, xi_scale=3.0)  # some projections active
    yd, z = y + rng.normal(0, 0.1, y.size), rng.normal(0, 1, y.size)
    for t in (5.0, 25.0):
        want = per_agent_rhs(sc, m, t, y, yd, z)
        got = np.asarray(m.rhs(t, y, yd, z)).ravel()
        np.testing.assert_allclose(got, want, rtol=1e-12, atol=1e-12)


def test_open_variant_assembles_to_the_closed_loop(paper):
    m = build_network(paper)
    rng = np.random.default_rng(5)
    y = random_state(m, rng, xi_scale=3.0)
    yd, z, t = y.copy(), rng.normal(0, 1, y.size), 30.0
    law = controller_law(paper)
    outs = [follower_controller(paper, i, law=law)(**m.controller_args(t, y, i)) for i in range(5)]
    u = np.concatenate([np.asarray(o["u"]).ravel() for o in outs])
    dy = m.assemble(np.asarray(m.rhs_plant(t, y, yd, z, u)).ravel(), outs)
    np.testing.assert_allclose(dy, np.asarray(m.rhs(t, y, yd, z)).ravel(), rtol=1e-13, atol=1e-13)


def test_expanded_model_and_fault_switch(paper):
    mx, sx = build_network(paper), build_network(paper, expand=True)
    off = build_network(paper, faults=False)
    assert sx.rhs.is_a("SXFunction")
    rng = np.random.default_rng(6)
    y = random_state(mx, rng)
    z = rng.normal(0, 1, y.size)
    for t in (10.0, 30.0):
        a = np.asarray(mx.rhs(t, y, y, z)).ravel()
        np.testing.assert_allclose(np.asarray(sx.rhs(t, y, y, z)).ravel(), a, rtol=1e-13)
        b = np.asarray(off.rhs(t, y, y, z)).ravel()
        plants = slice(0, 15)
        if t == 10.0:
            np.testing.assert_array_equal(a, b)
        else:  # inside [20, 40] only the plants see the fault
            assert not np.allclose(a[plants], b[plants])
            np.testing.assert_array_equal(a[15:], b[15:])


@pytest.mark.parametrize("q", [1, 5, "tiny"])
def test_jacobian_matches_finite_differences(synthetic, q):
    sc = tiny_scenario() if q == "tiny" else synthetic[q]  # tiny: projection active, sat, leak
    m = build_network(sc)
    rng = np.random.default_rng(10 + len(str(q)))
    y = random_state(m, rng)  # Xi well inside the projection bound: smooth there
    yd, z, t = y + 0.05, rng.normal(0, 1, y.size), 25.0
    jac = np.asarray(m.jac_y(t, y, yd, z).full())
    h = 1e-6
    fd = np.empty_like(jac)
    for j in range(y.size):
        e = np.zeros(y.size)
        e[j] = h
        fd[:, j] = (np.asarray(m.rhs(t, y + e, yd, z)) - np.asarray(m.rhs(t, y - e, yd, z))).ravel()
    fd /= 2 * h
    scale = max(1.0, np.abs(jac).max())
    assert np.abs(jac - fd).max() <= 1e-6 * scale
    # the expanded Jacobian is the same function
    jsx = np.asarray(build_network(sc, expand=True).jac_y(t, y, yd, z).full())
    np.testing.assert_allclose(jsx, jac, rtol=1e-12, atol=1e-12)


def test_unknown_keyword_is_rejected(paper):
    with pytest.raises(TypeError):
        build_network(paper, fault=False)


def tiny_scenario():
    """n = 2, three leaders, a 2x2 grid, sat sign, leakage, and one follower hearing nobody."""
    sets = [[{"center": 0.0, "lower_spread": 1.0, "upper_spread": 2.0},
             {"center": 1.0, "lower_spread": 1.5, "upper_spread": 2.5}]] * 2  # fmt: skip
    leader = {"dynamics": ["-v1 + sin(t)", "v1 - 2*v2"], "initial": [1.0, 0.0]}
    return scenario_from_data(
        {
            "name": "tiny",
            "n_state": 2,
            "order": 0.9,
            "leaders": [{"name": f"L{k}", **leader} for k in range(3)],
            "followers": [
                {
                    "name": "A",
                    "A": [[0, 1], [-1, 0]],
                    "g_delayed": ["sin(s1)", "s2*d"],
                    "delay": "0.1 + 0.05*sin(t)",
                    "g_distributed": ["s1", "cos(s2)"],
                    "window": "0.2",
                    "initial": [0.1, 0.2],
                    "order": 0.7,
                    "faults": [
                        {"start": 1, "end": 2, "effectiveness": 0.5, "bias": [0.1, "sin(t)"]}
                    ],
                },
                {
                    "name": "B",
                    "A": [[-1, 0], [0, -2]],
                    "g_unknown": ["s1*s2", "0"],
                    "initial": [0.3, -0.1],
                },
                {"name": "C", "A": [[0, 0], [0, 0]], "initial": [0.0, 0.0]},
            ],  # fmt: skip
            "topology": {
                "edges": [
                    {"source": "L0", "target": "A"},
                    {"source": "L1", "target": "A", "weight": 2.0},
                    {"source": "A", "target": "B", "weight": 0.5},
                    {"source": "L2", "target": "B"},
                    {"source": "B", "target": "A", "weight": 0.25},
                ]
            },  # fmt: skip
            "fuzzy": {"rule_base": "grid", "q": 0.3, "sets": sets},
            "controller": {
                **{f"gamma{k}": [0.5 * k, 0.7 * k, 0.9 * k] for k in range(1, 9)},
                "sign": "sat",
                "sign_k": 3.0,
                "leakage": 0.1,
                "projection_bound": 1.0,
            },  # fmt: skip
        }
    )


def test_general_shapes_rule_base_and_orders():
    sc = tiny_scenario()
    m = build_network(sc)
    lay = m.layout
    assert (lay.n_rules, lay.n_adaptive) == (4, 4 + 2 * 4 * 2)
    assert lay.size == 3 * (2 * 2 + 20) + 3 * 2
    assert m.neighbors[2].followers == () and m.neighbors[2].leaders == ()
    assert np.all(m.alpha[lay.plant(0)] == 0.7) and np.all(m.alpha[lay.adaptive(0)] == 0.7)
    assert np.all(m.alpha[lay.plant(1)] == 0.9) and np.all(m.alpha[lay.leader(2)] == 0.9)
    assert m.has_delay[lay.plant(0)].all() and not m.has_delay[lay.plant(1)].any()
    rng = np.random.default_rng(8)
    y = rng.normal(0, 1, lay.size)
    yd, z = y + rng.normal(0, 0.1, y.size), rng.normal(0, 1, y.size)
    for t in (0.5, 1.5):
        want = per_agent_rhs(sc, m, t, y, yd, z)
        np.testing.assert_allclose(np.asarray(m.rhs(t, y, yd, z)).ravel(), want, rtol=1e-12)
    # the controller against the numpy reference, reading every agent from y
    obs_all = np.array([y[lay.observer(i)] for i in range(3)])
    lead_all = np.array([y[lay.leader(k)] for k in range(3)])
    for i in range(3):
        args = m.controller_args(1.5, y, i)
        ref = np_controller(
            sc, i, args["s"], args["obs"], *(float(args[v][0]) for v in ADAPTIVE_VARIABLES[:4]),
            args["xi_lower"].reshape(4, 2), args["xi_upper"].reshape(4, 2), obs_all, lead_all,
        )  # fmt: skip
        got = follower_controller(sc, i)(**args)
        for key, val in ref.items():
            np.testing.assert_allclose(np.asarray(got[key]).ravel(), np.ravel(val), rtol=1e-12,
                                       atol=1e-12)  # fmt: skip


# ----------------------------------------------------------------------------- mixed plant types
def _mixed_scenario(q: int):
    """``q`` followers cycling the paper's five models, every 4th replaced by a linear plant of a
    second registered type (two values, so the groups mix types and models)."""
    import yaml

    data = yaml.safe_load(scaled_scenario(q, seed=7).source)
    paper_keys = ("A", "g_delayed", "delay", "g_distributed", "window", "g_unknown",
                  "uncertainty")  # fmt: skip
    for i, f in enumerate(data["followers"]):
        if i % 4 == 3:
            for key in paper_keys:
                f.pop(key, None)
            lam = -1.0 - (i // 4) % 2
            f["dynamics"] = {"type": "linear", "A": (lam * np.eye(3)).tolist(),
                             "B": (0.5 * np.eye(3)).tolist()}  # fmt: skip
    return scenario_from_data(data, source=yaml.safe_dump(data))


def test_mapped_network_equals_per_follower_path_with_mixed_plant_types():
    from fodesign.scenario.plants import PLANTS
    from fodesign.symbolic.network import _follower_key, _groups
    from tests.scenario.test_plants import LinearPlant

    PLANTS.register("linear", LinearPlant, display="linear plant", doc="A s + B u^F")
    try:
        sc = _mixed_scenario(50)
        types = {type(f.plant).__name__ for f in sc.followers}
        assert types == {"PaperPlant", "LinearPlant"}
        m = build_network(sc)
        # one mapped plant Function per distinct model structure -- the base paper plant
        # cycled, or a linear plant's lambda; fault numbers are parameters (theta), so they
        # split no group -- not one per follower
        distinct = {(None, (i // 4) % 2) if i % 4 == 3 else (i % 5, None) for i in range(50)}
        assert len(_groups([_follower_key(f, True) for f in sc.followers])) == len(distinct) < 20
        rng = np.random.default_rng(50)
        for t in (3.0, 30.0):  # before and inside the fault window
            y = random_state(m, rng, xi_scale=3.0)
            yd, z = y + rng.normal(0, 0.1, y.size), rng.normal(0, 1, y.size)
            want = per_agent_rhs(sc, m, t, y, yd, z)
            got = np.asarray(m.rhs(t, y, yd, z)).ravel()
            np.testing.assert_allclose(got, want, rtol=1e-12, atol=1e-12)
            # the mapped controls of (9) are the per-follower controllers' u
            u = np.asarray(m.controls(t, y)).ravel()
            law = controller_law(sc)
            u_ref = np.concatenate([
                np.asarray(follower_controller(sc, i, law=law)(**m.controller_args(t, y, i))["u"]
                           ).ravel() for i in range(sc.n_followers)])  # fmt: skip
            np.testing.assert_allclose(u, u_ref, rtol=1e-12, atol=1e-12)
    finally:
        PLANTS.unregister("linear")
