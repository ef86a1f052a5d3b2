"""The verification report: claims, sections of one document, figures.

- :mod:`~fodesign.report.build`: :func:`build_report` (stages: certificates, simulations,
  leaders, timing, claims, figures) and :func:`write_report` (staged, atomic);
- :mod:`~fodesign.report.claims` and :mod:`~fodesign.report.evaluators`: every claim of the
  paper as a :class:`ClaimSpec` and its measured :class:`Claim`;
- :mod:`fodesign.document` (the foundation, shared with the campaign summary): the document
  model (sections, paragraphs, tables, figures, call-outs, code, equations), rendered by
  :mod:`fodesign.document.html` and :mod:`fodesign.document.markdown`;
- :mod:`~fodesign.report.sections`: the section registry :data:`SECTIONS` (one registration
  per section, shown in both renderers);
- :mod:`~fodesign.report.relations`: which scenarios a report shows together (from data);
- :mod:`~fodesign.report.figures`: plots of simulated runs (``runs``), of the fair comparison
  (``fair``), the report's figure set with captions (``catalog``); matplotlib Figures, no
  pyplot.
"""

from __future__ import annotations

import importlib

#: Public name -> submodule that defines it, loaded on first use (PEP 562), so
#: ``import fodesign.report`` stays light and ``fodesign.report.plot_controls(traj)`` works.
_EXPORTS = {
    "build_report": "build", "write_report": "build", "Report": "build",
    "plot_follower_states": "figures", "plot_observer_error": "figures",
    "plot_controls": "figures", "plot_adaptive_gains": "figures",
    "plot_states_panels": "figures", "plot_containment_errors": "figures",
    "write_simulation_figures": "figures", "save_figure": "figures",
}  # fmt: skip

__all__ = sorted(_EXPORTS)


def __getattr__(name: str) -> object:
    """Import the submodule that defines ``name`` on first access (PEP 562)."""
    module = _EXPORTS.get(name)
    if module is None:
        raise AttributeError(f"module 'fodesign.report' has no attribute {name!r}")
    value = getattr(importlib.import_module(f"fodesign.report.{module}"), name)
    globals()[name] = value  # later lookups skip __getattr__
    return value


def __dir__() -> list[str]:
    return sorted({*globals(), *__all__})
