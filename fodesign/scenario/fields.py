"""Field validators of scenario files, shared by the loader and the plant builders.

Each raises :class:`~fodesign.errors.ScenarioError` naming the field (``followers[2].A``) with
``expected X, got Y``; user values are quoted through :func:`fodesign.errors.echo`, so a huge
value (an alias bomb) never reaches a message in full. Numbers and names use the one rule set
of :mod:`fodesign.options`.
"""

from __future__ import annotations

import difflib
from collections.abc import Mapping, Sequence

import numpy as np

from fodesign import options
from fodesign.errors import ScenarioError, echo

__all__ = [
    "frozen_array", "keys", "matrix", "number", "order", "per_follower", "sequence",
]  # fmt: skip


def frozen_array(x, dtype=float) -> np.ndarray:
    """A read-only copy of ``x``."""
    a = np.array(x, dtype=dtype)
    a.flags.writeable = False
    return a


#: Largest magnitude of a matrix or vector entry (A, B, starts, the state box, memberships):
#: the check squares and multiplies them (P A, norms, the PBH test), so an entry of 1e308 made
#: every product inf and the verdicts nonsense (issue 25, class 16); the edge weights' bound
#: (:data:`fodesign.graph.WEIGHT_MAX`).
MAX_ENTRY = 1e12


def keys(
    obj: object,
    field: str,
    allowed: set[str] | frozenset[str],
    required: set[str] | frozenset[str] = frozenset(),
) -> dict:
    """``obj`` as a dict, after checking it is a mapping with only ``allowed`` keys and every
    ``required`` one; an unknown key is reported with the nearest allowed key."""
    if obj is None and field:
        raise ScenarioError(field, "expected a mapping, got nothing")
    if not isinstance(obj, Mapping):
        raise ScenarioError(field or "scenario", f"expected a mapping, got {type(obj).__name__}")
    for key in obj:
        if not isinstance(key, str) or key not in allowed:
            text = str(key) if isinstance(key, str | int | float) else ""
            near = difflib.get_close_matches(text, sorted(allowed), n=1) if len(text) < 64 else []
            hint = f"; did you mean {near[0]!r}?" if near else ""
            label = (
                (key if len(key) <= 40 else f"{key[:40]}...")
                if isinstance(key, str)
                else echo(key, 40)
            )
            where = f"{field}.{label}" if field else str(label)
            raise ScenarioError(
                where, f"unknown key {echo(key)}, expected one of {sorted(allowed)}{hint}"
            )
    for key in sorted(required):
        if key not in obj:
            raise ScenarioError(f"{field}.{key}" if field else key, "required key is missing")
    return dict(obj)


def number(
    x: object,
    field: str,
    *,
    lo: float | None = None,
    hi: float | None = None,
    lo_open: bool = False,
    hi_open: bool = False,
) -> float:
    """A finite real number in the given range (:func:`fodesign.options.number`)."""
    return options.number(x, field, lo=lo, hi=hi, lo_open=lo_open, hi_open=hi_open)


def order(x: object, field: str) -> float:
    """A fractional order alpha in (0, 1)."""
    return number(x, field, lo=0.0, hi=1.0, lo_open=True, hi_open=True)


def sequence(x: object, field: str, what: str) -> Sequence:
    """A YAML list (not a string)."""
    if not isinstance(x, Sequence) or isinstance(x, str):
        raise ScenarioError(field, f"expected a list of {what}, got {echo(x)}")
    return x


def matrix(x: object, field: str, shape: tuple[int, ...]) -> np.ndarray:
    """A read-only float array of exactly ``shape``, all finite."""
    if isinstance(x, Sequence) and not isinstance(x, str) and shape and len(x) != shape[0]:
        raise ScenarioError(field, f"expected shape {shape}, got {len(x)} rows")
    try:
        a = np.array(x, dtype=float)
    except (TypeError, ValueError, OverflowError):
        raise ScenarioError(field, f"expected a numeric array of shape {shape}") from None
    if a.shape != shape:
        raise ScenarioError(field, f"expected shape {shape}, got {a.shape}")
    if not np.all(np.isfinite(a)):
        raise ScenarioError(field, "expected finite numbers, got NaN or infinity")
    big = np.argwhere(np.abs(a) > MAX_ENTRY)
    if big.size:
        where = field + "".join(f"[{int(k)}]" for k in big[0])
        raise ScenarioError(where, f"expected a number of magnitude <= {MAX_ENTRY:g}, got "
                                   f"{a[tuple(big[0])]:g}")  # fmt: skip
    return frozen_array(a)


def per_follower(x: object, field: str, q: int, *, positive: bool = True) -> np.ndarray:
    """A scalar broadcast to all ``q`` followers, or one value per follower."""
    listed = isinstance(x, Sequence) and not isinstance(x, str)
    vals = x if listed else [x] * q
    if len(vals) != q:
        raise ScenarioError(field, f"expected a number or {q} numbers, got {len(vals)}")
    out = [  # a scalar is named as written, not as its first broadcast copy
        number(v, f"{field}[{k}]" if listed and len(vals) > 1 else field, lo=0.0, lo_open=positive)
        for k, v in enumerate(vals)
    ]
    return frozen_array(out)
