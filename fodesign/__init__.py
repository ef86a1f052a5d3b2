"""fodesign: fault-tolerant containment control of fractional-order multi-agent systems.

Implements and audits Hu & Niazi, "Fault-tolerant control of fractional-order multi-agent
systems using interval type-2 fuzzy logic and adaptive observers".
"""

import os as _os

# The fde solver's block products are small; multi-threaded OpenBLAS made them ~50x slower on a
# shared 2-core machine (benchmarks/bench_fde.py). Must be set before numpy loads; a value the
# caller set is kept.
_os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

from fodesign.scenario import Scenario, list_scenarios, load_scenario  # noqa: E402

__version__ = "0.1.0"
__all__ = [
    "Scenario", "Trajectory", "list_scenarios", "load_scenario", "load_trajectory", "simulate",
    "__version__",
]  # fmt: skip

# the name ``fodesign.simulate`` is the function; the module stays importable by its full path
from fodesign.simulate import Trajectory, load_trajectory, simulate  # noqa: E402
