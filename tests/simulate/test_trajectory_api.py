"""The Python API a notebook user meets (issue 24): the trajectory records its faults and its
metadata is an attribute like its siblings."""

from __future__ import annotations

import json
from dataclasses import replace

import pytest

import fodesign
from fodesign import metrics as fm
from fodesign.errors import ScenarioError


def _same(a, b) -> bool:
    """Equal metrics (NaN equal to NaN: an undefined metric is undefined in both)."""
    return json.dumps(a.as_dict(), default=str) == json.dumps(b.as_dict(), default=str)


@pytest.fixture(scope="module")
def runs():
    sc = fodesign.load_scenario("repaired")
    return {f: fodesign.simulate(sc, t_end=0.01, faults=f) for f in (True, False)}


def test_trajectory_metrics_reads_the_faults_the_run_recorded(runs, monkeypatch):
    seen = []
    real = fm.run.containment_metrics

    def spy(*args, **kw):
        seen.append(kw["faults"])
        return real(*args, **kw)

    monkeypatch.setattr(fm.run, "containment_metrics", spy)  # where trajectory_metrics looks
    for f, traj in runs.items():
        assert traj.faults is f
        assert _same(fm.trajectory_metrics(traj), fm.trajectory_metrics(traj, faults=f))
    fm.trajectory_metrics(runs[True], faults=False)  # the keyword still overrides
    assert seen == [True, True, False, False, False]


def test_trajectory_metrics_without_a_record_asks_for_faults(runs):
    old = replace(runs[True], options=replace(runs[True].options, faults=None))
    assert old.faults is None
    with pytest.raises(ScenarioError, match="^faults: expected True or False"):
        fm.trajectory_metrics(old)
    assert fm.trajectory_metrics(old, faults=True).rmse == fm.trajectory_metrics(runs[True]).rmse


def test_metadata_is_an_attribute_and_still_callable(runs, tmp_path):
    traj = runs[False]
    meta = traj.metadata
    assert isinstance(meta, dict) and meta["controller"] == "symbolic"
    assert meta["options"]["faults"] is False and meta["scenario_name"] == "repaired"
    assert traj.metadata() == meta  # code written for the former method keeps working
    back = fodesign.load_trajectory(traj.save(tmp_path / "run.npz"))
    assert back.metadata["scenario_hash"] == meta["scenario_hash"] and back.faults is False
