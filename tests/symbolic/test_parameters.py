"""Numbers as parameters (issue 20): the formulation key, the cache, and bound models that equal
a model built afresh and the per-follower path with constants."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
import sympy as sp

from fodesign.scenario.load import load_scenario
from fodesign.symbolic.network import BUILD_STATS, build_formulation, build_network
from fodesign.symbolic.parameters import formulation_key, parameter_layout
from tests.symbolic.test_network import per_agent_rhs, random_state


@pytest.fixture(scope="module")
def repaired():
    return load_scenario("repaired")


def _renumbered(sc, scale: float):
    """``sc`` with other gains, controller constants, fault numbers, initial states and orders
    (numbers only: the structure is the same)."""
    c = sc.controller
    ctrl = dataclasses.replace(
        c,
        gamma=c.gamma * scale,
        sign_k=c.sign_k * scale,
        leakage=0.01 * scale,
        projection_bound=c.projection_bound * scale,
    )
    followers = []
    for k, f in enumerate(sc.followers):
        faults = tuple(dataclasses.replace(w, start=w.start + 0.5 * k, end=w.end + scale,
                                           effectiveness=w.effectiveness / scale,
                                           bias=tuple(b * scale if b.is_Number else b
                                                      for b in w.bias))
                       for w in f.faults)  # fmt: skip
        followers.append(dataclasses.replace(f, faults=faults, initial=f.initial + scale,
                                             order=min(1.0, f.order * 1.01)))  # fmt: skip
    return dataclasses.replace(sc, controller=ctrl, followers=tuple(followers))


def test_numbers_share_the_key_structure_does_not(repaired):
    other = _renumbered(repaired, 1.7)
    assert formulation_key(other, faults=True) == formulation_key(repaired, faults=True)
    assert formulation_key(repaired, faults=False) != formulation_key(repaired, faults=True)
    # an expression of t, a numeric bias turned into an expression, an edge weight, a plant
    f0 = repaired.followers[0]
    w0 = f0.faults[0]
    t = sp.Symbol("t", real=True)
    changes = [
        dataclasses.replace(repaired, followers=(dataclasses.replace(
            f0, faults=(dataclasses.replace(w0, bias=(sp.cos(2 * t), *w0.bias[1:])),)),
            *repaired.followers[1:])),
        dataclasses.replace(repaired, edges=((*repaired.edges[0][:2], 2.5), *repaired.edges[1:])),
        dataclasses.replace(repaired, followers=(dataclasses.replace(f0, plant=dataclasses.replace(
            f0.plant, A=f0.plant.A * 2)), *repaired.followers[1:])),
        dataclasses.replace(repaired, controller=dataclasses.replace(
            repaired.controller, sign="sat")),
    ]  # fmt: skip
    keys = {formulation_key(c, faults=True) for c in changes}
    assert len(keys) == len(changes) and formulation_key(repaired, faults=True) not in keys


def test_layout_names_every_number(repaired):
    par = parameter_layout(repaired, faults=True)
    p = par.values(repaired)
    q = repaired.n_followers
    assert par.names[:4] == (
        "controller.sign_k",
        "controller.leakage",
        "controller.projection_bound",
        "controller.projection_tolerance",
    )
    np.testing.assert_array_equal(p[par.gamma], repaired.controller.gamma.ravel())
    assert par.names[par.gamma][8 * 2 + 3] == "controller.gamma[2][3]"
    w = repaired.followers[1].faults[0]
    idx = par.faults[1]
    assert p[idx[0]] == w.start and p[idx[1]] == w.end and p[idx[2]] == w.effectiveness
    assert par.names[idx[0]] == "followers[1].faults[0].start"
    assert len(parameter_layout(repaired, faults=False).names) == 4 + 8 * q


def test_only_numbers_changed_reuses_the_built_formulation(repaired):
    build_network(repaired)
    before = dict(BUILD_STATS)
    other = _renumbered(repaired, 1.3)
    m = build_network(other)
    assert BUILD_STATS["built"] == before["built"]
    assert BUILD_STATS["reused"] == before["reused"] + 1
    # bound to the other numbers, it equals a formulation built afresh for them and the
    # per-follower Functions with the numbers as constants
    fresh = build_formulation(other).bind(other)
    rng = np.random.default_rng(3)
    for t in (1.0, 25.0, 45.0):  # before, inside and after the (moved) fault windows
        y = random_state(m, rng)
        yd, z = y + rng.normal(0, 0.1, y.size), rng.normal(0, 1, y.size)
        got = np.asarray(m.rhs(t, y, yd, z)).ravel()
        np.testing.assert_allclose(got, np.asarray(fresh.rhs(t, y, yd, z)).ravel(),
                                   rtol=1e-14, atol=1e-14)  # fmt: skip
        np.testing.assert_allclose(got, per_agent_rhs(other, m, t, y, yd, z), rtol=1e-12,
                                   atol=1e-12)  # fmt: skip
    np.testing.assert_array_equal(m.y0[: other.n_state], other.followers[0].initial)
    assert m.alpha[0] == other.followers[0].order


def test_baseline_gains_are_parameters(repaired):
    from fodesign.baselines.base import baseline_network
    from fodesign.baselines.pid import pid_baseline, pid_law

    n = repaired.n_state
    a = baseline_network(repaired, pid_baseline(n, kp=0.8, ki=0.5, kd=0.2))
    before = dict(BUILD_STATS)
    b = baseline_network(repaired, pid_baseline(n, kp=[2.0, 1.0, 3.0], ki=0.1, kd=0.7))
    assert BUILD_STATS["built"] == before["built"] and a.formulation is b.formulation
    # the bound rhs's controller part is the PID law with those gains
    rng = np.random.default_rng(4)
    y = rng.normal(0, 1, b.size)
    dy = np.asarray(b.rhs(0.3, y, y, np.zeros(b.size))).ravel()
    lay = b.layout
    E = b.xi @ y[lay.leader_offset : lay.n_physical].reshape(-1, n) - y[: lay.n_followers * n
                                                                      ].reshape(-1, n)  # fmt: skip
    law = pid_law(n, kp=[2.0, 1.0, 3.0], ki=0.1, kd=0.7)
    x0 = y[lay.n_physical : lay.n_physical + 2 * n]
    _, dx = law(E[0], x0)
    np.testing.assert_allclose(dy[lay.n_physical : lay.n_physical + 2 * n],
                               np.asarray(dx).ravel(), rtol=1e-13)  # fmt: skip


def _with_biases(forms, picks, *, one_of: bool):
    """`repaired`'s data with fault windows on [0.5, 3] s and follower i's bias forms[picks[i]],
    written plainly or as ``{one_of: forms, pick: k}``."""
    from fodesign.scenario.load import scenario_from_data
    from fodesign.tune import scenario_data

    data = scenario_data("repaired")
    for f, k in zip(data["followers"], picks, strict=True):
        f["faults"][0].update(start=0.5, end=3.0)
        f["faults"][0]["bias"] = {"one_of": list(forms), "pick": k} if one_of else forms[k]
    return scenario_from_data(data)


def test_a_bias_picked_from_forms_is_a_number_and_moves_the_same_numbers():
    import fodesign

    forms = [0.2, "cos(2.5*t)", ["sin(t)", 0, -0.1]]
    a = _with_biases(forms, [0, 1, 2, 0, 1], one_of=True)
    b = _with_biases(forms, [2, 2, 1, 0, 0], one_of=True)
    plain = _with_biases(forms, [0, 1, 2, 0, 1], one_of=False)
    # the picks are numbers: one formulation; a plain expression is another structure
    assert formulation_key(a, faults=True) == formulation_key(b, faults=True)
    assert formulation_key(a, faults=True) != formulation_key(plain, faults=True)
    lay = parameter_layout(a, faults=True)
    assert "followers[1].faults[0].bias.pick" in lay.names
    assert "followers[1].faults[0].bias.one_of[2][2]" in lay.names
    p = lay.values(a)
    assert p[lay.names.index("followers[1].faults[0].bias.pick")] == 1.0
    assert p[lay.names.index("followers[1].faults[0].bias.one_of[0][0]")] == 0.2
    # the masked sum of the forms is the picked form exactly: the same trajectory, bit for bit
    ta = fodesign.simulate(a, t_end=3.5)
    tp = fodesign.simulate(plain, t_end=3.5)
    assert ta.blowup is None and np.array_equal(ta.y, tp.y)
    assert np.array_equal(ta.controls, tp.controls)
    tb = fodesign.simulate(b, t_end=3.5)
    assert not np.array_equal(ta.y, tb.y)  # another pick is another fault


@pytest.mark.parametrize(("bias", "field", "want"), [
    ({"one_of": [0.2, "cos(2.5*t)"], "pick": 2}, "bias.pick", "expected an integer"),
    ({"one_of": [], "pick": 0}, "bias.one_of", "at least one bias"),
    ({"one_of": [0.2, "cos(2.5*tt)"], "pick": 0}, "bias.one_of[1]", "tt"),
    ({"one_of": [0.2]}, "bias.pick", "required key is missing"),
])  # fmt: skip
def test_bad_one_of_biases_name_the_field(bias, field, want):
    from fodesign.errors import ScenarioError
    from fodesign.scenario.load import scenario_from_data
    from fodesign.tune import scenario_data

    data = scenario_data("repaired")
    data["followers"][3]["faults"][0]["bias"] = bias
    with pytest.raises(ScenarioError) as e:
        scenario_from_data(data)
    assert e.value.field.startswith("followers[3].faults[0]")
    assert e.value.field.endswith(field) and want in str(e.value)
