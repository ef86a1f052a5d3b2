"""Scenario loading: the paper as printed, and one test per bad-input class."""

import numpy as np
import pytest
import sympy as sp
import yaml
from hypothesis import given, settings
from hypothesis import strategies as st

from fodesign.errors import ScenarioError
from fodesign.scenario import list_scenarios, load_scenario, scenario_text
from fodesign.scenario.expr import state_symbols, t
from fodesign.scenario.load import parse_yaml, scenario_from_data
from fodesign.scenario.safe_yaml import MAX_YAML_NODES


def paper_data():
    text, _ = scenario_text("paper")
    return parse_yaml(text)


def test_paper_is_builtin_and_matches_section_5():
    assert "paper" in list_scenarios()
    sc = load_scenario("paper")
    assert (sc.n_followers, sc.n_leaders, sc.n_state) == (5, 2, 3)
    A = np.array([[0, -1, 0], [1, 1, 0], [0, 0, -5]])
    assert all(np.array_equal(f.A, A) for f in sc.followers)
    s1, s2, s3 = state_symbols("s", 3)
    f4 = sc.followers[3]
    # g_41 uses the current delay d_4(t) = 0.3 cos^2 t (docs gap 12)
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


# ----------------------------------------------------------------------------- hostile YAML
BOMB = 'a: &a ["lol","lol","lol","lol","lol","lol","lol","lol","lol"]\n' + "".join(
    f"{k}: &{k} [{','.join([f'*{p}'] * 9)}]\n" for p, k in zip("abcdefgh", "bcdefghi", strict=True)
)  # 9^9 ~ 4e8 nodes once expanded, 1 KB of text


@pytest.mark.parametrize("key", ["n_state", "order", "followers"])
def test_alias_bomb_fails_fast_and_small(key):
    import time
    import tracemalloc

    text = BOMB + f"name: bomb\n{key}: *i\n"
    assert len(text) < 1200
    tracemalloc.start()
    t0 = time.perf_counter()
    with pytest.raises(ScenarioError) as info:
        parse_yaml(text)
    seconds = time.perf_counter() - t0
    peak = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    assert str(info.value) == (
        f"scenario: expected at most {MAX_YAML_NODES} YAML nodes after alias expansion, got more"
    )
    assert seconds < 1.0 and peak < 100e6, (seconds, peak)


def test_aliases_below_the_bound_still_load():
    d = parse_yaml("a: &a [1, 2, 3]\nb: *a\nc: [*a, *a]\n")
    assert d == {"a": [1, 2, 3], "b": [1, 2, 3], "c": [[1, 2, 3], [1, 2, 3]]}


def test_recursive_alias_and_deep_nesting_are_one_line_errors():
    with pytest.raises(ScenarioError, match="recursive YAML alias"):
        parse_yaml("a: &a [1, *a]\n")
    with pytest.raises(ScenarioError) as info:
        parse_yaml("x: " + "[" * 5000 + "]" * 5000 + "\n")
    assert "\n" not in str(info.value) and len(str(info.value)) < 200


@pytest.mark.parametrize("text", ["", "\n\n", "# only a comment\n", "---\n"])
def test_an_empty_file_says_so(tmp_path, text):
    p = tmp_path / "empty.yaml"
    p.write_text(text)
    with pytest.raises(ScenarioError) as info:
        load_scenario(str(p))
    assert str(info.value) == "scenario: the file is empty"


def test_unbounded_values_never_reach_a_message():
    d = paper_data()
    d["x" * 100_000] = 1
    err = _expect(d, "x")
    assert len(str(err)) < 400
    d = paper_data()
    d["topology"]["edges"][0]["source"] = "F" * 100_000
    assert len(str(_expect(d, "topology.edges[0].source"))) < 400


@pytest.mark.parametrize("name", ["F 1", "F-1", "Fé", "", " ", 7])
def test_agent_names_follow_the_one_rule(name):
    d = paper_data()
    d["followers"][2]["name"] = name
    err = _expect(d, "followers[2].name")
    assert "letters, digits and _" in err.message


def test_the_loader_uses_the_shared_name_rule():
    from fodesign import options

    for good in ("F1", "leader_2", "A"):
        assert options.name(good, "x") == good
    d = paper_data()
    d["parameters"]["my param"] = 1.0
    _expect(d, "parameters.my param")


@pytest.mark.parametrize("value", [0, 101, 1_000_000_000, 2.5, True, "3"])
def test_correctors_are_an_integer_in_1_100(value):
    d = paper_data()
    d["simulation"]["correctors"] = value
    _expect(d, "simulation.correctors")


def test_correctors_at_the_bound_load():
    d = paper_data()
    d["simulation"]["correctors"] = 100
    assert scenario_from_data(d).simulation.correctors == 100


@pytest.mark.parametrize("key", ["step", "t_end", "blowup_bound"])
@pytest.mark.parametrize("value", [float("inf"), float("nan"), -1.0, 10**400])
def test_step_and_horizon_positive_finite(key, value):
    d = paper_data()
    d["simulation"][key] = value
    _expect(d, f"simulation.{key}")


def test_huge_integers_anywhere_are_one_line_errors():
    for path, value in ((("n_state",), 10**400), (("topology", "edges", 0, "weight"), 10**400),
                        (("controller", "gamma3"), 10**40)):  # fmt: skip
        d = paper_data()
        node = d
        for k in path[:-1]:
            node = node[k]
        node[path[-1]] = value
        err = _expect(d, ".".join(str(p) for p in path if not isinstance(p, int)).split(".")[0])
        assert len(str(err)) < 300


def test_degenerate_leader_dynamics_rejected_at_load():
    d = paper_data()
    d["leaders"][1]["dynamics"][2] = "sqrt(-1)*v1"
    _expect(d, "leaders[1].dynamics[2]")


def test_the_delay_substituted_into_g_delayed_is_checked():
    d = paper_data()
    d["followers"][0]["delay"] = 0
    d["followers"][0]["g_delayed"][1] = "log(d) + s2"
    err = _expect(d, "followers[0].g_delayed[1]")
    assert "finite real" in err.message or "real expression" in err.message


def test_an_unbounded_delay_is_valid_at_load():
    d = paper_data()
    d["followers"][2]["delay"] = "exp(t)"
    assert str(scenario_from_data(d).followers[2].delay) == "exp(t)"


@pytest.mark.parametrize(
    ("change", "field"),
    [
        (lambda d: d["followers"][1]["g_delayed"].__setitem__(0, "sqrt(-1)"),
         "followers[1].g_delayed[0]"),
        (lambda d: d["followers"][1]["g_unknown"].__setitem__(0, "log(-1) + s1"),
         "followers[1].g_unknown[0]"),
        (lambda d: d["followers"][1]["uncertainty"].__setitem__(0, "1/0"),
         "followers[1].uncertainty[0]"),
        (lambda d: d["followers"][1]["g_distributed"].__setitem__(0, "1" + "0" * 400),
         "followers[1].g_distributed[0]"),
        (lambda d: d["leaders"][0]["dynamics"].__setitem__(0, "log(0)*v1"),
         "leaders[0].dynamics[0]"),
        (lambda d: d["parameters"].__setitem__("pi", 3), "parameters.pi"),
        (lambda d: d["simulation"].__setitem__("correctors", 10**9), "simulation.correctors"),
        (lambda d: d["followers"][0].__setitem__("name", "F 1"), "followers[0].name"),
    ],
    ids=["sqrt-neg", "log-neg", "div-zero", "huge-int", "leader-log0", "reserved", "correctors",
         "name"],
)  # fmt: skip
def test_cli_check_exits_2_with_one_line_naming_the_field(tmp_path, capsys, change, field):
    from fodesign.cli import main

    d = paper_data()
    change(d)
    p = tmp_path / "bad.yaml"
    p.write_text(yaml.safe_dump(d, sort_keys=False).replace("'1.0e8'", "1.0e+8"))
    assert main(["check", "--no-sdp", str(p)]) == 2
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and err.startswith(f"fodesign: error: {field}: expected"), err


def test_cli_check_refuses_an_alias_bomb_in_one_line(tmp_path, capsys):
    from fodesign.cli import main

    p = tmp_path / "bomb.yaml"
    p.write_text(BOMB + "name: bomb\nn_state: *i\n")
    assert main(["check", str(p)]) == 2
    err = capsys.readouterr().err.strip()
    assert err == (
        f"fodesign: error: scenario: expected at most {MAX_YAML_NODES} YAML nodes after alias "
        "expansion, got more"
    )


# ----------------------------------------------------------------------------- fuzzing
def _leaves(node, path=()):
    if isinstance(node, dict):
        for k, v in node.items():
            yield from _leaves(v, (*path, k))
    elif isinstance(node, list):
        for k, v in enumerate(node):
            yield from _leaves(v, (*path, k))
    yield path


_JUNK = st.one_of(
    st.none(), st.booleans(), st.integers(-(10**40), 10**40),
    st.floats(allow_nan=True, allow_infinity=True), st.text(max_size=30),
    st.sampled_from(["sqrt(-1)", "log(0)", "1/0", "s1**99", "exp(exp(9))", "pi", "d", "t", "v9",
                     "__import__('os')", "F1", "L6", "min(s1)", "1e400", "[]", "{}"]),
    st.lists(st.integers(-3, 3), max_size=4), st.dictionaries(st.text(max_size=5), st.integers(),
                                                             max_size=2),
)  # fmt: skip


@settings(max_examples=80, deadline=None)
@given(st.data())
def test_mutated_builtin_scenarios_load_or_fail_with_one_scenario_error(data):
    name = data.draw(st.sampled_from(list_scenarios()))
    d = parse_yaml(scenario_text(name)[0])
    paths = [p for p in _leaves(d) if p]
    for _ in range(data.draw(st.integers(1, 3))):
        path = data.draw(st.sampled_from(paths))
        node = d
        for k in path[:-1]:
            node = node[k]
        if data.draw(st.booleans()) and isinstance(node, dict):
            node.pop(path[-1], None)
        else:
            node[path[-1]] = data.draw(_JUNK)
        paths = [p for p in _leaves(d) if p]
    try:
        scenario_from_data(d)
    except ScenarioError as exc:
        assert exc.field and "\n" not in str(exc) and len(str(exc)) < 600, str(exc)[:600]


# ----------------------------------------------------------------------------- solver history
def test_history_and_soe_tol_load_and_default_to_the_full_history():
    from fodesign.fde import HISTORIES

    sim = scenario_from_data(paper_data()).simulation
    assert (sim.history, sim.soe_tol) == ("fft", None)  # today's behaviour
    for name in [*HISTORIES, "auto"]:
        d = paper_data()
        d["simulation"].update(history=name, soe_tol=1e-8)
        sim = scenario_from_data(d).simulation
        assert (sim.history, sim.soe_tol) == (name, 1e-8)


@pytest.mark.parametrize(("key", "value"), [
    ("history", "fast"), ("history", 1), ("history", None), ("soe_tol", 0.0), ("soe_tol", 0.5),
    ("soe_tol", 1e-16), ("soe_tol", "1e-8"), ("soe_tol", float("nan")),
])  # fmt: skip
def test_bad_history_or_soe_tol_names_the_field(key, value):
    d = paper_data()
    d["simulation"][key] = value
    _expect(d, f"simulation.{key}")
