"""The report's figures (matplotlib Figures made directly, never through pyplot).

- :mod:`~fodesign.report.figures.runs`: plots of simulated runs (states, controls, observer
  error, adaptive gains, containment errors, metric bars, runtime scaling, leaders'
  divergence), each returning a Figure; re-exported here (``from fodesign.report.figures
  import plot_follower_states``);
- :mod:`~fodesign.report.figures.fair`: box plots and tuning curves of the fair comparison;
- :mod:`~fodesign.report.figures.catalog`: which figures the report shows, with their captions;
- :mod:`~fodesign.report.figures.helpers`: detached figures, line thinning, colours, PNG/SVG
  output.
"""

from __future__ import annotations

from fodesign.report.figures.helpers import (
    CONTROLLER_COLORS,
    MAX_POINTS,
    render_figure,
    save_figure,
)
from fodesign.report.figures.runs import (
    MAX_LINES,
    plot_adaptive_gains,
    plot_containment_errors,
    plot_controls,
    plot_follower_states,
    plot_leader_divergence,
    plot_metric_bars,
    plot_observer_error,
    plot_runtime_scaling,
    plot_states_panels,
    write_simulation_figures,
)

__all__ = ["CONTROLLER_COLORS", "MAX_LINES", "MAX_POINTS", "plot_adaptive_gains",
           "plot_containment_errors", "plot_controls", "plot_follower_states",
           "plot_leader_divergence", "plot_metric_bars", "plot_observer_error",
           "plot_runtime_scaling", "plot_states_panels", "render_figure", "save_figure",
           "write_simulation_figures"]  # fmt: skip
