"""Formatting of values for the renderers (shared by HTML and Markdown)."""

from __future__ import annotations

import math

from fodesign.document.model import VERDICT_CLASS

__all__ = ["VERDICT_CLASS"]  # the verdict order, re-exported for the sections


def num(x, digits: int = 3) -> str:
    """A number (or the strings "inf"/"nan", None, lists) as short text."""
    if x is None:
        return "—"
    if isinstance(x, bool):
        return "yes" if x else "no"
    if isinstance(x, str):
        return {"inf": "∞", "-inf": "−∞", "nan": "nan"}.get(x, x)
    if isinstance(x, list | tuple):
        return "[" + ", ".join(num(v, digits) for v in x) + "]"
    v = float(x)
    if math.isnan(v):
        return "nan"
    if math.isinf(v):
        return "∞" if v > 0 else "−∞"
    if v == 0:
        return "0"
    if abs(v) >= 1e5 or abs(v) < 1e-3:
        return f"{v:.{digits - 1}e}"
    return f"{v:.{digits}g}"


def with_unit(x, unit: str) -> str:
    if unit == "s" and isinstance(x, int | float) and 0 < x < 1e-3:
        return seconds(x)
    s = num(x)
    if unit and unit not in ("1", "") and s not in ("—",) and not isinstance(x, str):
        return f"{s} {unit}"
    return s


def seconds(x: float) -> str:
    """Seconds with a readable unit (us, ms, s)."""
    if x is None:
        return "—"
    x = float(x)
    if x < 1e-3:
        return f"{x * 1e6:.3g} µs"
    if x < 1:
        return f"{x * 1e3:.3g} ms"
    return f"{x:.3g} s"


def verdict_counts(verdicts) -> dict[str, int]:
    """How many of each verdict (every verdict listed, in :data:`VERDICT_CLASS` order)."""
    out = {v: 0 for v in VERDICT_CLASS}
    for v in verdicts:
        if v in out:
            out[v] += 1
    return out


def paper_value(x, unit: str) -> str:
    """A value as the paper prints it (``:g``, so 122.4 stays 122.4)."""
    if isinstance(x, str):
        return x
    return f"{float(x):g}" + (f" {unit}" if unit and unit != "1" else "")
