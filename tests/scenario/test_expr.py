"""The expression whitelist: data, never code."""

import math

import pytest
import sympy as sp
from hypothesis import given
from hypothesis import strategies as st

from fodesign.errors import ExpressionError
from fodesign.scenario.expr import parse_expression, state_symbols, t, to_casadi

S = state_symbols("s", 3)
SYMS = {str(s): s for s in S} | {"t": t}


def parse(text, **kw):
    return parse_expression(text, field="f.x", symbols=SYMS, **kw)


@pytest.mark.parametrize(
    "text",
    [
        "__import__('os').system('true')",
        "s1.real",
        "(lambda: 1)()",
        "open('x')",
        "s1[0]",
        "[s1 for s1 in (1,)]",
        "'abc'",
        "s1 if s2 else s3",
        "s1 < s2",
        "sin(x=s1)",
        "eval('1')",
        "q1 + 1",
        "2**10**10",
        "True",
        "s1 @ s2",
        "1/0",
        "sin(*s1)",
        "min(s1)",
    ],
)
def test_disallowed_expressions_are_rejected_naming_the_field(text):
    with pytest.raises(ExpressionError) as info:
        parse(text)
    assert str(info.value).startswith("f.x: ")


def test_unknown_name_suggests_the_nearest():
    with pytest.raises(ExpressionError, match="did you mean 's1'"):
        parse("s11 + 1")
    with pytest.raises(ExpressionError, match="did you mean 'sin'"):
        parse("sinn(s1)")


def test_parameters_substituted_and_caret_is_power():
    e = parse("rho*s1^2", parameters={"rho": 28.0})
    assert sp.simplify(e - 28 * S[0] ** 2) == 0


@given(
    st.floats(-3, 3, allow_nan=False),
    st.floats(-3, 3, allow_nan=False),
    st.floats(0, 6, allow_nan=False),
)
def test_casadi_translation_agrees_with_sympy(a, b, tt):
    import casadi as ca

    text = (
        "sin(s1)*exp(-s2) + s3**3 - tanh(t) + abs(s1) + max(s1, s2) + sqrt(1 + s2**2) + cos(s1)**3"
    )
    e = parse(text)
    x = ca.SX.sym("x", 4)
    f = ca.Function("f", [x], [to_casadi(e, {S[0]: x[0], S[1]: x[1], S[2]: x[2], t: x[3]})])
    vals = {S[0]: a, S[1]: b, S[2]: a * b, t: tt}
    ref = float(e.subs(vals))
    got = float(f([a, b, a * b, tt]))
    assert math.isclose(got, ref, rel_tol=1e-12, abs_tol=1e-12)
