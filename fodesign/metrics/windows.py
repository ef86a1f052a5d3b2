"""The settling bands and the named windows of a record (transient, fault schedule, tail)."""

from __future__ import annotations

#: Settling band on the containment error dist(s_i, Co{v_k}) (state units), the bands of the
#: sensitivity check, and the end of the named ``transient`` window (s).
BAND = 0.05
BANDS = (0.02, 0.05, 0.10)
TRANSIENT = 5.0
WINDOWS = ("transient", "pre_fault", "fault", "post_fault")
#: ``tail_max_error`` is the worst hull distance on this last fraction of the record.
TAIL = 0.2


def fault_window(scenario) -> tuple[float, float] | None:
    """Earliest onset and latest clearance over the followers' fault windows (None: no faults).

    The actuator faults of (4) (``u^F = beta^F u + u_s`` on each follower's window).
    """
    spans = [(w.start, w.end) for f in scenario.followers for w in f.faults]
    if not spans:
        return None
    return min(a for a, _ in spans), max(b for _, b in spans)


def named_windows(
    t_end: float, schedule: tuple[float, float] | None, *, transient: float = TRANSIENT
) -> dict[str, tuple[float, float] | None]:
    """The named windows of a record ``[0, t_end]`` from the scenario's fault schedule.

    ``transient`` = [0, min(transient, onset)], ``pre_fault`` = [transient end, onset],
    ``fault`` = [onset, clearance], ``post_fault`` = [clearance, t_end], each cut at ``t_end``;
    a window that is empty on the record is None. Without a schedule ``pre_fault`` runs to the
    end. The same windows are used with and without the faults applied, so the two runs are
    compared on the same spans.
    """
    onset, clear = (t_end, t_end) if schedule is None else schedule
    tr = min(transient, onset, t_end)
    spans = {"transient": (0.0, tr), "pre_fault": (tr, min(onset, t_end)),
             "fault": (min(onset, t_end), min(clear, t_end)), "post_fault": (min(clear, t_end),
                                                                            t_end)}  # fmt: skip
    return {k: (float(a), float(b)) if b > a else None for k, (a, b) in spans.items()}
