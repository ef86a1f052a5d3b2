"""Short reprs for what a notebook cell shows (issue 24): under 500 characters, naming it."""

from __future__ import annotations

import fodesign
from fodesign.check import run_check
from fodesign.scenario.load import load_scenario
from fodesign.sweep import load_campaign


def test_reprs_are_short_and_say_what_it_is():
    sc = load_scenario("repaired")
    tr = fodesign.simulate(sc, t_end=0.01)
    reprs = {
        "Scenario('repaired'": repr(sc),
        "Trajectory('symbolic'": repr(tr),
        "Campaign('robustness'": repr(load_campaign("robustness")),
        "CheckResult('repaired'": repr(run_check(sc)),
    }
    for head, text in reprs.items():
        assert text.startswith(head) and len(text) < 500, text
    assert "5 followers" in reprs["Scenario('repaired'"]
    assert "completed" in reprs["Trajectory('symbolic'"]
