"""Scenario files: typed values, safe expressions, loading and the built-in scenarios."""

from fodesign.scenario.expr import parse_expression, state_symbols, t, to_casadi
from fodesign.scenario.load import list_scenarios, load_scenario, scenario_text
from fodesign.scenario.model import (
    ControllerSpec,
    FaultWindow,
    Follower,
    FuzzySpec,
    Leader,
    Scenario,
    SimulationSpec,
)

__all__ = [
    "ControllerSpec", "FaultWindow", "Follower", "FuzzySpec", "Leader", "Scenario",
    "SimulationSpec", "list_scenarios", "load_scenario", "parse_expression", "scenario_text",
    "state_symbols", "t", "to_casadi",
]  # fmt: skip
