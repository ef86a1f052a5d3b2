"""Closed-loop simulation: a scenario and a controller in, a :class:`Trajectory` out.

One job per module:

- :mod:`~fodesign.simulation.driver`: :func:`simulate` (options, sizes, solver, result);
- :mod:`~fodesign.simulation.controllers`: the controller registry :data:`CONTROLLERS`
  (``symbolic``, ``pid``, ``type1``, ...), :class:`Callables`, :func:`casadi_controller`;
- :mod:`~fodesign.simulation.loops`: the closed loops handed to :func:`fodesign.fde.solve`;
- :mod:`~fodesign.simulation.flat`: the flat fast path of per-follower (compiled) controllers;
- :mod:`~fodesign.simulation.casadi_call`: buffered and mapped CasADi calls;
- :mod:`~fodesign.simulation.result`: :class:`Trajectory`, :class:`BlowUpRecord`, save and
  :func:`load_trajectory`;
- :mod:`~fodesign.simulation.record`: a run's options and solver counters
  (:class:`TrajectoryOptions`, :class:`SolverStats`);
- :mod:`~fodesign.simulation.adaptive`: :func:`adaptive_final`, a run's final adaptive states
  as ``controller.initial`` data;
- :mod:`~fodesign.simulation.diagnosis`: which plant term drove a blow-up;
- :mod:`~fodesign.simulation.resources`: memory and time estimated before a run;
- :mod:`~fodesign.simulation.progress`: :func:`text_progress`.
"""

from __future__ import annotations

import importlib
from typing import Any

#: Public name -> the module defining it; loaded on first access (PEP 562), so reading the
#: controller ids (the CLI's choices) does not load CasADi.
_EXPORTS = {
    "CONTROLLERS": "controllers", "Callables": "controllers", "baseline_controller": "controllers",
    "casadi_controller": "casadi_call", "simulate": "driver", "text_progress": "progress",
    "Estimate": "resources", "estimate_run": "resources", "BlowUpRecord": "result",
    "Trajectory": "result", "load_trajectory": "result", "adaptive_final": "adaptive",
    "containment_rows": "result", "SolverStats": "record", "TrajectoryOptions": "record",
    "check_run_size": "driver",
}  # fmt: skip

__all__ = sorted(_EXPORTS)


def __getattr__(name: str) -> Any:
    module = _EXPORTS.get(name)
    if module is None:
        raise AttributeError(f"module 'fodesign.simulation' has no attribute {name!r}")
    value = getattr(importlib.import_module(f"fodesign.simulation.{module}"), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(_EXPORTS))
