"""The one progress printer: a bar redrawn in place on a terminal, plain lines elsewhere.

Used by the simulator's :class:`fodesign.simulation.TextProgress` (fraction of the horizon) and
the campaign engine (cases done); each says what its line holds, this module how it is drawn.
"""

from __future__ import annotations

import math
import sys
from typing import TextIO

__all__ = ["ProgressPrinter"]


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
