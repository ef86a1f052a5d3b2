"""What a run records besides its arrays: the solver's counters (:class:`SolverStats`) and the
run's options (:class:`TrajectoryOptions`), frozen values on a
:class:`~fodesign.simulation.Trajectory`.

JSON only through :meth:`TrajectoryOptions.as_dict` (the ``options`` of a trajectory file's
metadata) and :meth:`SolverStats.as_dict` (its ``solver_stats``): the same keys, values and
order the run's dicts had, so files written before these types read back and write again
unchanged.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Any

__all__ = ["SolverStats", "TrajectoryOptions"]


@dataclass(frozen=True)
class SolverStats:
    """The counters and choices :func:`fodesign.fde.solve` reported for a run.

    A solver reports only what applies (no ``newton_iterations`` without Newton, no
    ``soe_modes`` without the ``soe`` history): :attr:`reported` lists the keys it gave, in its
    order, and a field it did not report keeps its default. Keys of a solver method or history
    registered outside fodesign are kept in :attr:`extra`.

    Attributes
    ----------
    steps, f_evals, g_evals : int
        Accepted steps and evaluations of ``f`` and of the distributed integrand ``g``.
    window_policy_applied : int
        Uses of the window policy on a negative window tau(t).
    history, save_every, history_memory_estimate
        The history kind that ran (``"auto"`` resolved), the solver's row thinning and the
        history's estimated bytes.
    engine, engine_reason, engine_build_seconds, engine_key, engine_compiled
        The time loop that ran (``"python"`` or ``"c"``), why ``"auto"`` kept Python, seconds
        spent generating, compiling or loading the compiled loop (not part of ``wall_time``),
        its cache key and whether it was compiled now (1) or loaded (0).
    delay_buffer_rows, observe_seconds, squares
        Rows of the delay buffer, seconds in ``observe`` (not part of ``wall_time``) and the
        ``fft`` history's squares.
    soe_modes, soe_local_steps, soe_tol, soe_tol_rule, soe_kernel_bound, history_error_bound
        The ``soe`` history: modes K, local steps B, tolerance (and the rule that chose it,
        ``"fixed"`` for a number, ``"auto"``), kernel bound and the certified bound on the
        history's error.
    newton_iterations, jacobian_evals, lu_factorizations, newton_failures, delay_resolves
        The implicit ``trapezoid`` method's Newton counters.
    """

    steps: int = 0
    f_evals: int = 0
    g_evals: int = 0
    window_policy_applied: int = 0
    history: str = ""
    save_every: int = 1
    history_memory_estimate: int = 0
    engine: str = "python"
    engine_reason: str = ""
    engine_build_seconds: float = 0.0
    engine_key: str = ""
    engine_compiled: int = 0
    delay_buffer_rows: int = 0
    newton_iterations: int = 0
    jacobian_evals: int = 0
    lu_factorizations: int = 0
    newton_failures: int = 0
    delay_resolves: int = 0
    observe_seconds: float = 0.0
    squares: int = 0
    soe_modes: int = 0
    soe_local_steps: int = 0
    soe_tol: float = 0.0
    soe_tol_rule: str = ""
    soe_kernel_bound: float = 0.0
    history_error_bound: float = 0.0
    reported: tuple[str, ...] = field(default=(), repr=False)
    extra: Mapping[str, int | float | str] = field(default_factory=dict, repr=False)

    @classmethod
    def from_mapping(cls, stats: Mapping[str, Any]) -> SolverStats:
        """The stats of ``sol.stats`` (or of a file's ``solver_stats``): its numbers and text,
        in its order (anything else, e.g. arrays, is not a counter and is dropped)."""
        kept = {k: v for k, v in stats.items() if isinstance(v, int | float | str)}
        known = {f.name for f in dataclasses.fields(cls)} - {"reported", "extra"}
        return cls(
            **{k: v for k, v in kept.items() if k in known},
            reported=tuple(kept),
            extra=dict({k: v for k, v in kept.items() if k not in known}),
        )

    def was_reported(self, key: str) -> bool:
        """Whether the solver reported ``key`` (else its field holds the default)."""
        return key in self.reported

    def as_dict(self) -> dict[str, int | float | str]:
        """The ``solver_stats`` JSON record: the reported keys, in the solver's order."""
        return {k: self.extra[k] if k in self.extra else getattr(self, k) for k in self.reported}


#: Keys of a run's options written only when they apply (a baseline's name, a switching record).
#: (``soe_tol`` is always written: None there means the history's default tolerance.)
_OPTIONAL = ("faults", "t_end", "step", "method", "correctors", "window_policy", "history",
             "blowup_bound", "baseline", "baseline_parameters", "switching",
             "solver_save_every")  # fmt: skip


@dataclass(frozen=True)
class TrajectoryOptions:
    """The options a run was made with (:func:`~fodesign.simulation.simulate`), as recorded.

    Attributes
    ----------
    controller : str
        The controller's name (:attr:`Trajectory.controller`).
    faults : bool or None
        Whether the actuator faults (4) were applied; None for a record that does not say.
    t_end, step, method, correctors, window_policy, save_every, history, soe_tol
        The solver's options after validation (``step`` on the uniform grid ending at
        ``t_end``, ``history`` with ``"auto"`` resolved by the memory limit).
    blowup_bound : float or None
        The state magnitude counted as a blow-up.
    baseline, baseline_parameters
        A baseline run's name and gains (None for the proposed controller).
    switching : mapping or None
        The switching record of a run over several topologies (modes, dwell, sequence).
    solver_stats : SolverStats
        The solver's counters.
    solver_save_every : int or None
        The rows the solver itself thinned to (``save_every`` with ``soe``, else 1).
    extra : mapping
        Options of a loop registered outside fodesign, in its order.
    """

    controller: str
    faults: bool | None = None
    t_end: float | None = None
    step: float | None = None
    method: str | None = None
    correctors: int | None = None
    window_policy: str | None = None
    save_every: int = 1
    history: str | None = None
    soe_tol: float | None = None
    blowup_bound: float | None = None
    baseline: str | None = None
    baseline_parameters: Mapping[str, Any] | None = None
    switching: Mapping[str, Any] | None = None
    solver_stats: SolverStats = field(default_factory=SolverStats)
    solver_save_every: int | None = None
    extra: Mapping[str, Any] = field(default_factory=dict, repr=False)

    @property
    def proposed(self) -> bool:
        """True for the paper's controller, False for a baseline (it records its name)."""
        return self.baseline is None

    @classmethod
    def from_dict(cls, options: Mapping[str, Any]) -> TrajectoryOptions:
        """The options of a trajectory file's metadata (or of the driver's dict)."""
        names = {f.name for f in dataclasses.fields(cls)} - {"extra"}
        known = {k: v for k, v in options.items() if k in names}
        if isinstance(known.get("solver_stats"), Mapping):
            known["solver_stats"] = SolverStats.from_mapping(known["solver_stats"])
        for key in ("baseline_parameters", "switching"):  # copies: the record is not shared
            if isinstance(known.get(key), Mapping):
                known[key] = dict(known[key])
        extra = {k: v for k, v in options.items() if k not in names}
        return cls(**known, extra=dict(extra))

    def as_dict(self) -> dict[str, Any]:
        """The ``options`` JSON record of a trajectory file, keys in the driver's order."""
        out: dict[str, Any] = {}
        for f in dataclasses.fields(self):
            name = f.name
            if name == "extra":
                continue
            if name == "solver_stats":
                out.update(self.extra)  # a loop's own options came before the solver's
                out[name] = self.solver_stats.as_dict()
                continue
            value = getattr(self, name)
            if value is None and name in _OPTIONAL:
                continue
            out[name] = dict(value) if isinstance(value, Mapping) else value
        return out
