"""The metrics of one run as frozen values; JSON (``as_dict``) only at the edge.

:class:`ContainmentMetrics` is what :func:`fodesign.metrics.containment_metrics` measures on a
record, :class:`RunMetrics` what :func:`fodesign.metrics.trajectory_metrics` adds for a
completed run (the observer, the disturbance rejection, the sampling). ``as_dict()`` gives the
keys and values that ``metrics.json`` and the campaign tables have always held, in the same
order (``tests/metrics/test_run_metrics.py`` pins them).
"""

from __future__ import annotations

from dataclasses import dataclass, fields
from typing import Generic, TypeVar

from fodesign.metrics.windows import WINDOWS

#: A time span (a, b) in s.
Span = tuple[float, float]
T = TypeVar("T")


def _json(x: object) -> object:
    """A span as the JSON list it has always been written as; other values as they are."""
    return [float(x[0]), float(x[1])] if isinstance(x, tuple) else x


@dataclass(frozen=True)
class PerWindow(Generic[T]):
    """One value per named window (:data:`fodesign.metrics.WINDOWS`); None where the window is
    empty on the record (or the value undefined there)."""

    transient: T | None
    pre_fault: T | None
    fault: T | None
    post_fault: T | None

    def items(self) -> tuple[tuple[str, T | None], ...]:
        return tuple((k, getattr(self, k)) for k in WINDOWS)

    def as_dict(self) -> dict:
        return {k: _json(v) for k, v in self.items()}


@dataclass(frozen=True)
class BandTimes:
    """A settling time for each band of a sensitivity check (``bands[j]`` -> ``times[j]``)."""

    bands: tuple[float, ...]
    times: tuple[float, ...]

    def at(self, band: float) -> float:
        """The time for ``band`` (``KeyError`` for a band not checked)."""
        for b, t in zip(self.bands, self.times, strict=True):
            if b == band:
                return t
        raise KeyError(band)

    def as_dict(self) -> dict[str, float]:
        """``{"0.02": t, ...}``: each band by its shortest decimal (``f"{b:g}"``)."""
        return {f"{b:g}": t for b, t in zip(self.bands, self.times, strict=True)}


@dataclass(frozen=True)
class ChatterIndex:
    """:func:`fodesign.metrics.chatter_index` on the whole record and after the transient
    (None: undefined, or the record ends at or before the transient)."""

    whole: float | None
    after_transient: float | None

    def as_dict(self) -> dict:
        return {"whole": self.whole, "after_transient": self.after_transient}


@dataclass(frozen=True)
class LeaderMotion:
    """:func:`fodesign.metrics.leader_motion`: the leaders' largest speed and end-to-end
    displacement on ``window``."""

    window: Span
    speed_max: float
    displacement: float

    def as_dict(self) -> dict:
        return {"window": _json(self.window), "speed_max": self.speed_max,
                "displacement": self.displacement}  # fmt: skip


@dataclass(frozen=True)
class FaultResponse:
    """How the worst follower's hull distance answers the actuator faults of (4), for a run
    that applied them and whose record reaches the onset."""

    #: (earliest onset, latest clearance) of the followers' fault windows.
    window: Span
    recovery_time: float
    #: Largest error on the ``fault`` window (None where that window holds no sample).
    peak_excursion: float | None
    recovery_band_sensitivity: BandTimes


@dataclass(frozen=True)
class DecayFit:
    """:func:`fodesign.metrics.decay_fit`: ``|err| ~ exp(-rate t)`` against ``t^-exponent``
    on ``window`` (None: fewer than three positive samples to fit)."""

    window: Span
    exp_rate: float | None
    exp_r2: float | None
    power_exponent: float | None
    power_r2: float | None
    law: str

    def as_dict(self) -> dict:
        return {"window": _json(self.window), "exp_rate": self.exp_rate, "exp_r2": self.exp_r2,
                "power_exponent": self.power_exponent, "power_r2": self.power_r2,
                "law": self.law}  # fmt: skip


@dataclass(frozen=True)
class ObserverMetrics:
    """The observers (6): settling of ``||Y~||`` of (13) into the band, its decay law, and with
    the hull weights xi (Lemma 6) the true error's settling and its largest ratio to ``||Y~||``."""

    convergence: float
    band_sensitivity: BandTimes
    decay: DecayFit
    true_convergence: float | None = None
    true_band_sensitivity: BandTimes | None = None
    error_ratio: float | None = None

    def as_dict(self) -> dict:
        true = self.true_band_sensitivity
        return {"observer_convergence": self.convergence,
                "observer_band_sensitivity": self.band_sensitivity.as_dict(),
                "observer_decay": self.decay.as_dict(),
                "observer_true_convergence": self.true_convergence,
                "observer_true_band_sensitivity": None if true is None else true.as_dict(),
                "observer_error_ratio": self.error_ratio}  # fmt: skip


#: The keys of :meth:`ObserverMetrics.as_dict`, all None for a run without observers (in the
#: order metrics.json has always listed them for such a run).
OBSERVER_KEYS = ("observer_convergence", "observer_true_convergence",
                 "observer_band_sensitivity", "observer_true_band_sensitivity",
                 "observer_error_ratio", "observer_decay")  # fmt: skip


@dataclass(frozen=True)
class ContainmentMetrics:
    """The containment metrics of one record on its full grid (see
    :func:`fodesign.metrics.containment_metrics` for each one's definition).

    A value is None where it is undefined (an empty or one-point window, issue 25).
    """

    rmse: float | None
    rmse_windows: PerWindow[float]
    rmse_after_transient: float | None
    itae: float
    windows: PerWindow[Span]
    transient: float
    band: float
    settling_time: float
    settling_band_sensitivity: BandTimes
    overshoot_percent: float
    #: None when the run applied no faults or ended before their onset.
    fault: FaultResponse | None
    max_abs_u: float
    max_abs_u_after_transient: float | None
    chatter_index: ChatterIndex
    leader_motion: LeaderMotion
    effort: float
    final_error: float
    tail_window: Span
    tail_max_error: float

    @property
    def fault_window(self) -> Span | None:
        return None if self.fault is None else self.fault.window

    @property
    def recovery_time(self) -> float:
        """Time from the onset to the last exit from the band; 0 without faults."""
        return 0.0 if self.fault is None else self.fault.recovery_time

    @property
    def peak_excursion(self) -> float | None:
        """Largest error on the fault window; 0 without faults."""
        return 0.0 if self.fault is None else self.fault.peak_excursion

    def as_dict(self) -> dict:
        """The JSON-ready dict of ``metrics.json`` (its keys, order and values)."""
        f = self.fault
        rec = None if f is None else f.recovery_band_sensitivity.as_dict()
        return {
            "rmse": self.rmse,
            "rmse_windows": self.rmse_windows.as_dict(),
            "rmse_after_transient": self.rmse_after_transient,
            "itae": self.itae,
            "windows": self.windows.as_dict(),
            "transient": self.transient,
            "band": self.band,
            "settling_time": self.settling_time,
            "settling_band_sensitivity": self.settling_band_sensitivity.as_dict(),
            "overshoot_percent": self.overshoot_percent,
            "fault_window": _json(self.fault_window),
            "recovery_time": self.recovery_time,
            "peak_excursion": self.peak_excursion,
            "recovery_band_sensitivity": rec,
            "max_abs_u": self.max_abs_u,
            "max_abs_u_after_transient": self.max_abs_u_after_transient,
            "chatter_index": self.chatter_index.as_dict(),
            "leader_motion": self.leader_motion.as_dict(),
            "effort": self.effort,
            "final_error": self.final_error,
            "tail_window": _json(self.tail_window),
            "tail_max_error": self.tail_max_error,
        }


@dataclass(frozen=True)
class RunMetrics(ContainmentMetrics):
    """The metrics of a completed run (:func:`fodesign.metrics.trajectory_metrics`): the
    containment metrics, the sampling, the disturbance rejection and the observers."""

    #: The record keeps every ``save_every``-th solver step (full-grid metrics only at 1).
    save_every: int = 1
    #: Back in band for good after the onset (record cut at the clearance) / after the
    #: clearance; None without faults (or when the record ends before the clearance).
    rejection_onset: float | None = None
    rejection_clearance: float | None = None
    #: None for a controller without observers (a baseline).
    observer: ObserverMetrics | None = None

    @classmethod
    def extend(cls, base: ContainmentMetrics, **more) -> RunMetrics:
        """``base`` with the run's own fields."""
        return cls(**{f.name: getattr(base, f.name) for f in fields(ContainmentMetrics)}, **more)

    @property
    def control_effort(self) -> float:
        """The report's name for :attr:`effort` (the dict carries both keys)."""
        return self.effort

    def as_dict(self) -> dict:
        """The JSON-ready dict of ``metrics.json`` and of the campaign rows."""
        out = super().as_dict()
        out.update(control_effort=self.effort, save_every=self.save_every,
                   rejection_onset=self.rejection_onset,
                   rejection_clearance=self.rejection_clearance)  # fmt: skip
        obs = self.observer
        out.update(dict.fromkeys(OBSERVER_KEYS) if obs is None else obs.as_dict())
        return out
