"""The distributions a campaign's ``vary`` entries draw from: one registry, each kind with its
``validate``, ``center`` and ``sample``.

``vary: {path: {uniform: [a, b]}}`` names a kind of :data:`DISTRIBUTIONS`; a new kind is one
registration (``DISTRIBUTIONS.register("lognormal", DistributionKind(...))``) that campaign
validation (:mod:`fodesign.sweep.spec`), the centre scenario and the draws
(:mod:`fodesign.sweep.draw`) read; an unknown kind is refused when the campaign is loaded.
"""

from __future__ import annotations

import copy
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from fodesign.errors import ScenarioError, echo
from fodesign.registry import Registry

__all__ = ["DISTRIBUTIONS", "DistributionKind"]


@dataclass(frozen=True)
class DistributionKind:
    """How one kind of ``vary`` entry is checked, centred and drawn.

    ``validate(args, field, size)`` returns the checked arguments (a tuple; ``size`` is the
    length of a vector leaf, None for a scalar) or raises a ScenarioError naming ``field``;
    ``center(args, size, option)`` is the value of the campaign's centre scenario;
    ``sample(args, size, rng)`` one draw. With ``options`` every argument is a value of its
    own (a choice): the centre checks each of them in turn (``option``).
    """

    validate: Callable[[object, str, int | None], tuple]
    center: Callable[[tuple, int | None, int], object]
    sample: Callable[[tuple, int | None, np.random.Generator], object]
    options: bool = False


#: The campaign's distribution kinds; a second registration of a name raises.
DISTRIBUTIONS: Registry[DistributionKind] = Registry("distribution", "vary")


def _num(x: object, field: str) -> float:
    if isinstance(x, bool) or not isinstance(x, int | float) or not math.isfinite(x):
        raise ScenarioError(field, f"expected a finite number, got {echo(x)}")
    return float(x)


def _bounds(raw: object, field: str, size: int | None) -> tuple | float:
    """A number, or ``size`` numbers for a vector leaf (one number is repeated)."""
    if isinstance(raw, Sequence) and not isinstance(raw, str):
        if size is None or len(raw) != size:
            want = "a number" if size is None else f"a number or {size} numbers"
            raise ScenarioError(field, f"expected {want}, got {echo(raw)}")
        return tuple(float(_num(x, f"{field}[{k}]")) for k, x in enumerate(raw))
    return (_num(raw, field),) * (size or 1) if size else _num(raw, field)


def _pair(args: object, field: str, size: int | None) -> tuple:
    if not isinstance(args, Sequence) or isinstance(args, str) or len(args) != 2:
        raise ScenarioError(field, f"expected a list of two entries, got {echo(args)}")
    return _bounds(args[0], f"{field}[0]", size), _bounds(args[1], f"{field}[1]", size)


def _pairs(args: tuple, size: int | None):
    a, b = args
    return zip(a, b, strict=True) if size else [(a, b)]


def _validate_uniform(args: object, field: str, size: int | None) -> tuple:
    out = _pair(args, field, size)
    for lo, hi in _pairs(out, size):
        if lo > hi:
            raise ScenarioError(field, f"expected a <= b, got a = {lo:g}, b = {hi:g}")
    return out


def _validate_normal(args: object, field: str, size: int | None) -> tuple:
    out = _pair(args, field, size)
    for _, sd in _pairs(out, size):
        if sd < 0:
            raise ScenarioError(field, f"expected a standard deviation >= 0, got {sd:g}")
    return out


def _validate_choice(args: object, field: str, size: int | None) -> tuple:
    if not isinstance(args, Sequence) or isinstance(args, str) or not args:
        raise ScenarioError(field, f"expected a non-empty list of values, got {echo(args)}")
    return tuple(args)


def _draw(fn: Callable, args: tuple, size: int | None) -> object:
    a, b = (np.asarray(x, dtype=float) for x in args)
    x = fn(a, b, size) if size else fn(float(a), float(b))
    return [float(v) for v in x] if size else float(x)


DISTRIBUTIONS.register(
    "uniform",
    DistributionKind(
        validate=_validate_uniform,
        center=lambda args, size, option: (
            [(x + y) / 2 for x, y in zip(*args, strict=True)] if size else (args[0] + args[1]) / 2
        ),
        sample=lambda args, size, rng: _draw(rng.uniform, args, size),
    ),
    doc="uniform: [a, b], a <= b (per component for a vector leaf)",
)
DISTRIBUTIONS.register(
    "normal",
    DistributionKind(
        validate=_validate_normal,
        center=lambda args, size, option: list(args[0]) if size else args[0],
        sample=lambda args, size, rng: _draw(rng.normal, args, size),
    ),
    doc="normal: [mean, standard deviation >= 0]",
)
DISTRIBUTIONS.register(
    "choice",
    DistributionKind(
        validate=_validate_choice,
        center=lambda args, size, option: args[option],
        sample=lambda args, size, rng: copy.deepcopy(args[int(rng.integers(len(args)))]),
        options=True,
    ),
    doc="choice: [value, ...], one drawn with equal probability",
)
