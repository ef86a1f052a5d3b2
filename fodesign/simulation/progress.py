"""Progress of a long run on a terminal or a log: :func:`text_progress` (drawn by the one
printer, :class:`fodesign.progress.ProgressPrinter`)."""

from __future__ import annotations

import sys
import time
from typing import TextIO

from fodesign.progress import ProgressPrinter

__all__ = ["TextProgress", "text_progress"]


class TextProgress:
    """``progress(fraction)`` callback (see :func:`text_progress`); ``note(text)`` prints a line.

    On a terminal it redraws one bar line (``\\r`` frames); on anything else (a file, a pipe, a
    CI log) it prints plain lines ``simulate: 40% (t = 20 s)``, at most one per 10 %.
    """

    def __init__(self, stream: TextIO, *, delay: float, width: int, t_end: float | None,
                 label: str) -> None:  # fmt: skip
        self.stream = stream
        self.delay = float(delay)
        self.t_end = t_end
        self.label = label
        self._printer = ProgressPrinter(stream, label=label, width=width)
        self.tty = self._printer.tty
        self._start = time.perf_counter()
        self._drawn = False

    def note(self, text: str) -> None:
        """One line of information (e.g. the resource estimate before a long run)."""
        self._printer.note(text, after_bar=self._drawn)

    def __call__(self, frac: float) -> None:
        el = time.perf_counter() - self._start
        if el < self.delay and not self._drawn:
            return
        frac = min(max(float(frac), 0.0), 1.0)
        eta = el * (1.0 - frac) / frac if frac > 0 else float("nan")
        at = f" (t = {frac * self.t_end:.4g} s)" if self.t_end is not None else ""
        text = (f"{self._printer.bar(frac)} {100 * frac:5.1f}%  {el:6.1f} s elapsed, "
                f"~{eta:5.1f} s left")  # fmt: skip
        self._drawn |= self._printer.show(frac, text, f"{100 * frac:.0f}%{at}")


def text_progress(
    stream: TextIO | None = None,
    *,
    delay: float = 2.0,
    width: int = 30,
    t_end: float | None = None,
    label: str = "simulate",
) -> TextProgress:
    """A ``progress(fraction)`` callback for :func:`fodesign.simulation.simulate` on ``stream``.

    Parameters
    ----------
    stream : text stream, optional
        Default ``sys.stderr``. A terminal gets a one-line bar redrawn in place; any other
        stream plain lines ``"<label>: 40% (t = 20 s)"``, at most one per 10 %.
    delay : float
        Nothing is shown during the first ``delay`` seconds, so short runs stay quiet.
    width : int
        Bar width in characters (terminal only).
    t_end : float, optional
        The run's final time, to print the simulated time beside the fraction.
    label : str
        Prefix of the plain lines and of :meth:`TextProgress.note`.
    """
    return TextProgress(sys.stderr if stream is None else stream, delay=delay, width=width,
                        t_end=t_end, label=label)  # fmt: skip
