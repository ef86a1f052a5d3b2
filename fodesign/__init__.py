"""fodesign: fault-tolerant containment control of fractional-order multi-agent systems.

Implements and audits Hu & Niazi, "Fault-tolerant control of fractional-order multi-agent
systems using interval type-2 fuzzy logic and adaptive observers".
"""

from fodesign.scenario import Scenario, list_scenarios, load_scenario

__version__ = "0.1.0"
__all__ = ["Scenario", "list_scenarios", "load_scenario", "__version__"]
