"""Validation of numeric and named options, shared by the scenario loader, the API and the CLI.

Each check names the field and says what was expected (``step: expected a positive number,
got -1``), echoing user input through :func:`fodesign.errors.echo` so it is never unbounded.
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from numbers import Integral, Real

from fodesign.errors import ScenarioError, echo

#: Largest integer magnitude taken as a number (``float()`` of a longer one overflows or stops
#: meaning what was typed).
MAX_INT = 10**30


def _as_float(value: Real, field: str) -> float:
    if isinstance(value, Integral) and abs(int(value)) >= MAX_INT:
        raise ScenarioError(field, f"expected a number of magnitude < 1e30, got {echo(value)}")
    return float(value)


def shown(x: float) -> str:
    """``x`` for a message: ``%g`` when that is exact, else every digit it needs (``order:
    1.0000001`` was echoed as ``got 1`` beside ``expected < 1``)."""
    short = f"{x:g}"
    return short if float(short) == x else repr(x)


def number(
    value: object,
    field: str,
    *,
    lo: float | None = None,
    hi: float | None = None,
    lo_open: bool = False,
    hi_open: bool = False,
) -> float:
    """A finite real number in [lo, hi] (bounds open where asked); bool is not a number."""
    if isinstance(value, bool) or not isinstance(value, Real):
        raise ScenarioError(field, f"expected a number, got {echo(value)}")
    x = _as_float(value, field)
    if not math.isfinite(x):
        raise ScenarioError(field, f"expected a finite number, got {x!r}")
    if lo is not None and (x < lo or (lo_open and x == lo)):
        op = ">" if lo_open else ">="
        raise ScenarioError(field, f"expected a number {op} {lo:g}, got {shown(x)}")
    if hi is not None and (x > hi or (hi_open and x == hi)):
        op = "<" if hi_open else "<="
        raise ScenarioError(field, f"expected a number {op} {hi:g}, got {shown(x)}")
    return x


def positive(value: object, field: str, *, allow_inf: bool = False) -> float:
    """A number > 0, finite unless ``allow_inf`` (the one positive-number check: the scenario,
    the CLI, the API and the solver's arguments all use it)."""
    if isinstance(value, bool) or not isinstance(value, Real):
        raise ScenarioError(field, f"expected a positive number, got {echo(value)}")
    x = _as_float(value, field)
    if not (x > 0 and (math.isfinite(x) or (allow_inf and x == math.inf))):
        raise ScenarioError(field, f"expected a positive number, got {shown(x)}")
    return x


def nonnegative(value: object, field: str) -> float:
    """A finite number >= 0."""
    return number(value, field, lo=0.0)


def integer(value: object, field: str, *, lo: int | None = None, hi: int | None = None) -> int:
    """An integer in [lo, hi]; bool and float are refused (``3.0`` is a typo for a count)."""
    if isinstance(value, bool) or not isinstance(value, Integral):
        raise ScenarioError(field, f"expected an integer, got {echo(value)}")
    k = int(value)
    if lo is not None and k < lo:
        raise ScenarioError(field, f"expected an integer >= {lo}, got {k}")
    if hi is not None and k > hi:
        raise ScenarioError(field, f"expected an integer <= {hi}, got {echo(k)}")
    return k


def choice(value: object, field: str, choices: Iterable[str]) -> str:
    """One of ``choices`` (a registry's names)."""
    names = list(choices)
    if not isinstance(value, str) or value not in names:
        raise ScenarioError(field, f"expected one of {names}, got {echo(value)}")
    return value


def positive_options(*options: tuple[str, float | None]) -> None:
    """Check several optional positive numbers (``None`` = not given), e.g. CLI options."""
    for field, value in options:
        if value is not None:
            positive(value, field)


#: Longest agent, node or parameter name.
MAX_NAME = 64


def name(value: object, field: str) -> str:
    """An agent, node or parameter name: letters, digits and ``_``, at most :data:`MAX_NAME`
    characters (one rule for scenario files and edge lists alike)."""
    if (
        not isinstance(value, str)
        or not value
        or not value.replace("_", "").isalnum()
        or not value.isascii()
        or len(value) > MAX_NAME
    ):
        raise ScenarioError(
            field, f"expected a name of at most {MAX_NAME} letters, digits and _, got {echo(value)}"
        )
    return value


def soe_tol_value(value: object, field: str) -> float | str:
    """``soe_tol``: a number in [SOE_TOL_MIN, SOE_TOL_MAX], or a rule's name
    (:data:`fodesign.solver_names.SOE_TOL_RULES`, e.g. ``"auto"``)."""
    from fodesign.solver_names import SOE_TOL_MAX, SOE_TOL_MIN, SOE_TOL_RULES

    if isinstance(value, str):
        if value not in SOE_TOL_RULES:
            raise ScenarioError(field, f"expected a number or one of {list(SOE_TOL_RULES)}, "
                                f"got {echo(value)}")  # fmt: skip
        return value
    return number(value, field, lo=SOE_TOL_MIN, hi=SOE_TOL_MAX)
