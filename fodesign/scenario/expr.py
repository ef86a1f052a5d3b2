"""Safe expressions: scenario strings parsed against a whitelist, never ``eval``.

A scenario's dynamics, nonlinearities, delays and fault signals are written as text
(``"0.5*sin(t)**2"``). The text is parsed by :mod:`ast` and each node is checked against a
whitelist of operators, functions and names before a sympy expression is built from it.
Attribute access, subscripts, lambdas, comprehensions, keyword arguments, strings and unknown
names are rejected with an :class:`~fodesign.errors.ExpressionError` naming the field.

Downstream code sees sympy expressions in the canonical symbols of this module only
(``t``, ``s1..sn``, ``v1..vn``); :func:`to_casadi` turns them into CasADi SX.
"""

from __future__ import annotations

import ast
import difflib
import math
from collections.abc import Mapping, Sequence

import sympy as sp

from fodesign.errors import ExpressionError

t = sp.Symbol("t", real=True)

#: Whitelisted functions: name in the scenario text -> sympy constructor.
FUNCTIONS: dict[str, object] = {
    "sin": sp.sin,
    "cos": sp.cos,
    "tan": sp.tan,
    "exp": sp.exp,
    "log": sp.log,
    "sqrt": sp.sqrt,
    "tanh": sp.tanh,
    "abs": sp.Abs,
    "sign": sp.sign,
    "min": sp.Min,
    "max": sp.Max,
}
_ARITY = {"min": (2, None), "max": (2, None)}
CONSTANTS = {"pi": sp.pi, "e": sp.E}

MAX_LENGTH = 2000
MAX_DEPTH = 60
MAX_CONST_EXPONENT = 64


def state_symbols(prefix: str, n: int) -> tuple[sp.Symbol, ...]:
    """Canonical component symbols ``prefix1 .. prefixn`` (1-based, as in the paper)."""
    return tuple(sp.Symbol(f"{prefix}{k + 1}", real=True) for k in range(n))


def parse_expression(
    text: str | int | float,
    *,
    field: str,
    symbols: Mapping[str, sp.Symbol],
    parameters: Mapping[str, float] | None = None,
) -> sp.Expr:
    """Parse one scalar expression against the whitelist.

    Parameters
    ----------
    text : str or number
        The expression, e.g. ``"28*v1 - v2 - v1*v3"``; ``^`` is read as a power.
    field : str
        Where it came from (``followers[0].delay``); named in every error.
    symbols : mapping
        Allowed variable names and the sympy symbols they stand for.
    parameters : mapping, optional
        Named numeric constants of the scenario, substituted by value.

    Returns
    -------
    sympy.Expr
        A real expression in the given symbols only.

    Raises
    ------
    ExpressionError
        For anything outside the whitelist, a syntax error, or a non-finite constant.
    """
    parameters = parameters or {}
    if isinstance(text, bool):
        raise ExpressionError(field, f"expected an expression or a number, got {text!r}")
    if isinstance(text, int | float):
        if not math.isfinite(float(text)):
            raise ExpressionError(field, f"expected a finite number, got {text!r}")
        return sp.Float(float(text)) if isinstance(text, float) else sp.Integer(text)
    if not isinstance(text, str):
        raise ExpressionError(field, f"expected an expression string, got {type(text).__name__}")
    if len(text) > MAX_LENGTH:
        raise ExpressionError(field, f"expression longer than {MAX_LENGTH} characters")
    source = text.replace("^", "**")
    try:
        tree = ast.parse(source.strip(), mode="eval")
    except SyntaxError as exc:
        raise ExpressionError(field, f"invalid expression {text!r} ({exc.msg})") from None
    builder = _Builder(field, symbols, parameters)
    expr = builder.build(tree.body, 0)
    free = {str(s) for s in expr.free_symbols} - {str(s) for s in symbols.values()}
    if free:  # pragma: no cover - the builder only creates whitelisted symbols
        raise ExpressionError(field, f"unknown names {sorted(free)}")
    return expr


class _Builder:
    def __init__(
        self, field: str, symbols: Mapping[str, sp.Symbol], parameters: Mapping[str, float]
    ) -> None:
        self.field = field
        self.symbols = symbols
        self.parameters = parameters

    def fail(self, what: str) -> ExpressionError:
        return ExpressionError(self.field, what)

    def build(self, node: ast.AST, depth: int) -> sp.Expr:
        if depth > MAX_DEPTH:
            raise self.fail(f"expression nested deeper than {MAX_DEPTH} levels")
        d = depth + 1
        if isinstance(node, ast.Constant):
            value = node.value
            if isinstance(value, bool) or not isinstance(value, int | float):
                raise self.fail(f"expected a number, got the literal {value!r}")
            if not math.isfinite(float(value)):
                raise self.fail(f"expected a finite number, got {value!r}")
            return sp.Integer(value) if isinstance(value, int) else sp.Float(value)
        if isinstance(node, ast.Name):
            return self.name(node.id)
        if isinstance(node, ast.UnaryOp) and isinstance(node.op, ast.USub | ast.UAdd):
            inner = self.build(node.operand, d)
            return -inner if isinstance(node.op, ast.USub) else inner
        if isinstance(node, ast.BinOp):
            left, right = self.build(node.left, d), self.build(node.right, d)
            op = node.op
            if isinstance(op, ast.Add):
                return left + right
            if isinstance(op, ast.Sub):
                return left - right
            if isinstance(op, ast.Mult):
                return left * right
            if isinstance(op, ast.Div):
                if right.is_number and right == 0:
                    raise self.fail("division by the constant 0")
                return left / right
            if isinstance(op, ast.Pow):
                return self.power(left, right)
            raise self.fail(f"operator {type(op).__name__} is not allowed (use + - * / **)")
        if isinstance(node, ast.Call):
            return self.call(node, d)
        kind = type(node).__name__
        hint = " (attribute access is not allowed)" if kind == "Attribute" else ""
        raise self.fail(f"{kind} is not allowed in an expression{hint}")

    def name(self, ident: str) -> sp.Expr:
        if ident in self.symbols:
            return self.symbols[ident]
        if ident in self.parameters:
            return sp.Float(float(self.parameters[ident]))
        if ident in CONSTANTS:
            return CONSTANTS[ident]
        known = [*self.symbols, *self.parameters, *CONSTANTS]
        near = difflib.get_close_matches(ident, known, n=1)
        hint = f"; did you mean {near[0]!r}?" if near else ""
        raise self.fail(f"unknown name {ident!r}, expected one of {sorted(known)}{hint}")

    def power(self, base: sp.Expr, exponent: sp.Expr) -> sp.Expr:
        if exponent.is_number:
            value = float(exponent)
            if abs(value) > MAX_CONST_EXPONENT:
                raise self.fail(
                    f"constant exponent {value:g} exceeds {MAX_CONST_EXPONENT} in magnitude"
                )
            if base.is_number:
                try:
                    result = float(base) ** value
                except (OverflowError, ZeroDivisionError):
                    raise self.fail("constant power overflows") from None
                if isinstance(result, complex) or not math.isfinite(result):
                    raise self.fail("constant power is not a finite real number")
        return sp.Pow(base, exponent)

    def call(self, node: ast.Call, depth: int) -> sp.Expr:
        if not isinstance(node.func, ast.Name):
            raise self.fail("only plain function calls such as sin(x) are allowed")
        fname = node.func.id
        if fname not in FUNCTIONS:
            near = difflib.get_close_matches(fname, FUNCTIONS, n=1)
            hint = f"; did you mean {near[0]!r}?" if near else ""
            raise self.fail(
                f"function {fname!r} is not allowed, expected one of {sorted(FUNCTIONS)}{hint}"
            )
        if node.keywords:
            raise self.fail(f"{fname}() takes no keyword arguments")
        if any(isinstance(a, ast.Starred) for a in node.args):
            raise self.fail(f"{fname}() takes no starred arguments")
        lo, hi = _ARITY.get(fname, (1, 1))
        n = len(node.args)
        if n < lo or (hi is not None and n > hi):
            want = f"{lo}" if lo == hi else f"at least {lo}"
            raise self.fail(f"{fname}() expects {want} argument(s), got {n}")
        args = [self.build(a, depth) for a in node.args]
        return FUNCTIONS[fname](*args)  # type: ignore[operator]


def parse_vector(
    items: object,
    *,
    field: str,
    n: int,
    symbols: Mapping[str, sp.Symbol],
    parameters: Mapping[str, float] | None = None,
) -> tuple[sp.Expr, ...]:
    """Parse a list of ``n`` expressions (one per state component)."""
    if not isinstance(items, Sequence) or isinstance(items, str):
        raise ExpressionError(field, f"expected a list of {n} expressions, got {items!r}")
    if len(items) != n:
        raise ExpressionError(field, f"expected {n} expressions, got {len(items)}")
    return tuple(
        parse_expression(x, field=f"{field}[{k}]", symbols=symbols, parameters=parameters)
        for k, x in enumerate(items)
    )


def to_casadi(expr: sp.Expr, mapping: Mapping[sp.Symbol, object]):
    """Translate a whitelisted sympy expression into CasADi SX/MX.

    ``mapping`` sends each free symbol to a CasADi scalar expression. Only the node types that
    :func:`parse_expression` can produce are handled, so no code is generated or evaluated.
    """
    import casadi as ca

    def go(e: sp.Expr):
        if e in mapping:
            return mapping[e]
        if e.is_Number or e in (sp.pi, sp.E):
            return float(e)
        if e.is_Symbol:
            raise KeyError(f"no CasADi value for symbol {e}")
        args = [go(a) for a in e.args]
        if e.is_Add:
            out = args[0]
            for a in args[1:]:
                out = out + a
            return out
        if e.is_Mul:
            out = args[0]
            for a in args[1:]:
                out = out * a
            return out
        if e.is_Pow:
            base, expo = args
            if e.exp.is_Integer:
                k = int(e.exp)
                if k == 2:
                    return base * base
                return ca.constpow(base, k) if k >= 0 else 1.0 / ca.constpow(base, -k)
            if e.exp == sp.Rational(1, 2):
                return ca.sqrt(base)
            return ca.power(base, expo)
        unary = {
            sp.sin: ca.sin,
            sp.cos: ca.cos,
            sp.tan: ca.tan,
            sp.exp: ca.exp,
            sp.log: ca.log,
            sp.tanh: ca.tanh,
            sp.Abs: ca.fabs,
            sp.sign: ca.sign,
        }
        if e.func in unary:
            return unary[e.func](args[0])
        if e.func in (sp.Min, sp.Max):
            op = ca.fmin if e.func is sp.Min else ca.fmax
            out = args[0]
            for a in args[1:]:
                out = op(out, a)
            return out
        raise TypeError(f"cannot translate {e.func} to CasADi")

    return go(sp.sympify(expr))
