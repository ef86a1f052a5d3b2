"""The ablation knobs of issue 13 in generated C: the type-1 basis, zero rates and per-follower
initial states follow the symbolic model; ideal leader information is refused in one line."""

from __future__ import annotations

import copy
import shutil

import numpy as np
import pytest
import yaml

from codegen.compiled import compile_controller
from codegen.embedded import write_embedded
from fodesign.cli import main as cli_main
from fodesign.errors import ScenarioError
from fodesign.scenario.load import parse_yaml, scenario_from_data, scenario_text
from fodesign.symbolic import build_network
from tests.codegen.support import OK, load_embedded, make
from tests.codegen.test_compiled import back_to_back

PAPER = parse_yaml(scenario_text("paper")[0])


def variant(name: str, *, fuzzy=None, controller=None):
    data = copy.deepcopy(PAPER)
    data["name"] = name
    data["fuzzy"].update(fuzzy or {})
    data["controller"].update(controller or {})
    return scenario_from_data(data, source=name), data


def test_c_equals_casadi_with_the_type1_basis_and_zero_rates(cache_dir):
    # gamma5, gamma6 stay on so the projection (16)-(17) of both matrices is exercised
    zero = {"gamma3": 0, "gamma4": 0, "gamma7": 0, "leakage": 0.05}
    sc, _ = variant("ablation", fuzzy={"basis": "type1"}, controller=zero)
    for i in (0, 4):
        ctrl = compile_controller(sc, i, cache_dir=cache_dir)
        worst, active = back_to_back(sc, i, ctrl, np.random.default_rng(20 + i), 2000)
        assert active.mean(axis=1).min() > 0.1
        assert max(worst.values()) <= 1e-12, worst


def test_ideal_leader_information_is_refused_before_anything_is_built(tmp_path, cache_dir):
    sc, data = variant("ideal", controller={"leader_info": "ideal"})
    with pytest.raises(ScenarioError) as info:
        compile_controller(sc, 0, cache_dir=cache_dir)
    assert info.value.field == "controller.leader_info"
    out = tmp_path / "pkg"
    with pytest.raises(ScenarioError, match="controller.leader_info"):
        write_embedded(sc, out)
    assert not out.exists()
    path = tmp_path / "ideal.yaml"
    path.write_text(yaml.safe_dump(data))
    for argv in (["simulate", str(path), "--controller", "c", "--t-end", "0.01", "--out",
                  str(tmp_path / "run")], ["codegen", str(path), "--out", str(out)]):  # fmt: skip
        assert cli_main(argv) == 2


def test_ideal_cli_error_is_one_line(tmp_path, capsys):
    _, data = variant("ideal", controller={"leader_info": "ideal"})
    path = tmp_path / "ideal.yaml"
    path.write_text(yaml.safe_dump(data))
    assert cli_main(["codegen", str(path), "--out", str(tmp_path / "pkg")]) == 2
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and err.startswith("fodesign: error: controller.leader_info: "), err


def test_embedded_init_uses_per_follower_initial_states(tmp_path, c_compiler):
    if shutil.which("make") is None:
        pytest.skip("make not installed")
    rng = np.random.default_rng(9)
    sc, _ = variant("initial", controller={"initial": {
        "beta": [0.5, 1.0, 1.5, 2.0, 2.5], "m_hat": -0.25, "xi": 0.75,
        "xi_lower": rng.normal(0, 1, (5, 5, 3)).tolist()}})  # fmt: skip
    pkg = write_embedded(sc, tmp_path / "pkg", example_steps=10, bench_repeats=50)
    r = make(pkg.directory, f"lib{pkg.name}.so")
    assert r.returncode == 0, r.stdout + r.stderr
    _, ctrls = load_embedded(pkg, sc)
    model = build_network(sc)
    lay = model.layout
    for i, c in enumerate(ctrls):
        assert c.init() == OK
        want = np.concatenate([model.y0[lay.observer(i)], model.y0[lay.adaptive(i)]])
        assert np.array_equal(c.state(), want)
