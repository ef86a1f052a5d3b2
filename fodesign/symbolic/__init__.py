"""Symbolic closed-loop models (CasADi SX/MX): the single source of the simulator's right-hand
side, the generated C controller and the report's equations.

- :mod:`~fodesign.symbolic.fuzzy`: IT2 fuzzy sets and bases, eqs. (1)-(3), (10);
- :mod:`~fodesign.symbolic.agents`: follower plants, actuator faults, leaders, eqs. (4)-(5);
- :mod:`~fodesign.symbolic.controller`: observer (6)-(7), control (9), laws (15)-(17);
- :mod:`~fodesign.symbolic.layout`: where each agent's states sit (:class:`Layout`);
- :mod:`~fodesign.symbolic.network`: the stacked closed loop;
- :mod:`~fodesign.symbolic.latex`: LaTeX of every equation; :mod:`~fodesign.symbolic.summary`.
"""

from fodesign.symbolic.agents import (
    distributed_integrand,
    fault_map,
    follower_plant,
    leader_dynamics,
)
from fodesign.symbolic.assembly import initial_adaptive
from fodesign.symbolic.controller import (
    CONTROLLER_INPUTS,
    CONTROLLER_OUTPUTS,
    Neighbors,
    controller_law,
    follower_controller,
    in_neighbors,
)
from fodesign.symbolic.fuzzy import (
    BasisConditioning,
    basis_conditioning,
    basis_function,
    footprint_violations,
    membership_function,
    output_function,
    principal_sets,
    rule_table,
)
from fodesign.symbolic.latex import latex_equations
from fodesign.symbolic.layout import ADAPTIVE_VARIABLES, Layout, Location, layout_of
from fodesign.symbolic.network import NetworkModel, build_network
from fodesign.symbolic.summary import format_summary, model_summary

__all__ = [
    "ADAPTIVE_VARIABLES", "BasisConditioning", "CONTROLLER_INPUTS", "CONTROLLER_OUTPUTS",
    "Layout", "Location", "Neighbors", "NetworkModel", "basis_conditioning", "basis_function",
    "build_network", "controller_law", "distributed_integrand", "fault_map",
    "follower_controller", "follower_plant", "footprint_violations", "format_summary",
    "in_neighbors", "initial_adaptive", "latex_equations", "layout_of", "leader_dynamics",
    "membership_function", "model_summary", "output_function", "principal_sets", "rule_table",
]  # fmt: skip
