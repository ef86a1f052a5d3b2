"""Scenario loading: the paper as printed, and one test per bad-input class."""

import numpy as np
import pytest
import sympy as sp
import yaml

from fodesign.errors import ScenarioError
from fodesign.scenario import list_scenarios, load_scenario, scenario_text
from fodesign.scenario.expr import state_symbols, t
from fodesign.scenario.load import parse_yaml, scenario_from_data


def paper_data():
    text, _ = scenario_text("paper")
    return yaml.safe_load(text)


def test_paper_is_builtin_and_matches_section_5():
    assert "paper" in list_scenarios()
    sc = load_scenario("paper")
    assert (sc.n_followers, sc.n_leaders, sc.n_state) == (5, 2, 3)
    A = np.array([[0, -1, 0], [1, 1, 0], [0, 0, -5]])
    assert all(np.array_equal(f.A, A) for f in sc.followers)
    s1, s2, s3 = state_symbols("s", 3)
    f4 = sc.followers[3]
    # g_41 uses the current delay d_4(t) = 0.3 cos^2 t (NOTATION 12)
    assert sp.simplify(f4.g_delayed[0] - (s1**2 - 0.3 * sp.cos(t) ** 2)) == 0
    assert sp.simplify(f4.g_delayed[2] - sp.log(1 + s3)) == 0
    assert sp.simplify(sc.followers[0].window - 0.3 * sp.cos(t)) == 0
    assert [f.faults[0].effectiveness for f in sc.followers] == [0.55] * 5
    biases = [float(f.faults[0].bias[0]) for f in sc.followers]
    assert np.allclose(biases, [0.1, 0.2, 0.3, 0.4, 0.5])
    assert sc.fuzzy.lower_centers.shape == (3, 5)
    assert np.all(sc.fuzzy.lower_spreads < sc.fuzzy.upper_spreads)
    assert sc.leaders[0].order == 0.85


def test_arrays_are_read_only():
    sc = load_scenario("paper")
    with pytest.raises(ValueError):
        sc.followers[0].A[0, 0] = 5.0


def test_every_default_in_the_paper_file_carries_a_reason():
    text, _ = scenario_text("paper")
    assert text.count("default") >= 10
    for line in text.splitlines():
        if "default:" in line:
            assert len(line.split("default:", 1)[1].strip()) > 10, line


def _expect(data, field_prefix):
    with pytest.raises(ScenarioError) as info:
        scenario_from_data(data)
    assert info.value.field.startswith(field_prefix), info.value
    assert "\n" not in str(info.value)
    return info.value


def test_malformed_yaml_names_the_line():
    with pytest.raises(ScenarioError) as info:
        parse_yaml("name: x\nleaders: [a, b\n")
    assert info.value.field.startswith("line ")


def test_duplicate_key_is_rejected():
    with pytest.raises(ScenarioError, match="duplicate key 'name'"):
        parse_yaml("name: a\nname: b\n")


def test_unknown_key_suggests_nearest():
    d = paper_data()
    d["followers"][0]["g_delay"] = d["followers"][0].pop("g_delayed")
    err = _expect(d, "followers[0].g_delay")
    assert "did you mean 'g_delayed'" in err.message


def test_unknown_top_level_key():
    d = paper_data()
    d["simulaton"] = d.pop("simulation")
    err = _expect(d, "simulaton")
    assert "simulation" in err.message


def test_wrong_matrix_shape():
    d = paper_data()
    d["followers"][1]["A"] = [[0, 1], [1, 0]]
    err = _expect(d, "followers[1].A")
    assert "(3, 3)" in err.message


@pytest.mark.parametrize("w", [-1.0, 0.0, float("inf"), float("nan")])
def test_bad_weight(w):
    d = paper_data()
    d["topology"]["edges"][2]["weight"] = w
    _expect(d, "topology.edges[2].weight")


def test_self_loop():
    d = paper_data()
    d["topology"]["edges"].append({"source": "F2", "target": "F2"})
    err = _expect(d, "topology.edges[7].target")
    assert "self-loop" in err.message


def test_edge_into_a_leader():
    d = paper_data()
    d["topology"]["edges"].append({"source": "F2", "target": "L6"})
    err = _expect(d, "topology.edges[7].target")
    assert "leader" in err.message


def test_unknown_node():
    d = paper_data()
    d["topology"]["edges"][0]["source"] = "F33"
    err = _expect(d, "topology.edges[0].source")
    assert "F33" in err.message


@pytest.mark.parametrize("alpha", [0.0, 1.0, 1.5, -0.2])
def test_order_outside_unit_interval(alpha):
    d = paper_data()
    d["followers"][2]["order"] = alpha
    _expect(d, "followers[2].order")


@pytest.mark.parametrize("key,value", [("step", 0.0), ("step", -1e-3), ("t_end", 0), ("t_end", -5)])
def test_non_positive_step_or_horizon(key, value):
    d = paper_data()
    d["simulation"][key] = value
    _expect(d, f"simulation.{key}")


def test_nan_anywhere():
    d = paper_data()
    d["followers"][0]["initial"] = [1.0, float("nan"), 0.0]
    _expect(d, "followers[0].initial")
    d = paper_data()
    d["fuzzy"]["sets"][1][2]["lower_spread"] = float("nan")
    _expect(d, "fuzzy.sets[1][2].lower_spread")
    d = paper_data()
    d["controller"]["gamma5"] = float("nan")
    _expect(d, "controller.gamma5")


def test_disallowed_expression_in_a_field():
    d = paper_data()
    d["followers"][4]["uncertainty"][1] = "__import__('os').getcwd()"
    _expect(d, "followers[4].uncertainty[1]")
    d = paper_data()
    d["followers"][0]["delay"] = "t.real"
    _expect(d, "followers[0].delay")


def test_scientific_notation_is_a_number():
    d = paper_data()
    d["simulation"]["step"] = "1e-3"  # what YAML 1.1 would hand over for 1e-3
    with pytest.raises(ScenarioError):
        scenario_from_data(d)
    assert parse_yaml("x: 1e-3") == {"x": 1e-3}
    assert parse_yaml("x: 2.5E+4") == {"x": 2.5e4}


def test_missing_file_or_name():
    with pytest.raises(ScenarioError) as info:
        load_scenario("no-such-scenario")
    assert info.value.field == "scenario"
