"""The functions allowed in scenario expressions: one table that every consumer reads.

A scenario's dynamics, nonlinearities g_i1, g_i2, g_i3, uncertainties Δ_i and delays of (4)-(5)
are written as text using the names below. Each entry gives the name a user types, its arity
and its implementations, so that adding a function is one entry here:

- ``sympy``: the constructor the expression parser (:mod:`fodesign.scenario.expr`) calls;
- ``head``: the sympy node class that constructor produces (``None`` when it produces a
  power, as ``sqrt``), by which translators recognise the node;
- ``casadi``: the name of the CasADi function (the simulator's right-hand side and the
  generated C code), folded left to right for the n-ary ``min``/``max``;
- ``interval``: the name of the outward-rounded interval function of :mod:`lmi.interval`
  (python-flint ``arb`` endpoints), for the rigorous bounds of Assumption 2 and of the delays;
- ``real``: a float implementation (the :mod:`math` module) that folds constant
  sub-expressions at load time, raising ``ValueError``/``OverflowError`` where undefined.

Implementations that live in heavy packages are named, not imported: this module imports only
sympy, so ``from lmi.functions import FUNCTIONS`` loads neither casadi nor cvxpy nor flint.
Like the rest of :mod:`lmi` it imports nothing from ``fodesign``.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from functools import reduce
from types import MappingProxyType

import sympy

__all__ = ["CONSTANTS", "FUNCTIONS", "ExpressionFunction", "by_head"]


@dataclass(frozen=True)
class ExpressionFunction:
    """One function of the expression language (module docstring).

    Attributes
    ----------
    name : str
        What a scenario file writes (``"abs"``).
    min_args, max_args : int, int or None
        Arity; ``max_args`` ``None`` means any number from ``min_args`` on.
    sympy : callable
        Builds the sympy expression from sympy arguments.
    head : type or None
        Class of the node ``sympy`` produces; ``None`` when it is a :class:`sympy.Pow`.
    casadi : str
        Attribute of the ``casadi`` module that implements it (binary for n-ary functions).
    interval : str
        Name of the function in :mod:`lmi.interval` (one interval per argument; binary for
        n-ary functions).
    real : callable
        Float implementation (for folding constants); raises where undefined.
    doc : str
        One line for ``docs/scenario-format.md``.
    """

    name: str
    min_args: int
    max_args: int | None
    sympy: Callable[..., sympy.Expr]
    head: type | None
    casadi: str
    interval: str
    real: Callable[..., float]
    doc: str

    def accepts(self, count: int) -> bool:
        """Whether ``count`` arguments are allowed."""
        return count >= self.min_args and (self.max_args is None or count <= self.max_args)

    @property
    def arity(self) -> str:
        """``"1"``, ``"2"`` or ``"2 or more"`` (for messages and docs)."""
        if self.max_args == self.min_args:
            return str(self.min_args)
        if self.max_args is None:
            return f"{self.min_args} or more"
        return f"{self.min_args} to {self.max_args}"

    def to_casadi(self, *args):
        """Apply the CasADi implementation (imported here, on first use)."""
        import casadi

        fn = getattr(casadi, self.casadi)
        return reduce(fn, args) if len(args) > 1 else fn(args[0])

    def interval_function(self) -> Callable:
        """The :mod:`lmi.interval_arith` function of one interval per argument (n-ary: binary).

        Imported here, on first use (it needs python-flint); :mod:`lmi.interval` imports this
        module, not the other way round."""
        from lmi import interval_arith

        return getattr(interval_arith, self.interval)


def _sign(x: float) -> float:
    return float((x > 0) - (x < 0))


def _entry(name, lo, hi, sym, head, ca, iv, real, doc) -> ExpressionFunction:
    return ExpressionFunction(name, lo, hi, sym, head, ca, iv, real, doc)


_TABLE = (
    _entry("sin", 1, 1, sympy.sin, sympy.sin, "sin", "iv_sin", math.sin, "sine"),
    _entry("cos", 1, 1, sympy.cos, sympy.cos, "cos", "iv_cos", math.cos, "cosine"),
    _entry("tan", 1, 1, sympy.tan, sympy.tan, "tan", "iv_tan", math.tan, "tangent"),
    _entry("exp", 1, 1, sympy.exp, sympy.exp, "exp", "iv_exp", math.exp, "exponential"),
    _entry("log", 1, 1, sympy.log, sympy.log, "log", "iv_log", math.log,
           "natural logarithm (argument > 0)"),
    _entry("sqrt", 1, 1, sympy.sqrt, None, "sqrt", "iv_sqrt", math.sqrt,
           "square root (argument >= 0)"),
    _entry("tanh", 1, 1, sympy.tanh, sympy.tanh, "tanh", "iv_tanh", math.tanh,
           "hyperbolic tangent"),
    _entry("abs", 1, 1, sympy.Abs, sympy.Abs, "fabs", "iv_abs", abs, "absolute value"),
    _entry("sign", 1, 1, sympy.sign, sympy.sign, "sign", "iv_sign", _sign,
           "sign (-1, 0 or 1)"),
    _entry("min", 2, None, sympy.Min, sympy.Min, "fmin", "iv_min", min,
           "smallest of two or more arguments"),
    _entry("max", 2, None, sympy.Max, sympy.Max, "fmax", "iv_max", max,
           "largest of two or more arguments"),
)  # fmt: skip

#: Name a scenario writes -> its entry, in documentation order.
FUNCTIONS: Mapping[str, ExpressionFunction] = MappingProxyType({f.name: f for f in _TABLE})

#: Named constants of the expression language.
CONSTANTS: Mapping[str, sympy.Expr] = MappingProxyType({"pi": sympy.pi, "e": sympy.E})

_BY_HEAD = {f.head: f for f in _TABLE if f.head is not None}


def by_head(node: sympy.Basic) -> ExpressionFunction | None:
    """The entry whose sympy node class is ``type(node)`` (``None`` if not a table function)."""
    return _BY_HEAD.get(type(node))
