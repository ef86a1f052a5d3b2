"""The ablation knobs of issue 13 as scenario data: ``fuzzy.basis``, ``controller.leader_info``,
zero adaptation rates and per-follower initial states, from the loader to the network."""

from __future__ import annotations

import copy
import dataclasses
import json

import numpy as np
import pytest

from fodesign.check import run_check, to_json
from fodesign.errors import ScenarioError
from fodesign.graph import hull_weights
from fodesign.scenario.load import parse_yaml, scenario_from_data, scenario_text
from fodesign.simulation import simulate
from fodesign.symbolic import follower_controller
from fodesign.symbolic.controller import controller_law
from fodesign.symbolic.fuzzy import basis_function, principal_sets
from fodesign.symbolic.network import build_network
from tests.symbolic.reference import np_basis, np_controller
from tests.symbolic.test_controller import function_args, random_case

PAPER = parse_yaml(scenario_text("paper")[0])
RATES = [f"gamma{k}" for k in range(3, 9)]


def scenario(**changes):
    """The paper scenario with ``section__key=value`` changes, through the loader."""
    data = copy.deepcopy(PAPER)
    for path, value in changes.items():
        section, key = path.split("__")
        data[section][key] = value
    return scenario_from_data(data, source=json.dumps(data))


def random_state(model, rng):
    y = rng.normal(0, 3, model.layout.size)
    return y


def rhs(model, y):
    return np.asarray(model.rhs(0.5, y, y, np.zeros_like(y))).ravel()


def law_outputs(sc, rng, count=200):
    """``controller_law`` of ``sc`` at ``count`` random inputs (same seed: same inputs)."""
    law = controller_law(sc)
    n, nr = sc.n_state, sc.fuzzy.n_rules
    args = [
        rng.normal(0, 8, (n, count)),
        rng.normal(0, 8, (n, count)),
        *(rng.uniform(0, 3, (1, count)) for _ in range(4)),
        rng.normal(0, 1, (nr * n, count)),
        rng.normal(0, 1, (nr * n, count)),
        rng.normal(0, 5, (n, count)),
        np.tile(sc.controller.gamma[0][:, None], count),
    ]
    return [np.asarray(o) for o in law.map(count)(*args)]  # fmt: skip


# ----------------------------------------------------------------------------- defaults
def test_defaults_are_the_paper_controller(paper):
    fz, c = paper.fuzzy, paper.controller
    assert fz.basis == "it2" and c.leader_info == "observer"
    assert c.initial_xi_lower is None and c.initial_xi_upper is None
    # scalars stay scalars (hand-built subsets of followers keep working)
    assert [c.initial_beta, c.initial_mu, c.initial_n_hat, c.initial_m_hat] == [0.0] * 4
    explicit = scenario(fuzzy__basis="it2", controller__leader_info="observer")
    a, b = build_network(paper), build_network(explicit)
    y = random_state(a, np.random.default_rng(1))
    assert np.array_equal(rhs(a, y), rhs(b, y)) and np.array_equal(a.y0, b.y0)


# ----------------------------------------------------------------------------- fuzzy.basis
def test_type1_basis_equals_it2_when_the_footprint_is_empty():
    data = copy.deepcopy(PAPER["fuzzy"]["sets"])
    for comp in data:
        for s in comp:
            s["upper_spread"] = s["lower_spread"]
    it2, t1 = scenario(fuzzy__sets=data), scenario(fuzzy__sets=data, fuzzy__basis="type1")
    for x, y in zip(law_outputs(it2, np.random.default_rng(2)),
                    law_outputs(t1, np.random.default_rng(2)), strict=True):  # fmt: skip
        assert np.array_equal(x, y)


def test_type1_basis_is_the_normalised_basis_of_the_mean_sets(paper):
    sc = scenario(fuzzy__basis="type1")
    fz = paper.fuzzy
    mean = dataclasses.replace(
        fz, lower_centers=(fz.lower_centers + fz.upper_centers) / 2,
        upper_centers=(fz.lower_centers + fz.upper_centers) / 2,
        lower_spreads=(fz.lower_spreads + fz.upper_spreads) / 2,
        upper_spreads=(fz.lower_spreads + fz.upper_spreads) / 2,
    )  # fmt: skip
    rng = np.random.default_rng(3)
    fn_t1, fn_it2 = basis_function(sc.fuzzy), basis_function(fz)
    gap = 0.0
    for _ in range(20):
        s = rng.normal(0, 20, 3)
        L, R = (np.asarray(b).ravel() for b in fn_t1(s))
        want, _ = np_basis(mean, s)
        np.testing.assert_allclose(L, want, rtol=1e-12, atol=1e-15)
        assert np.array_equal(L, R)
        gap = max(gap, np.abs(L - np.asarray(fn_it2(s)[0]).ravel()).max())
    assert gap > 1e-6  # the knob changes the basis of the paper's sets


def test_principal_sets_lie_inside_the_footprint(paper):
    c, sig = principal_sets(paper.fuzzy)
    fz = paper.fuzzy
    x = np.linspace(-60, 60, 241)[:, None, None]

    def mu(cc, ss):
        return np.exp(-((x - cc) ** 2) / (2 * ss**2))

    lo, mid = mu(fz.lower_centers, fz.lower_spreads), mu(c, sig)
    hi = mu(fz.upper_centers, fz.upper_spreads)
    assert np.all(lo <= mid + 1e-15) and np.all(mid <= hi + 1e-15)


@pytest.mark.parametrize("i", [0, 3])
def test_type1_controller_matches_the_reference_on_the_principal_sets(paper, i):
    sc = scenario(fuzzy__basis="type1", controller__leakage=0.05)
    c, sig = principal_sets(paper.fuzzy)
    ref_sc = dataclasses.replace(sc, fuzzy=dataclasses.replace(
        sc.fuzzy, basis="it2", lower_centers=c, upper_centers=c, lower_spreads=sig,
        upper_spreads=sig))  # fmt: skip
    fn = follower_controller(sc, i)
    rng = np.random.default_rng(4 + i)
    for mode in ("random", "outward"):
        case = random_case(ref_sc, i, rng, mode)
        got = fn(**function_args(sc, i, case))
        want = np_controller(ref_sc, i, *case)
        for name, w in want.items():
            np.testing.assert_allclose(np.asarray(got[name]).ravel(), np.ravel(w), rtol=1e-11,
                                       atol=1e-11, err_msg=name)  # fmt: skip


# ----------------------------------------------------------------------------- leader_info
def test_ideal_leader_information_is_the_law_at_the_hull_reference(paper):
    sc = scenario(controller__leader_info="ideal")
    model, full = build_network(sc), build_network(paper)
    lay = model.layout
    xi = hull_weights(sc)
    rng = np.random.default_rng(5)
    for _ in range(3):
        y = random_state(model, rng)
        dy = rhs(model, y)
        V = np.array([y[lay.leader(k)] for k in range(lay.n_leaders)])
        ref = xi @ V  # r_i = sum_k xi_ik v_k, one row per follower
        U = np.asarray(model.controls(0.5, y)).reshape(lay.n_followers, lay.n_state)
        for i in range(lay.n_followers):
            p = {v: y[lay.adaptive(i, v)] for v in ("beta", "mu", "n_hat", "m_hat")}
            xl = y[lay.adaptive(i, "xi_lower")].reshape(lay.n_rules, lay.n_state)
            xu = y[lay.adaptive(i, "xi_upper")].reshape(lay.n_rules, lay.n_state)
            # every observer at its hull reference: (7) is Omega1 r + Omega2 v = 0 (Lemma 6)
            want = np_controller(sc, i, y[lay.plant(i)], ref[i], p["beta"][0], p["mu"][0],
                                 p["n_hat"][0], p["m_hat"][0], xl, xu, ref, V)  # fmt: skip
            np.testing.assert_allclose(U[i], want["u"], rtol=1e-9, atol=1e-9)
            for v in ("beta", "n_hat", "xi_lower", "xi_upper"):
                np.testing.assert_allclose(dy[lay.adaptive(i, v)], np.ravel(want[f"d_{v}"]),
                                           rtol=1e-9, atol=1e-9)  # fmt: skip
            # the observer terms vanish exactly: observers, mu and M are held
            assert np.all(dy[lay.observer(i)] == 0)
            assert dy[lay.adaptive(i, "mu")][0] == 0 and dy[lay.adaptive(i, "m_hat")][0] == 0
        U_obs = np.asarray(full.controls(0.5, y)).reshape(U.shape)
        assert np.abs(U - U_obs).max() > 1e-3  # the observers' values are not used


def test_ideal_run_holds_the_observers_and_records_no_observer_error():
    sc = scenario(controller__leader_info="ideal")
    traj = simulate(sc, t_end=0.1, step=0.01)
    lay = traj.layout
    assert traj.blowup is None and traj.observer_error is None
    obs = traj.y[:, lay.observer_offset : lay.adaptive_offset]
    assert np.array_equal(obs, np.broadcast_to(obs[0], obs.shape))
    assert np.any(traj.y[-1, lay.adaptive(0, "beta")] != traj.y[0, lay.adaptive(0, "beta")])


def test_ideal_is_refused_for_per_follower_callables():
    sc = scenario(controller__leader_info="ideal")
    with pytest.raises(ScenarioError) as info:
        simulate(sc, controller=[lambda **kw: {}] * sc.n_followers, t_end=0.1, step=0.01)
    assert info.value.field == "controller.leader_info" and "\n" not in str(info.value)


# ----------------------------------------------------------------------------- zero rates
@pytest.mark.parametrize("leakage", [0.0, 0.2])
def test_zero_rates_freeze_their_laws_exactly(leakage):
    frozen = scenario(controller__leakage=leakage, **{f"controller__{g}": 0 for g in RATES})
    one = scenario(controller__leakage=leakage, controller__gamma5=0)
    rng = np.random.default_rng(6)
    for sc, still in ((frozen, ("beta", "mu", "n_hat", "m_hat", "xi_lower", "xi_upper")),
                      (one, ("xi_lower",))):  # fmt: skip
        model = build_network(sc)
        lay = model.layout
        dy = rhs(model, random_state(model, rng))
        assert np.all(np.isfinite(dy[lay.observer_offset :]))  # (plants: log(1 + s), gap 12)
        for i in range(lay.n_followers):
            for v in ("beta", "mu", "n_hat", "m_hat", "xi_lower", "xi_upper"):
                moving = np.any(dy[lay.adaptive(i, v)] != 0)
                assert moving == (v not in still), (i, v)


def test_zero_rates_leave_the_certificates_as_they_were(paper):
    """gamma3..gamma8 do not enter (18)-(19): the checker's results are those of the paper."""
    frozen = scenario(**{f"controller__{g}": 0 for g in RATES})
    a, b = to_json(run_check(paper, sdp=False)), to_json(run_check(frozen, sdp=False))
    for key in ("conditions", "ideal_gains", "synthesis", "verdict"):
        assert json.dumps(a[key], allow_nan=False) == json.dumps(b[key], allow_nan=False), key


@pytest.mark.parametrize("key, value", [("gamma1", 0), ("gamma2", 0.0), ("gamma3", -1.0),
                                        ("gamma8", [1, 1, -0.5, 1, 1])])  # fmt: skip
def test_rates_outside_their_range_are_refused(key, value):
    with pytest.raises(ScenarioError) as info:
        scenario(**{f"controller__{key}": value})
    assert info.value.field.startswith(f"controller.{key}")


# ----------------------------------------------------------------------------- initial states
def test_per_follower_initial_states_reach_the_initial_vector(paper):
    q, nr, n = paper.n_followers, paper.fuzzy.n_rules, paper.n_state
    rng = np.random.default_rng(7)
    init = {"beta": [0.5 * k for k in range(q)], "mu": 0.25, "n_hat": [1, 2, 3, 4, 5],
            "m_hat": -1.5, "xi": 0.125,
            "xi_lower": rng.normal(0, 1, (q, nr, n)).tolist()}  # fmt: skip
    sc = scenario(controller__initial=init)
    model = build_network(sc)
    lay = model.layout
    for i in range(q):
        got = {v: model.y0[lay.adaptive(i, v)] for v in ("beta", "mu", "n_hat", "m_hat")}
        assert got["beta"][0] == init["beta"][i] and got["mu"][0] == 0.25
        assert got["n_hat"][0] == i + 1 and got["m_hat"][0] == -1.5
        xl = model.y0[lay.adaptive(i, "xi_lower")].reshape(nr, n)  # row-major: rule, component
        assert np.array_equal(xl, np.array(init["xi_lower"][i]))
        assert np.all(model.y0[lay.adaptive(i, "xi_upper")] == 0.125)  # xi fills the other


def test_a_per_follower_array_of_the_wrong_length_is_refused(paper):
    sc = scenario(controller__initial={"beta": [1, 2, 3, 4, 5]})
    c = sc.controller
    ctrl = dataclasses.replace(
        c, gamma=c.gamma[:2], kappa=c.kappa[:2], eps1=c.eps1[:2], eps2=c.eps2[:2]
    )  # initial_beta not cut to 2 followers
    pair = dataclasses.replace(
        sc,
        followers=sc.followers[:2],
        leaders=sc.leaders[:1],
        edges=(("L6", "F1", 1.0), ("F1", "F2", 1.0)),
        controller=ctrl,
    )
    with pytest.raises(ValueError, match=r"controller.initial_beta: expected a number or shape"):
        build_network(pair)


def test_old_scalar_initial_fields_still_fill_everything():
    sc = scenario(controller__initial={"beta": 2, "mu": 3, "n_hat": 4, "m_hat": 5, "xi": -0.5})
    model = build_network(sc)
    lay = model.layout
    block = model.y0[lay.adaptive_offset :].reshape(lay.n_followers, lay.n_adaptive)
    assert np.all(block[:, :4] == [2, 3, 4, 5]) and np.all(block[:, 4:] == -0.5)


@pytest.mark.parametrize("init, field", [
    ({"beta": [1, 2]}, "controller.initial.beta"),
    ({"mu": [0, 0, "x", 0, 0]}, "controller.initial.mu[2]"),
    ({"n_hat": float("nan")}, "controller.initial.n_hat"),
    ({"xi": [0, 0, 0, 0, 0]}, "controller.initial.xi"),
    ({"xi_lower": [[[0] * 3] * 5] * 4}, "controller.initial.xi_lower"),
    ({"xi_upper": [[[0] * 3] * 5] * 4 + [[[0] * 2] * 5]}, "controller.initial.xi_upper[4]"),
    ({"xi_upper": [[[0] * 3] * 5] * 4 + [[[0, 0, float("inf")]] * 5]},
     "controller.initial.xi_upper[4]"),
    ({"xi_lowr": 0}, "controller.initial.xi_lowr"),
])  # fmt: skip
def test_bad_initial_states_name_their_field(init, field):
    with pytest.raises(ScenarioError) as info:
        scenario(controller__initial=init)
    assert info.value.field == field and "\n" not in str(info.value)


@pytest.mark.parametrize("path, value", [("fuzzy__basis", "type2"), ("fuzzy__basis", 1),
                                         ("controller__leader_info", "oracle")])  # fmt: skip
def test_bad_knob_values_name_their_field(path, value):
    with pytest.raises(ScenarioError) as info:
        scenario(**{path: value})
    assert info.value.field == path.replace("__", ".") and "expected one of" in str(info.value)
