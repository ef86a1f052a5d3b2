"""The ablation keys of issue 13 in scenario files: documented, refused with exit 2 and one line
when invalid, and carried through the synthetic scaler."""

from __future__ import annotations

import copy
import re
from pathlib import Path

import numpy as np
import pytest
import yaml

from fodesign.cli import main
from fodesign.scenario.load import load_scenario, parse_yaml, scenario_text
from fodesign.scenario.load_control import BASES, CONTROLLER_KEYS, INITIAL_KEYS, LEADER_INFO
from fodesign.scenario.synthetic import scaled_scenario

ROOT = Path(__file__).resolve().parents[2]
PAPER = parse_yaml(scenario_text("paper")[0])


def write(tmp_path: Path, edit) -> Path:
    data = copy.deepcopy(PAPER)
    edit(data)
    path = tmp_path / "s.yaml"
    path.write_text(yaml.safe_dump(data))
    return path


def test_docs_name_every_new_key_and_value():
    doc = (ROOT / "docs" / "scenario-format.md").read_text()
    rows = {m.group(1) for m in re.finditer(r"^\| `([\w.\[\]]+)`", doc, flags=re.M)}
    assert {"fuzzy.basis", "controller.leader_info", "controller.initial"} <= rows
    initial_row = next(ln for ln in doc.splitlines() if ln.startswith("| `controller.initial`"))
    for key in INITIAL_KEYS:
        assert f"`{key}`" in initial_row, key
    assert "leader_info" in CONTROLLER_KEYS
    for value in (*BASES, *LEADER_INFO):
        assert f"`{value}`" in doc, value


@pytest.mark.parametrize("edit, field", [
    (lambda d: d["fuzzy"].update(basis="interval"), "fuzzy.basis"),
    (lambda d: d["controller"].update(leader_info=True), "controller.leader_info"),
    (lambda d: d["controller"].update(gamma2=0), "controller.gamma2"),
    (lambda d: d["controller"].update(gamma6=-1), "controller.gamma6"),
    (lambda d: d["controller"]["initial"].update(beta=[0, 1]), "controller.initial.beta"),
    (lambda d: d["controller"]["initial"].update(xi_lower=[[[0.0]]] * 5),
     "controller.initial.xi_lower[0]"),
])  # fmt: skip
def test_invalid_values_exit_2_with_one_line(tmp_path, capsys, edit, field):
    path = write(tmp_path, edit)
    assert main(["check", str(path), "-q"]) == 2
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and err.startswith(f"fodesign: error: {field}: expected"), err


def test_zero_rates_and_knobs_load_and_check(tmp_path, capsys):
    def edit(d):
        d["fuzzy"]["basis"] = "type1"
        d["controller"].update({f"gamma{k}": 0 for k in range(3, 9)}, leader_info="ideal")

    path = write(tmp_path, edit)
    sc = load_scenario(path)
    assert sc.fuzzy.basis == "type1" and sc.controller.leader_info == "ideal"
    assert np.all(sc.controller.gamma[:, 2:] == 0)
    assert main(["check", str(path), "-q"]) in (0, 1)  # a verdict, not an input error


def test_scaled_scenarios_cycle_per_follower_initial_states(tmp_path):
    q = len(PAPER["followers"])

    def edit(d):
        d["controller"]["initial"] = {
            "beta": [float(k) for k in range(q)],
            "xi_upper": [[[float(k)] * 3] * 5 for k in range(q)],
        }

    sc = scaled_scenario(7, base=write(tmp_path, edit))
    c = sc.controller
    assert c.initial_beta.tolist() == [k % q for k in range(7)]
    assert c.initial_xi_upper.shape == (7, 5, 3) and c.initial_xi_upper[6, 0, 0] == 6 % q
