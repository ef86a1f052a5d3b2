"""Degenerate scenario values reach the user as one ScenarioError naming the scenario field."""

from __future__ import annotations

import pytest

import fodesign
from fodesign.errors import ScenarioError
from fodesign.scenario.load import parse_yaml, scenario_from_data
from fodesign.simulation import simulate


def _edited(edit, tag: str):
    paper = fodesign.load_scenario("paper")
    data = parse_yaml(paper.source)
    edit(data)
    return scenario_from_data(data, source=paper.source + f"\n# {tag}\n")


def test_negative_constant_delay_names_the_follower():
    def edit(d):
        d["followers"][3]["delay"] = -0.1

    with pytest.raises(ScenarioError) as exc:
        simulate(_edited(edit, "delay -0.1"), t_end=0.05)
    assert exc.value.field == "followers[3].delay" and "-0.1" in exc.value.message


def test_delay_turning_negative_during_the_run_names_the_follower():
    # the solver's DelayError (component 3 n + k, at t = 0.03 s) in the scenario's words
    def edit(d):
        d["followers"][1]["delay"] = "0.0295 - t"

    with pytest.raises(ScenarioError) as exc:
        simulate(_edited(edit, "delay 0.0295 - t"), t_end=0.05)
    assert exc.value.field == "followers[1].delay"
    assert "t = 0.03 s" in exc.value.message and exc.value.__cause__ is None


def test_window_error_names_the_scenario_key_and_suggests_abs():
    def edit(d):
        d["followers"][0]["window"] = "0.0195 - t"

    with pytest.raises(ScenarioError) as exc:
        simulate(_edited(edit, "window 0.0195 - t"), t_end=0.05, window_policy="error")
    e = exc.value
    assert e.field == "simulation.window_policy" and "followers[0].window" in e.message
    assert "'window_policy: abs'" in e.message and "scenario file" in e.message
    assert "window_policy='abs'" not in str(e)  # no Python API wording
    # under the suggested policy the same scenario runs
    tr = simulate(_edited(edit, "window 0.0195 - t"), t_end=0.05, window_policy="abs")
    assert tr.options.solver_stats.window_policy_applied > 0
