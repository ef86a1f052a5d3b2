"""JSON numbers of the check documents: non-finite as ``"inf"``/``"-inf"``/``"nan"``.

Its own module so that :mod:`fodesign.check.result` (which serialises the switching part) and
:mod:`fodesign.check.switching` (which builds it) both use it without importing each other.
"""

from __future__ import annotations

import math


def num(x: float | None) -> float | str | None:
    """A JSON number; non-finite as ``"inf"``/``"-inf"``/``"nan"``."""
    if x is None:
        return None
    x = float(x)
    if math.isfinite(x):
        return x
    return "nan" if math.isnan(x) else ("inf" if x > 0 else "-inf")
