"""Performance metrics on plain arrays (the paper leaves them undefined, NOTATION 18).

Each metric is defined in one sentence in its docstring; the report quotes those sentences.
The containment error of follower i at time t is ``dist(s_i(t), Co{v_k(t)})``, the Euclidean
distance to the convex hull of the leaders' states (eqs. (11)-(12)).

The metrics of one run are a frozen :class:`RunMetrics` (:func:`trajectory_metrics`); its
``as_dict()`` is the JSON of ``metrics.json`` and of the campaign rows. The modules:
``hull`` (the exact hull distance), ``integrals`` (RMSE, ITAE, effort), ``settling``
(settling, overshoot, recovery, chatter), ``windows`` (bands and named windows), ``leaders``
(how the hull moves), ``observer`` (the observers' decay and true error), ``results`` (the
frozen values) and ``run`` (the metrics of a record and of a run).
"""

from __future__ import annotations

from fodesign.metrics.hull import MAX_EXACT_LEADERS, hull_distance, hull_distances
from fodesign.metrics.integrals import RmseStream, control_effort, itae, rmse, rmse_of_squares
from fodesign.metrics.leaders import leader_motion, leader_speed
from fodesign.metrics.observer import (
    LAW_R2,
    OBSERVER_FIT_START,
    decay_fit,
    observer_true_error,
)
from fodesign.metrics.results import (
    BandTimes,
    ChatterIndex,
    ContainmentMetrics,
    DecayFit,
    FaultResponse,
    LeaderMotion,
    ObserverMetrics,
    PerWindow,
    RunMetrics,
)
from fodesign.metrics.run import containment_metrics, trajectory_metrics
from fodesign.metrics.settling import (
    band_sensitivity,
    chatter_index,
    error_overshoot,
    overshoot,
    peak_excursion,
    recovery_time,
    rejection_time,
    settling_time,
)
from fodesign.metrics.windows import (
    BAND,
    BANDS,
    TAIL,
    TRANSIENT,
    WINDOWS,
    fault_window,
    named_windows,
)

__all__ = [
    "BAND",
    "BANDS",
    "LAW_R2",
    "MAX_EXACT_LEADERS",
    "OBSERVER_FIT_START",
    "TAIL",
    "TRANSIENT",
    "WINDOWS",
    "BandTimes",
    "ChatterIndex",
    "ContainmentMetrics",
    "DecayFit",
    "FaultResponse",
    "LeaderMotion",
    "ObserverMetrics",
    "PerWindow",
    "RmseStream",
    "RunMetrics",
    "band_sensitivity",
    "chatter_index",
    "containment_metrics",
    "control_effort",
    "decay_fit",
    "error_overshoot",
    "fault_window",
    "hull_distance",
    "hull_distances",
    "itae",
    "leader_motion",
    "leader_speed",
    "named_windows",
    "observer_true_error",
    "overshoot",
    "peak_excursion",
    "recovery_time",
    "rejection_time",
    "rmse",
    "rmse_of_squares",
    "settling_time",
    "trajectory_metrics",
]
