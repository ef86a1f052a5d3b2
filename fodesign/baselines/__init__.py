"""Comparison controllers of section 5.2: classical PID and type-1 Mamdani fuzzy.

Both track the containment reference ``r_i = sum_k xi_ik v_k`` (:func:`fodesign.graph.hull_weights`)
with integer-order states and run on the same plants, faults and delays as the proposed controller.
They are registered in :data:`fodesign.simulation.CONTROLLERS` (``fodesign.simulate(scenario,
controller="pid")`` / ``"type1"``); this package never imports the simulator. See :mod:`.base` for
the contract, :mod:`.pid` and :mod:`.type1` for the laws and their documented defaults. Their
parameters (per-axis gains, anti-windup, scalings) are scenario data, the optional ``baselines``
section (:mod:`fodesign.scenario.baselines`), which the registered builders read.
"""

from fodesign.baselines.base import Baseline, BaselineModel, baseline_network
from fodesign.baselines.pid import pid_baseline, pid_law
from fodesign.baselines.type1 import mamdani_function, type1_baseline, type1_law

__all__ = [
    "Baseline", "BaselineModel", "baseline_network", "mamdani_function", "pid_baseline",
    "pid_law", "type1_baseline", "type1_law",
]  # fmt: skip
