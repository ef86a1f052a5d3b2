"""The one progress printer: a bar redrawn in place on a terminal, plain lines elsewhere, and
the one counter of work done with its ETA.

:class:`ProgressPrinter` draws the simulator's :class:`fodesign.simulation.TextProgress`
(fraction of the horizon) and the campaign engine's bar (cases done); :class:`Eta` is the rate
so far behind the campaign bar's ETA and :class:`PlannedProgress`'s lines (the fair
comparison: simulations done of a planned upper bound, a line every 10 s through ``say``).
Each caller says what its line holds, this module how it is counted and drawn.
"""

from __future__ import annotations

import math
import sys
import time
from collections.abc import Callable
from typing import TextIO

__all__ = ["Eta", "PlannedProgress", "ProgressPrinter", "Throttle"]


class ProgressPrinter:
    """Draw progress on ``stream`` (default ``sys.stderr``, read when drawing).

    On a terminal every :meth:`show` redraws one line (``\\r`` frames, a newline when done); on
    anything else (a file, a pipe, a CI log) it prints ``"<label>: <plain>"`` lines, at most
    one per tenth of the work (none before the first tenth), so a log holds no frames.
    """

    def __init__(self, stream: TextIO | None = None, *, label: str, width: int = 30) -> None:
        self._stream = stream
        self.label = label
        self.width = int(width)
        self._decile = 0

    @property
    def stream(self) -> TextIO:
        return sys.stderr if self._stream is None else self._stream

    @property
    def tty(self) -> bool:
        isatty = getattr(self.stream, "isatty", None)
        return bool(isatty()) if callable(isatty) else False

    def bar(self, frac: float) -> str:
        """``[#####.....]`` for ``frac`` in [0, 1]."""
        fill = int(round(self.width * min(max(frac, 0.0), 1.0)))
        return f"[{'#' * fill}{'.' * (self.width - fill)}]"

    def show(self, frac: float, text: str, plain: str | None = None) -> bool:
        """``text`` on a terminal, else ``plain`` (default ``text``) once per new tenth;
        whether anything was written."""
        out = self.stream
        if self.tty:
            out.write("\r" + text + ("\n" if frac >= 1.0 else ""))
        else:
            decile = math.floor(10 * frac + 1e-9)
            if decile <= self._decile:  # a new tenth done (the start is no news)
                return False
            self._decile = decile
            out.write(f"{self.label}: {text if plain is None else plain}\n")
        out.flush()
        return True

    def note(self, text: str, *, after_bar: bool = False) -> None:
        """One line of information (``after_bar``: a bar line is open on a terminal)."""
        out = self.stream
        if after_bar and self.tty:
            out.write("\n")
        out.write(f"{self.label}: {text}\n")
        out.flush()


class Eta:
    """Work done of a planned total and the time left at the rate so far.

    ``clock`` (default :func:`time.perf_counter`) is read at construction and at each
    question, so a test can pass a fake one.
    """

    def __init__(self, total: int, *, clock: Callable[[], float] = time.perf_counter) -> None:
        self.total, self.done = int(total), 0
        self._clock = clock
        self.t0 = clock()

    def seconds_left(self) -> float | None:
        """``elapsed / done * (total - done)`` (None before the first unit is done)."""
        if self.done <= 0:
            return None
        return (self._clock() - self.t0) / self.done * max(self.total - self.done, 0)

    def bound(self) -> str:
        """``"ETA <= 1.5 min"``, ``"ETA <= 12 s"`` (the total is an upper bound), ``"ETA —"``."""
        left = self.seconds_left()
        if left is None:
            return "ETA —"
        return f"ETA <= {left / 60:.1f} min" if left >= 60 else f"ETA <= {left:.0f} s"

    def clock_text(self) -> str:
        """``"m:ss"`` left, ``"?"`` before the first unit is done."""
        left = self.seconds_left()
        return "?" if left is None else f"{int(left) // 60}:{int(left) % 60:02d}"


class Throttle:
    """True at most once per ``every`` seconds of ``clock`` (a forced call always)."""

    def __init__(self, every: float, *, clock: Callable[[], float] = time.perf_counter) -> None:
        self.every = float(every)
        self._clock = clock
        self._last = -math.inf

    def due(self, *, force: bool = False) -> bool:
        now = self._clock()
        if force or now - self._last >= self.every:
            self._last = now
            return True
        return False


class PlannedProgress:
    """Lines ``"<head>; <done>/<planned> <unit>, ETA <= ..."`` through ``say``: work done of a
    planned upper bound, at most one line per ``every`` seconds unless forced.

    ``done`` may be set (a stage that knows its own count); :meth:`cases` adapts a campaign's
    ``progress(done, total, counts)`` callback (:func:`fodesign.sweep.run_variants`), counting
    from what was done when it was made (``base``).
    """

    def __init__(self, planned: int, say: Callable[[str], object], *,
                 unit: str = "simulations", every: float = 10.0,
                 clock: Callable[[], float] = time.perf_counter) -> None:  # fmt: skip
        self.eta = Eta(max(int(planned), 1), clock=clock)
        self.throttle = Throttle(every, clock=clock)
        self.say, self.unit, self.base = say, unit, 0

    @property
    def planned(self) -> int:
        return self.eta.total

    @property
    def done(self) -> int:
        return self.eta.done

    @done.setter
    def done(self, n: int) -> None:
        self.eta.done = int(n)

    def add(self, n: int) -> None:
        self.done += int(n)

    def line(self, head: str, *, force: bool = False) -> None:
        """Say ``head`` with the count and the ETA, if the last line is ``every`` s old."""
        if self.throttle.due(force=force):
            self.say(f"{head}; {self.done}/{self.planned} {self.unit}, {self.eta.bound()}")

    def cases(self, head: str) -> Callable[[int, int, dict], None]:
        """A campaign progress callback (``done, total, counts``) feeding these lines."""
        self.base = self.done

        def report(done: int, total: int, counts: dict) -> None:
            self.done = self.base + int(done)
            self.line(f"{head}: {done}/{total} cases")

        return report
