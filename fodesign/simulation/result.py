"""A simulated run and its file: :class:`Trajectory`, :class:`BlowUpRecord`, save and load.

A trajectory file is one ``.npz`` (``t``, ``y``, ``controls``, ``observer_error`` and a JSON
``meta`` entry with the scenario source, its SHA-256, the options, the blow-up record and the
package versions of :func:`fodesign.versions.package_versions`), written atomically.
"""

from __future__ import annotations

import io
import json
from collections.abc import Mapping
from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path

import numpy as np

from fodesign.atomic import write_bytes
from fodesign.scenario.model import Scenario
from fodesign.simulation.record import TrajectoryOptions
from fodesign.symbolic.network import Layout
from fodesign.versions import package_versions

__all__ = ["BlowUpRecord", "TRAJECTORY_FORMAT", "Trajectory", "load_trajectory"]

TRAJECTORY_FORMAT = 1


@dataclass(frozen=True)
class BlowUpRecord:
    """Where and why a run stopped early.

    ``t`` is the time of the rejected step, ``index`` the flat state index, ``name`` its
    readable name (``"F4.s1"``), ``reason`` ``"non-finite"``, ``"bound"`` or ``"newton"``
    (:class:`fodesign.fde.BlowUp`; for ``"newton"`` the state shown is the one that grew fastest
    relative to its size over the last good step, and ``value`` its last good value).
    ``t_last`` is the last saved time. ``term``/``term_value``: for a plant state, the largest
    of the plant's right-hand-side terms (4)-(5) ``A s``, ``g_delayed``, ``z`` (distributed
    delay), ``g_unknown``, ``u_F``, ``uncertainty`` in that component at the last good step
    (all six in ``terms``).
    """

    t: float
    index: int
    agent: str
    variable: str
    name: str
    value: float
    reason: str
    t_last: float
    term: str | None = None
    term_value: float | None = None
    terms: Mapping[str, float] = field(default_factory=dict)

    @property
    def message(self) -> str:
        what = {
            "non-finite": "is non-finite",
            "bound": f"exceeds the blow-up bound ({self.value:.3g})",
            "newton": f"escapes (implicit step has no solution; last value {self.value:.3g})",
        }.get(self.reason, self.reason)
        extra = f" (largest term: {self.term} = {self.term_value:.3g})" if self.term else ""
        return f"blow-up at t = {self.t:.4g} s: {self.name} {what}{extra}"


def _layout_dict(lay: Layout) -> dict:
    return {
        "n_followers": lay.n_followers, "n_leaders": lay.n_leaders, "n_state": lay.n_state,
        "n_rules": lay.n_rules, "follower_names": list(lay.follower_names),
        "leader_names": list(lay.leader_names),
    }  # fmt: skip


@dataclass(frozen=True, eq=False)
class Trajectory:
    """A simulated run (possibly cut short by a blow-up).

    Attributes
    ----------
    t : ndarray (T,)
        Saved times (every ``options.save_every``-th step and the last one computed).
    y : ndarray (T, dim)
        States. Columns ``[0, layout.n_physical)`` are plants and leaders in the
        :class:`~fodesign.symbolic.Layout` of the symbolic network. For the proposed controller
        the rest is observers and adaptive states in that Layout (``dim = layout.size``); for a
        baseline, its own states, named by ``state_names`` (``"F1.int1"`` ...).
    layout : Layout
    controller : str
        The registered id (``"symbolic"``, ``"pid"``, ``"type1"``, ...), the name of a
        :class:`~fodesign.simulation.Callables` (``"callables"`` by default; the CLI records
        compiled C controllers as ``"c"``) or a Baseline object's name.
    controls : ndarray (T, Q, n)
        Commanded ``u_i`` of (9) (before the actuator fault), recomputed from the saved states
        by the same controller.
    observer_error : ndarray (T,) or None
        ``||Ytil(t)||`` of (13), ``Ytil = (Omega_1 x I) Upsilon + (Omega_2 x I) v``; None for a
        baseline (no observer).
    blowup : BlowUpRecord or None
    options : TrajectoryOptions
        Solver and controller options of the run and the solver's counters
        (``options.solver_stats``, a :class:`SolverStats`).
    wall_time : float
        Seconds spent in the solver's time loop (building the model and the compiled loop
        excluded: ``options.solver_stats.engine_build_seconds``).
    scenario : Scenario or None
        The scenario (rebuilt from its source text by :func:`load_trajectory`).
    state_names : tuple of str
        Names of the controller-state columns of a baseline run (empty for the proposed one).
    """

    t: np.ndarray
    y: np.ndarray
    layout: Layout
    controller: str
    controls: np.ndarray
    observer_error: np.ndarray | None
    blowup: BlowUpRecord | None
    options: TrajectoryOptions
    wall_time: float
    scenario: Scenario | None = field(default=None, repr=False)
    state_names: tuple[str, ...] = ()

    def __repr__(self) -> str:
        # a notebook cell shows this: what ran and how it ended, not the arrays
        end = "completed" if self.blowup is None else f"blew up at t = {self.blowup.t:g}"
        return (
            f"Trajectory({self.controller!r}: {len(self.t)} rows x {self.y.shape[1]} "
            f"states, t in [0, {float(self.t[-1]):g}], {end}, solver {self.wall_time:.3g} s)"
        )

    # -- views ---------------------------------------------------------------------------------
    @property
    def faults(self) -> bool | None:
        """Whether the run applied the scenario's actuator faults (4) (``options.faults``;
        None for a record that does not say)."""
        f = self.options.faults
        return f if isinstance(f, bool) else None

    @property
    def proposed(self) -> bool:
        """True for the paper's controller (observer and adaptive states in ``y``); False for a
        baseline (its run records ``options.baseline``; it may have no states at all)."""
        return self.options.proposed

    @property
    def followers(self) -> np.ndarray:
        """``s_i(t)``, shape (T, Q, n)."""
        lay = self.layout
        return self.y[:, : lay.leader_offset].reshape(-1, lay.n_followers, lay.n_state)

    @property
    def leaders(self) -> np.ndarray:
        """``v_k(t)``, shape (T, R, n)."""
        lay = self.layout
        return self.y[:, lay.leader_offset : lay.observer_offset].reshape(
            -1, lay.n_leaders, lay.n_state
        )

    @property
    def observers(self) -> np.ndarray | None:
        """``Upsilon_i(t)`` of (6), shape (T, Q, n); None for a baseline."""
        if not self.proposed:
            return None
        lay = self.layout
        return self.y[:, lay.observer_offset : lay.adaptive_offset].reshape(
            -1, lay.n_followers, lay.n_state
        )

    def _adaptive(self) -> np.ndarray | None:
        if not self.proposed:
            return None
        lay = self.layout
        return self.y[:, lay.adaptive_offset :].reshape(-1, lay.n_followers, lay.n_adaptive)

    def _scalar_gain(self, k: int) -> np.ndarray | None:
        a = self._adaptive()
        return None if a is None else a[:, :, k]

    @property
    def beta(self) -> np.ndarray | None:
        """``beta_hat_i`` of (9), (15), shape (T, Q)."""
        return self._scalar_gain(0)

    @property
    def mu(self) -> np.ndarray | None:
        """``mu_hat_i`` of (6), (9), (15), shape (T, Q)."""
        return self._scalar_gain(1)

    @property
    def n_hat(self) -> np.ndarray | None:
        """``N_hat_i`` (the Q-hat of (9), NOTATION 2), shape (T, Q)."""
        return self._scalar_gain(2)

    @property
    def m_hat(self) -> np.ndarray | None:
        """``M_hat_i`` of (6), (9), (15), shape (T, Q)."""
        return self._scalar_gain(3)

    def _xi(self, lower: bool) -> np.ndarray | None:
        a = self._adaptive()
        if a is None:
            return None
        lay = self.layout
        rn = lay.n_rules * lay.n_state
        blk = a[:, :, 4 : 4 + rn] if lower else a[:, :, 4 + rn : 4 + 2 * rn]
        return blk.reshape(a.shape[0], lay.n_followers, lay.n_rules, lay.n_state)

    @property
    def xi_lower(self) -> np.ndarray | None:
        """``Xi_hat_l`` of (9), (15), shape (T, Q, rules, n)."""
        return self._xi(True)

    @property
    def xi_upper(self) -> np.ndarray | None:
        """``Xi_hat_r`` of (9), (15), shape (T, Q, rules, n)."""
        return self._xi(False)

    @property
    def baseline_states(self) -> np.ndarray | None:
        """A baseline's own states, shape (T, Q, m) (names: ``state_names``); None otherwise."""
        if self.proposed:
            return None
        q, p = self.layout.n_followers, self.layout.n_physical
        return self.y[:, p:].reshape(len(self.t), q, (self.y.shape[1] - p) // q)

    @cached_property
    def containment_error(self) -> np.ndarray:
        """``dist(s_i(t), Co{v_k(t)})`` (eqs. (11)-(12)), shape (T, Q)."""
        return containment_rows(self.layout, self.y)

    # -- persistence ---------------------------------------------------------------------------
    @property
    def metadata(self) -> Metadata:
        """What :meth:`save` records besides the arrays (a dict; an attribute like its
        siblings, and still callable as the former method, ``traj.metadata()``)."""
        sc = self.scenario
        return Metadata(
            {
                "format": TRAJECTORY_FORMAT,
                "controller": self.controller,
                "options": self.options.as_dict(),
                "wall_time": self.wall_time,
                "layout": _layout_dict(self.layout),
                "state_names": list(self.state_names),
                "blowup": None if self.blowup is None else _blowup_dict(self.blowup),
                "scenario_name": None if sc is None else sc.name,
                "scenario_source": None if sc is None else sc.source,
                "scenario_hash": None if sc is None else sc.hash,
                "versions": package_versions(),
            }
        )

    def _repr_html_(self) -> str:
        """A small table for a notebook: controller, scenario, size, horizon, outcome."""
        sc = self.scenario
        end = "completed" if self.blowup is None else self.blowup.message
        from fodesign.document.html import html_table

        return html_table("Trajectory", [
            ("controller", self.controller), ("scenario", "—" if sc is None else sc.name),
            ("rows x states", f"{len(self.t)} x {self.y.shape[1]}"),
            ("t", f"[0, {float(self.t[-1]):g}] s, h = {self.options.step or '?'}"),
            ("faults", {True: "on", False: "off", None: "not recorded"}[self.faults]),
            ("outcome", end), ("solver wall time", f"{self.wall_time:.3g} s"),
        ])  # fmt: skip

    def save(self, path: str | Path) -> Path:
        """Write ``t``, ``y``, ``controls``, ``observer_error`` and the metadata to ``.npz``.

        The metadata (JSON in the ``meta`` entry) holds the scenario source text and its
        SHA-256, the options, the blow-up record and the package versions
        (:func:`fodesign.versions.package_versions`). Written atomically
        (:func:`fodesign.atomic.write_bytes`), so a failure leaves nothing.
        """
        path = Path(path)
        if path.suffix != ".npz":
            path = (
                path.with_suffix(path.suffix + ".npz") if path.suffix else path.with_suffix(".npz")
            )
        arrays = {"t": self.t, "y": self.y, "controls": self.controls,
                  "meta": np.array(json.dumps(self.metadata, allow_nan=True))}  # fmt: skip
        if self.observer_error is not None:
            arrays["observer_error"] = self.observer_error
        buf = io.BytesIO()
        np.savez(buf, **arrays)
        return write_bytes(path, buf.getvalue())


class Metadata(dict):
    """The metadata of a trajectory: a plain dict, also callable (returns itself) so code
    written for the former method ``traj.metadata()`` keeps working."""

    def __call__(self) -> Metadata:
        return self


def _blowup_dict(b: BlowUpRecord) -> dict:
    return {
        "t": b.t, "index": b.index, "agent": b.agent, "variable": b.variable, "name": b.name,
        "value": b.value, "reason": b.reason, "t_last": b.t_last, "term": b.term,
        "term_value": b.term_value, "terms": dict(b.terms), "message": b.message,
    }  # fmt: skip


def load_trajectory(path: str | Path) -> Trajectory:
    """Read a :meth:`Trajectory.save` file; the scenario is rebuilt from its stored source.

    Raises
    ------
    ValueError
        If the file is not a fodesign trajectory or its scenario source does not match its
        recorded hash.
    """
    from fodesign.scenario.load import parse_yaml, scenario_from_data

    with np.load(Path(path), allow_pickle=False) as d:
        if "meta" not in d or "t" not in d or "y" not in d:
            raise ValueError(f"path: expected a fodesign trajectory .npz, got {str(path)!r}")
        meta = json.loads(str(d["meta"]))
        t, y, controls = d["t"], d["y"], d["controls"]
        obs_err = d["observer_error"] if "observer_error" in d else None
    lay = meta["layout"]
    layout = Layout(
        n_followers=lay["n_followers"], n_leaders=lay["n_leaders"], n_state=lay["n_state"],
        n_rules=lay["n_rules"], follower_names=tuple(lay["follower_names"]),
        leader_names=tuple(lay["leader_names"]),
    )  # fmt: skip
    scenario = None
    src = meta.get("scenario_source")
    if src:
        scenario = scenario_from_data(parse_yaml(src), source=src)
        if scenario.hash != meta.get("scenario_hash"):
            raise ValueError("scenario_source: expected text matching scenario_hash, got another")
    b = meta.get("blowup")
    blow = None
    if b is not None:
        blow = BlowUpRecord(
            t=b["t"], index=b["index"], agent=b["agent"], variable=b["variable"], name=b["name"],
            value=b["value"], reason=b["reason"], t_last=b["t_last"], term=b["term"],
            term_value=b["term_value"], terms=b.get("terms", {}),
        )  # fmt: skip
    return Trajectory(
        t=t, y=y, layout=layout, controller=meta["controller"], controls=controls,
        observer_error=obs_err, blowup=blow, options=TrajectoryOptions.from_dict(meta["options"]),
        wall_time=meta["wall_time"], scenario=scenario, state_names=tuple(meta["state_names"]),
    )  # fmt: skip


def containment_rows(layout: Layout, Y: np.ndarray) -> np.ndarray:
    """``dist(s_i, Co{v_k})`` (eqs. (11)-(12)) of raw solver rows ``Y`` (T, layout.size):
    shape (T, Q). What :attr:`Trajectory.containment_error` computes on the kept rows, for
    ``simulate(observe=...)`` on every step."""
    from fodesign.metrics import hull_distances

    lay = layout
    fol = Y[:, : lay.leader_offset].reshape(-1, lay.n_followers, lay.n_state)
    lead = Y[:, lay.leader_offset : lay.observer_offset].reshape(-1, lay.n_leaders, lay.n_state)
    return hull_distances(fol, lead)  # one face set-up per sample for all followers
