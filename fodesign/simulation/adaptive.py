"""The final adaptive states of a run, as ``controller.initial`` scenario data (issue 13).

``{"controller.initial": adaptive_final(traj), "controller.gamma3": 0, ..., "controller.gamma8":
0}`` is the "gains frozen at their final values" variant: the adaptive laws (15) are off and
law (9) runs with the gains the run ``traj`` ended with.
"""

from __future__ import annotations

import numpy as np

from fodesign.simulation.result import Trajectory
from fodesign.symbolic.layout import ADAPTIVE_VARIABLES

__all__ = ["adaptive_final"]


def adaptive_final(traj: Trajectory) -> dict:
    """The adaptive states of the last saved row of ``traj`` in the ``controller.initial`` format.

    Parameters
    ----------
    traj : Trajectory
        A run of the proposed controller (symbolic or per-follower callables): its states hold
        the adaptive parameters of (15) in the :class:`~fodesign.symbolic.Layout`. For a run cut
        by a blow-up, the last saved (finite) row.

    Returns
    -------
    dict
        JSON-ready: ``beta``, ``mu``, ``n_hat``, ``m_hat`` a list of ``Q`` floats (one per
        follower, scenario order); ``xi_lower``, ``xi_upper`` a list of ``Q`` matrices, each a
        list of ``n_rules`` rows of ``n_state`` floats (rule ``j``, component ``k``). Loading it
        as ``controller.initial`` gives those exact values back (floats round-trip).

    Raises
    ------
    ValueError
        ``traj`` is not a run of the proposed controller (e.g. a baseline's) or its last
        adaptive states are not finite.
    """
    if not isinstance(traj, Trajectory):
        raise TypeError(f"traj: expected a Trajectory, got {type(traj).__name__}")
    lay = traj.layout
    y = np.asarray(traj.y)
    if traj.state_names or y.ndim != 2 or y.shape[1] != lay.size or not len(y):
        raise ValueError(
            f"traj: expected a run of the proposed controller with {lay.size} states in the "
            f"symbolic layout, got controller {traj.controller!r} with states of shape {y.shape}"
        )
    last = y[-1]
    block = last[lay.adaptive_offset :]
    if not np.all(np.isfinite(block)):
        raise ValueError(f"traj: expected finite final adaptive states, got non-finite ones at "
                         f"t = {float(traj.t[-1]):g}")  # fmt: skip
    q, shape = lay.n_followers, (lay.n_rules, lay.n_state)
    out: dict = {}
    for v in ADAPTIVE_VARIABLES:
        vals = [last[lay.adaptive(i, v)] for i in range(q)]
        if v.startswith("xi_"):
            out[v] = [a.reshape(shape).tolist() for a in vals]
        else:
            out[v] = [float(a[0]) for a in vals]
    return out
