"""Scenario files: typed values, safe expressions, loading, plant types and the built-ins.

A follower's dynamics is a tagged type from the registry :data:`PLANTS` (the paper's plant
(4)-(5) first, and the default); see :mod:`fodesign.scenario.plants`.
"""

from fodesign.scenario.expr import parse_expression, state_symbols, t, to_casadi
from fodesign.scenario.load import list_scenarios, load_scenario, scenario_text
from fodesign.scenario.model import (
    ControllerSpec,
    FaultWindow,
    Follower,
    FuzzySpec,
    Leader,
    ReportSpec,
    Scenario,
    SimulationSpec,
)
from fodesign.scenario.plants import PLANTS, PaperPlant, Plant, PlantContext

#: ``fodesign.scenario.load("repaired")``: the loader, not its submodule (the import above bound
#: the name to the module :mod:`fodesign.scenario.load`, which is not callable; importing
#: from that module, ``from fodesign.scenario.load import ...``, still works).
load = load_scenario

__all__ = [
    "PLANTS", "ControllerSpec", "FaultWindow", "Follower", "FuzzySpec", "Leader", "PaperPlant",
    "Plant", "PlantContext", "ReportSpec", "Scenario", "SimulationSpec", "list_scenarios", "load",
    "load_scenario", "parse_expression", "scenario_text", "state_symbols", "t", "to_casadi",
]  # fmt: skip
