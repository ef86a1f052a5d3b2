"""Tunable baselines: per-axis PID gains, anti-windup, type-1 scalings, the ``baselines`` section.

Facts checked against independent formulas (numpy, the textbook Mamdani grid of
``test_type1.reference``) and through the scenario loader into the simulator.
"""

from __future__ import annotations

import copy
import dataclasses

import numpy as np
import pytest

import fodesign
from fodesign.baselines import mamdani_function, pid_baseline, pid_law, type1_baseline, type1_law
from fodesign.baselines.type1 import SATURATED
from fodesign.errors import ScenarioError
from fodesign.fde import solve
from fodesign.graph import hull_weights
from fodesign.scenario.baselines import DEFAULTS, KD, KP, PidSpec, Type1Spec, default_data
from fodesign.scenario.load import parse_yaml, scenario_from_data, scenario_text
from tests.baselines.test_type1 import reference

RNG = np.random.default_rng(13)


def _num(f, *args):
    return [np.asarray(v, dtype=float).ravel() for v in f(*args)]


@pytest.fixture(scope="module")
def repaired_data():
    return parse_yaml(scenario_text("repaired")[0])


def with_baselines(data: dict, section: dict):
    d = copy.deepcopy(data)
    d["baselines"] = section
    return scenario_from_data(d)


# ----------------------------------------------------------------------------- PID law
def test_per_axis_gains_act_per_axis_on_random_errors_and_states():
    kp, ki, kd, tf = [0.5, 3.0, 40.0], [0.1, 0.0, 7.0], [2.0, 0.3, 0.0], 0.02
    law = pid_law(3, kp=kp, ki=ki, kd=kd, filter_time=tf)
    for _ in range(5):
        e, x = RNG.normal(size=3) * 4, RNG.normal(size=6) * 4
        u, dx = _num(law, e, x)
        de = (e - x[3:]) / tf
        np.testing.assert_allclose(u, np.multiply(kp, e) + np.multiply(ki, x[:3])
                                   + np.multiply(kd, de), rtol=1e-14, atol=1e-12)  # fmt: skip
        np.testing.assert_allclose(dx, np.concatenate([e, de]), rtol=1e-14, atol=1e-12)
    # a scalar is every axis
    e, x = RNG.normal(size=3), RNG.normal(size=6)
    a = _num(pid_law(3, kp=2.0, ki=1.0, kd=0.5), e, x)
    b = _num(pid_law(3, kp=[2.0] * 3, ki=[1.0] * 3, kd=[0.5] * 3), e, x)
    assert all(np.array_equal(p, q) for p, q in zip(a, b, strict=True))


def test_anti_windup_law_is_the_documented_conditional_integration():
    lim = [0.5, 2.0, 1.0]
    law = pid_law(3, integral_limit=lim)
    for _ in range(20):
        e, x = RNG.normal(size=3) * 3, RNG.normal(size=6)
        _, dx = _num(law, e, x)
        i = x[:3]
        outward = e * i > 0
        want = np.where(outward, e * (1.0 - (i / lim) ** 2), e)
        np.testing.assert_allclose(dx[:3], want, rtol=1e-13, atol=1e-13)
    # on the boundary the field vanishes outwards and unwinds at the full rate inwards
    _, dx = _num(law, np.array([3.0, -3.0, 1.0]), np.array([0.5, 2.0, 1.0, 0, 0, 0]))
    np.testing.assert_allclose(dx[:3], [0.0, -3.0, 0.0], atol=1e-15)


def _integrator_run(limit):
    """The PID integrator fed e = 1 for t < 5 s, then e = -1 (an open loop: it winds up)."""
    law = pid_law(1, ki=1.0, integral_limit=limit)

    def f(t, y):
        e = 1.0 if t < 5.0 else -1.0
        return _num(law, np.array([e]), y)[1]

    return solve(f, np.zeros(2), 1.0, 8.0, 1e-3)


def test_clamp_keeps_the_integral_within_its_limit_and_unwinds_at_once():
    free, held = _integrator_run(None), _integrator_run(0.5)
    i_free, i_held, t = free.y[:, 0], held.y[:, 0], held.t
    at5, half = np.searchsorted(t, 5.0), np.searchsorted(t, 0.5)
    assert i_free[at5 - 1] == pytest.approx(t[at5 - 1], rel=1e-9)  # without: I = t, up to 5
    assert np.abs(i_held).max() <= 0.5 * (1 + 1e-12)
    # D I = 1 - I^2 / L^2 from I = 0: I = L tanh(t / L)
    assert i_held[half] == pytest.approx(0.5 * np.tanh(0.5 / 0.5), rel=1e-6)
    assert i_held[at5 - 1] == pytest.approx(0.5, rel=1e-6)
    # after the sign change it integrates at the full rate: slope -1 while I > 0
    k = at5 + np.searchsorted(t[at5:], 5.3)
    slope = (i_held[k] - i_held[at5 + 10]) / (t[k] - t[at5 + 10])
    assert slope == pytest.approx(-1.0, rel=1e-6)


def test_clamp_holds_in_the_closed_loop_that_winds_up_without_it(repaired_data):
    gains = {"kp": 50.0, "ki": 100.0, "kd": 2.0}
    runs = {}
    for lim in (None, 0.2):
        sc = with_baselines(repaired_data, {"pid": {**gains, "integral_limit": lim}})
        runs[lim] = fodesign.simulate(sc, controller="pid", t_end=2.0)
        assert runs[lim].blowup is None
    i_free = np.abs(runs[None].baseline_states[:, :, :3]).max()
    i_held = np.abs(runs[0.2].baseline_states[:, :, :3]).max()
    assert i_free > 0.4 and i_held <= 0.2 * (1 + 1e-9), (i_free, i_held)
    assert runs[0.2].options.baseline_parameters["integral_limit"] == 0.2


def test_per_axis_pid_in_the_simulator_matches_the_formula_on_the_saved_states(repaired_data):
    kp, ki, kd = [1.0, 30.0, 5.0], [0.0, 2.0, 4.0], [0.5, 0.1, 1.0]
    sc = with_baselines(repaired_data, {"pid": {"kp": kp, "ki": ki, "kd": kd}})
    assert sc.baselines.pid == PidSpec(kp=tuple(kp), ki=tuple(ki), kd=tuple(kd))
    tr = fodesign.simulate(sc, controller="pid", t_end=0.3)
    xi = hull_weights(sc)
    e = np.einsum("ik,tkn->tin", xi, tr.leaders) - tr.followers
    X = tr.baseline_states
    u = kp * e + ki * X[:, :, :3] + kd * (e - X[:, :, 3:]) / sc.baselines.pid.filter_time
    np.testing.assert_allclose(tr.controls, u, rtol=1e-10, atol=1e-10)
    assert tr.options.baseline_parameters["kp"] == kp


# ----------------------------------------------------------------------------- type-1
@pytest.mark.parametrize("k", [0, 1, 2])
def test_type1_scalings_act_as_the_formula_says(k):
    es, ds, um, tf = [0.7, 2.0, 5.0], [3.0, 10.0, 40.0], [5.0, 50.0, 300.0], 0.05
    law = type1_law(3, e_scale=es, de_scale=ds, u_max=um, filter_time=tf)
    e, x = RNG.normal(size=3) * [0.5, 1.5, 3.0], RNG.normal(size=3)
    u, dx = _num(law, e, x)
    de = (e - x) / tf
    np.testing.assert_allclose(dx, de, rtol=1e-14)
    # u_k = u_max,k / c(1, 1) * c(e_k / e_scale,k, de_k / de_scale,k), c the textbook Mamdani
    want = um[k] / SATURATED * reference(e[k] / es[k], de[k] / ds[k], n_grid=100_001)
    assert u[k] == pytest.approx(want, abs=1e-6 * um[k])


def test_type1_scaling_identities_and_the_default_small_signal_gains():
    c = mamdani_function()
    e, x = RNG.normal(size=2), RNG.normal(size=2)
    base = _num(type1_law(2, e_scale=1.5, de_scale=4.0, u_max=10.0), e, x)[0]
    # the output scale multiplies the output; scaling the error and its scale together is neutral
    np.testing.assert_allclose(_num(type1_law(2, e_scale=1.5, de_scale=4.0, u_max=30.0), e, x)[0],
                               3 * base, rtol=1e-13)  # fmt: skip
    np.testing.assert_allclose(
        _num(type1_law(2, e_scale=3.0, de_scale=8.0, u_max=10.0), 2 * e, 2 * x)[0],
        base,
        rtol=1e-13,
    )
    # defaults: small-signal gains du/de = K_p, du/d(e_dot) = K_d, whatever u_max
    for um in (20.0, 70.0):
        bl = type1_baseline(1, u_max=um)
        h = 1e-7
        du_de = float(bl.law(h, h)[0]) / h  # x = e: no derivative
        du_dd = float(bl.law(0.0, -h * 0.05)[0]) / h  # e_dot_f = h
        assert du_de == pytest.approx(KP, rel=1e-6) and du_dd == pytest.approx(KD, rel=1e-6)
    assert float(c(1.0, 1.0)) == pytest.approx(SATURATED)


def test_type1_section_reaches_the_registered_builder(repaired_data):
    sec = {"type1": {"input_scale": [1.0, 2.0, 3.0], "rate_scale": 5.0, "output_scale": 50.0}}
    sc = with_baselines(repaired_data, sec)
    assert sc.baselines.type1 == Type1Spec(input_scale=(1.0, 2.0, 3.0), rate_scale=5.0,
                                           output_scale=50.0)  # fmt: skip
    tr = fodesign.simulate(sc, controller="type1", t_end=0.05)
    direct = fodesign.simulate(sc, controller=type1_baseline(3, e_scale=[1.0, 2.0, 3.0],
                                                             de_scale=5.0, u_max=50.0),
                               t_end=0.05)  # fmt: skip
    assert np.array_equal(tr.y, direct.y) and np.array_equal(tr.controls, direct.controls)
    assert tr.options.baseline_parameters["e_scale"] == [1.0, 2.0, 3.0]


# ----------------------------------------------------------------------------- defaults
def test_defaults_are_section_5_2_bit_for_bit(repaired_data):
    plain = scenario_from_data(copy.deepcopy(repaired_data))
    written = with_baselines(repaired_data, default_data())
    empty = with_baselines(repaired_data, None)
    assert plain.baselines == written.baselines == empty.baselines
    assert (plain.baselines.pid.kp, plain.baselines.pid.ki, plain.baselines.pid.kd) == (
        0.8, 0.5, 0.2)  # fmt: skip
    # the data's type-1 scalings are the law's own derived defaults, exactly
    t1 = type1_baseline(3).parameters
    spec = plain.baselines.type1
    assert (spec.input_scale, spec.rate_scale, spec.output_scale) == (
        t1["e_scale"], t1["de_scale"], t1["u_max"]) == (45.0, 180.0, 20.0)  # fmt: skip
    for ctrl, old in (("pid", pid_baseline(3)), ("type1", type1_baseline(3))):
        a = fodesign.simulate(plain, controller=ctrl, t_end=0.2)
        b = fodesign.simulate(written, controller=ctrl, t_end=0.2)
        c = fodesign.simulate(plain, controller=old, t_end=0.2)  # the pre-section API
        for other in (b, c):
            assert np.array_equal(a.y, other.y) and np.array_equal(a.controls, other.controls)
        assert a.options.baseline_parameters == dict(old.parameters)
    assert "integral_limit" not in pid_baseline(3).parameters  # the default record is unchanged
    assert set(DEFAULTS) == {"pid", "type1"}


# ----------------------------------------------------------------------------- loader errors
@pytest.mark.parametrize(
    ("section", "message"),
    [
        ({"pid": {"kp": [1, -1, 2]}}, "baselines.pid.kp[1]: expected a number >= 0, got -1"),
        ({"pid": {"ki": [1, 2]}}, "baselines.pid.ki: expected a number or a list of 3 numbers"),
        ({"pid": {"kd": "x"}}, "baselines.pid.kd: expected a number, got 'x'"),
        ({"pid": {"kpp": 1}}, "baselines.pid.kpp: unknown key 'kpp'"),
        ({"pid": {"integral_limit": 0}}, "baselines.pid.integral_limit: expected a number > 0"),
        ({"pid": {"filter_time": [0.1] * 3}}, "baselines.pid.filter_time: expected a number"),
        ({"type1": {"output_scale": 0}}, "baselines.type1.output_scale: expected a number > 0"),
        (
            {"type1": {"input_scale": [1, 2, 0]}},
            "baselines.type1.input_scale[2]: expected a number > 0, got 0",
        ),
        ({"lqr": {}}, "baselines.lqr: unknown key 'lqr'"),
        ([1, 2], "baselines: expected a mapping"),
        ({"pid": 3}, "baselines.pid: expected a mapping"),
    ],
)
def test_loader_errors_name_the_field(repaired_data, section, message):
    with pytest.raises(ScenarioError) as exc:
        with_baselines(repaired_data, section)
    assert str(exc.value).startswith(message), str(exc.value)
    assert "\n" not in str(exc.value)


def test_unknown_arguments_and_bad_gains_of_the_laws():
    with pytest.raises(TypeError):
        pid_baseline(3, integral_limt=1.0)
    with pytest.raises(TypeError):
        type1_baseline(3, input_scale=1.0)
    with pytest.raises(ValueError, match=r"kd\[2\]: expected a number >= 0"):
        pid_law(3, kd=[1, 1, -1])
    with pytest.raises(ValueError, match="e_scale: expected a number or 3 numbers"):
        type1_baseline(3, e_scale=[1.0, 2.0])


def test_scenario_replace_keeps_other_fields(repaired_data):
    sc = scenario_from_data(copy.deepcopy(repaired_data))
    other = dataclasses.replace(sc, baselines=dataclasses.replace(
        sc.baselines, pid=PidSpec(kp=2.0)))  # fmt: skip
    assert other.baselines.pid.kp == 2.0 and other.baselines.type1 == sc.baselines.type1


def test_the_docs_write_out_exactly_the_defaults():
    import re
    from pathlib import Path

    import yaml

    doc = (Path(__file__).resolve().parents[2] / "docs" / "scenario-format.md").read_text()
    block = re.search(r"```yaml\n(baselines:\n.*?)```", doc, re.S)
    assert block is not None
    assert yaml.safe_load(block.group(1)) == {"baselines": default_data()}


HOSTILE = [True, None, float("nan"), float("inf"), -1e-300, 10**40, "1", [], [[1], [2], [3]],
           {"a": 1}, -0.0, 1e300, [1, 2, float("nan")]]  # fmt: skip


@pytest.mark.parametrize("value", HOSTILE, ids=repr)
def test_hostile_values_are_a_field_named_error_or_accepted(repaired_data, value):
    for sec, fields_ in DEFAULTS.items():
        for key in fields_:
            try:
                sc = with_baselines(repaired_data, {sec: {key: value}})
            except ScenarioError as exc:
                assert exc.field.startswith(f"baselines.{sec}.{key}"), exc
            else:  # accepted: a valid number (or null: the default)
                got = getattr(getattr(sc.baselines, sec), key)
                assert got is None or np.all(np.isfinite(got))
