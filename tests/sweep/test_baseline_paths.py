"""The sweep sets ``baselines.*`` on a base scenario without that section (issue 13, piece B),
and a misspelled path under it is still an unknown path."""

from __future__ import annotations

import copy

import numpy as np
import pytest

import fodesign
from fodesign.errors import ScenarioError
from fodesign.scenario.load import parse_yaml, scenario_from_data, scenario_text
from fodesign.sweep import load_campaign, run_variants
from fodesign.sweep.draw import apply, case_at
from fodesign.sweep.spec import expand_path, get_at, set_at
from tests.sweep.conftest import write_campaign

PID = """
name: pid-tiny
base: repaired
t_end: 0.3
step: 0.002
controller: pid
seed: 3
cases: 1
vary:
  followers.0.initial: {uniform: [[-1, -1, 0], [1, 1, 5]]}
"""


@pytest.fixture(scope="module")
def base():
    data = parse_yaml(scenario_text("repaired")[0])
    assert "baselines" not in data
    return data


def test_optional_section_paths_exist_without_the_section(base):
    assert expand_path(base, "baselines.pid.kp", "f") == [("baselines", "pid", "kp")]
    assert expand_path(base, "baselines.pid.k*", "f") == [
        ("baselines", "pid", k) for k in ("kp", "ki", "kd")
    ]
    assert expand_path(base, "baselines.type1.output_scale", "f") == [
        ("baselines", "type1", "output_scale")
    ]
    assert get_at(base, ("baselines", "pid", "kp")) == 0.8  # the default, for leaf sizes
    assert get_at(base, ("baselines", "pid", "integral_limit")) is None
    data = copy.deepcopy(base)
    set_at(data, ("baselines", "pid", "kp"), [1, 2, 3])
    assert data["baselines"] == {"pid": {"kp": [1, 2, 3]}}
    assert scenario_from_data(data).baselines.pid.kp == (1.0, 2.0, 3.0)
    # a section that is written keeps its keys and gains the optional ones
    partial = copy.deepcopy(base) | {"baselines": {"pid": {"kd": 1.0}}}
    assert expand_path(partial, "baselines.pid.k[dp]", "f") == [
        ("baselines", "pid", "kd"),
        ("baselines", "pid", "kp"),
    ]


@pytest.mark.parametrize(
    ("path", "where", "seg"),
    [("baselines.pid.kpp", "baselines.pid", "kpp"), ("baselines.pdi.kp", "baselines", "pdi"),
     ("baselinez.pid.kp", "the scenario", "baselinez"),
     ("baselines.pid.kp.0", "baselines.pid.kp", "0")],
)  # fmt: skip
def test_a_misspelled_optional_path_is_still_unknown(base, path, where, seg):
    with pytest.raises(ScenarioError, match=f"f: unknown path: {where} has no '{seg}'"):
        expand_path(base, path, "f")


def test_a_campaign_may_grid_over_a_baseline_gain(tmp_path):
    camp = load_campaign(write_campaign(tmp_path, PID + "grid:\n  baselines.pid.kp: [1, 5]\n"))
    data = apply(parse_yaml(camp.base_text), case_at(camp, 1).assignments)
    assert scenario_from_data(data).baselines.pid.kp == 5.0
    bad = PID + "grid:\n  baselines.pid.kp: [1, -5]\n"
    with pytest.raises(
        ScenarioError,
        match=r"grid.baselines.pid.kp\[1\]: makes the scenario "
        r"invalid: baselines.pid.kp: expected a number >= 0",
    ):
        load_campaign(write_campaign(tmp_path, bad, "bad.yaml"))  # fmt: skip


def test_run_variants_sets_per_axis_pid_gains(tmp_path):
    distributed = pytest.importorskip("distributed")
    camp = load_campaign(write_campaign(tmp_path, PID))
    with distributed.Client(processes=False, n_workers=1, threads_per_worker=1,
                            dashboard_address=":0") as client:  # fmt: skip
        df = run_variants(camp, [{"baselines.pid.kp": [1, 2, 3]}, {}], cases=[0], client=client)
    assert list(df["status"]) == ["ok", "ok"], df["message"].tolist()
    tuned, default = df.iloc[0], df.iloc[1]
    assert tuned["rmse"] != default["rmse"]
    # the same run by hand: the case's scenario with the section written out
    data = apply(parse_yaml(camp.base_text), case_at(camp, 0).assignments)
    data["baselines"] = {"pid": {"kp": [1, 2, 3]}}
    tr = fodesign.simulate(scenario_from_data(data), controller="pid", t_end=0.3, step=0.002,
                           save_every=1, history=camp.history)  # fmt: skip
    from fodesign.metrics import trajectory_metrics

    m = trajectory_metrics(tr, faults=True)
    assert tuned["rmse"] == pytest.approx(m.rmse, rel=1e-12)
    assert np.isfinite(tuned["rmse"])
