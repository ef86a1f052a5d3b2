"""fodesign: fault-tolerant containment control of fractional-order multi-agent systems.

Implements and audits Hu & Niazi, "Fault-tolerant control of fractional-order multi-agent
systems using interval type-2 fuzzy logic and adaptive observers".

The package face is lazy (PEP 562): ``import fodesign`` loads nothing heavy; ``fodesign.simulate``
and the other names below import their module on first use. Importing changes no environment
variable and no matplotlib backend.
"""

from __future__ import annotations

import importlib
import importlib.metadata as _md
from typing import Any

try:
    __version__ = _md.version("fodesign")
except _md.PackageNotFoundError:  # a source tree that was never installed
    __version__ = "0+unknown"

#: Public name -> module that defines it.
_EXPORTS = {
    "Scenario": "fodesign.scenario",
    "list_scenarios": "fodesign.scenario",
    "load_scenario": "fodesign.scenario",
    "simulate": "fodesign.simulation",
    "Trajectory": "fodesign.simulation",
    "load_trajectory": "fodesign.simulation",
    "run_check": "fodesign.check",
    "trajectory_metrics": "fodesign.metrics",
}

#: Subpackages reachable as attributes after a bare ``import fodesign`` (``fodesign.scenario.load``
#: in a notebook), imported on first access like the names above.
_SUBMODULES = ("scenario", "check", "simulation", "metrics", "sweep", "tune", "compare", "report",
               "fde")  # fmt: skip

__all__ = [*_EXPORTS, "__version__"]


def __getattr__(name: str) -> Any:
    if name in _SUBMODULES:
        return importlib.import_module(f"fodesign.{name}")  # binds itself on the package
    module = _EXPORTS.get(name)
    if module is None:
        raise AttributeError(f"module 'fodesign' has no attribute {name!r}")
    value = getattr(importlib.import_module(module), name)
    globals()[name] = value  # later lookups skip __getattr__
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(__all__))
