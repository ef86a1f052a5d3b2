"""``adaptive_final``: a run's final adaptive states as ``controller.initial`` data (issue 13),
and the "gains frozen at their final values" run built from it."""

from __future__ import annotations

import copy
import json

import numpy as np
import pytest
import yaml

import fodesign
from fodesign.scenario.load import parse_yaml, scenario_from_data, scenario_text
from fodesign.simulation import adaptive_final, simulate
from fodesign.symbolic import follower_controller
from fodesign.symbolic.layout import ADAPTIVE_VARIABLES
from fodesign.symbolic.network import build_network

PAPER = parse_yaml(scenario_text("paper")[0])
T_END, STEP = 0.2, 0.01


@pytest.fixture(scope="module")
def first():
    traj = simulate(fodesign.load_scenario("paper"), t_end=T_END, step=STEP)
    assert traj.blowup is None
    return traj


def frozen_data(final: dict) -> dict:
    data = copy.deepcopy(PAPER)
    data["controller"]["initial"] = final
    data["controller"].update({f"gamma{k}": 0 for k in range(3, 9)})
    return data


def test_format_is_the_initial_section(first):
    final = adaptive_final(first)
    lay = first.layout
    assert list(final) == list(ADAPTIVE_VARIABLES)
    assert json.loads(json.dumps(final, allow_nan=False)) == final  # JSON-ready, exact floats
    for v in ("beta", "mu", "n_hat", "m_hat"):
        assert final[v] == [first.y[-1, lay.adaptive(i, v)][0] for i in range(lay.n_followers)]
    for v in ("xi_lower", "xi_upper"):
        got = np.array(final[v])
        assert got.shape == (lay.n_followers, lay.n_rules, lay.n_state)
        assert np.array_equal(got[2].ravel(), first.y[-1, lay.adaptive(2, v)])  # row-major
    assert any(b != 0 for b in final["beta"])  # the run did adapt


def test_frozen_run_keeps_the_final_gains_and_continues_with_them(first):
    final = json.loads(json.dumps(adaptive_final(first)))
    sc = scenario_from_data(frozen_data(final), source="frozen")
    second = simulate(sc, t_end=T_END, step=STEP)
    lay = second.layout
    assert second.blowup is None
    block = second.y[:, lay.adaptive_offset :]
    # exact: the laws (15) are off, every saved row holds the first run's final values
    assert np.array_equal(block, np.broadcast_to(first.y[-1, lay.adaptive_offset :], block.shape))
    # the first step's control is law (9) with the first run's final gains (independent path:
    # the original scenario's per-follower Function at the continued state)
    y = np.concatenate([second.y[0, : lay.adaptive_offset], first.y[-1, lay.adaptive_offset :]])
    model = build_network(fodesign.load_scenario("paper"))
    for i in range(lay.n_followers):
        u = np.asarray(follower_controller(sc, i)(**model.controller_args(0.0, y, i))["u"])
        np.testing.assert_allclose(second.controls[0, i], u.ravel(), rtol=1e-12, atol=1e-14)
    assert np.abs(second.controls[0] - first.controls[0]).max() > 1e-6  # the gains matter


def test_values_survive_a_yaml_file(first, tmp_path):
    final = adaptive_final(first)
    path = tmp_path / "frozen.yaml"
    path.write_text(yaml.safe_dump(frozen_data(final)))
    model = build_network(fodesign.load_scenario(path))
    lay = model.layout
    assert np.array_equal(model.y0[lay.adaptive_offset :], first.y[-1, lay.adaptive_offset :])


def test_a_baseline_run_is_refused():
    traj = simulate(fodesign.load_scenario("paper"), controller="pid", t_end=0.05, step=0.01)
    with pytest.raises(ValueError, match="traj: expected a run of the proposed controller"):
        adaptive_final(traj)
    with pytest.raises(TypeError, match="traj"):
        adaptive_final({"y": []})
