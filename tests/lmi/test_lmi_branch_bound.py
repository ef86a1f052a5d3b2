"""lmi.branch_bound.maximise on functions with a known supremum, and where lmi names live."""

from __future__ import annotations

import importlib
import math

import numpy as np
import pytest
import sympy

import lmi
from lmi import branch_bound, fo_feedback, fo_lmi, interval, interval_arith
from lmi.functions import FUNCTIONS
from lmi.interval import DomainIssue, Interval, compile_intervals, compile_numpy, maximise

x, y = sympy.symbols("x y", real=True)


def _problem(expr, syms):
    """upper_fn / point_fn of an expression from the interval and numpy compilers."""
    prog = compile_intervals([expr], syms)
    num = compile_numpy([expr], syms)

    def upper(box):
        try:
            return prog(box)[0].hi, None
        except DomainIssue as issue:
            return math.inf, issue.reason

    return upper, lambda pts: num(pts)[:, 0]


@pytest.mark.parametrize("c", [(0.3, -0.7), (-0.95, 0.2), (0.0, 0.999)])
def test_sup_of_a_concave_quadratic_is_enclosed_and_attained(c):
    # sup of 2 - (x - a)^2 - (y - b)^2 over [-1, 1]^2 is 2, at (a, b)
    upper, point = _problem(2 - (x - c[0]) ** 2 - (y - c[1]) ** 2, [x, y])
    res = maximise(upper, point, [(-1, 1), (-1, 1)], rtol=1e-6, atol=1e-9, max_boxes=20000)
    assert res.converged and res.reason is None
    assert res.lower <= 2.0 <= res.upper
    assert res.upper - res.lower <= max(1e-9, 1e-6 * abs(res.lower))
    assert np.hypot(res.argmax[0] - c[0], res.argmax[1] - c[1]) < 1e-2
    assert res.boxes <= 20000


def test_budget_stops_the_search_with_a_rigorous_upper_bound():
    upper, point = _problem(sympy.sin(5 * x) * sympy.exp(-(x**2)), [x])
    grid = np.linspace(-2, 2, 200001)
    true_sup = float(np.max(np.sin(5 * grid) * np.exp(-(grid**2))))
    few = maximise(upper, point, [(-2, 2)], rtol=1e-12, atol=0.0, max_boxes=5)
    many = maximise(upper, point, [(-2, 2)], rtol=1e-12, atol=0.0, max_boxes=3000)
    assert not few.converged and few.boxes == 5
    assert few.upper >= true_sup >= few.lower
    assert many.upper >= true_sup - 1e-12 and many.upper <= few.upper
    assert many.lower >= few.lower and many.upper - many.lower < few.upper - few.lower


def test_unbounded_function_reports_the_reason_of_the_narrowest_box():
    upper, point = _problem(1 / x, [x])  # unbounded near 0 from the right
    res = maximise(upper, point, [(0.0, 1.0)], rtol=1e-3, atol=0.0, max_boxes=10**6, min_width=1e-6)
    assert math.isinf(res.upper) and not res.converged
    assert "division by an interval containing 0" in res.reason
    assert res.lower > 1e5  # the centres approach 0: 1/x grows without bound


def test_given_points_seed_the_lower_bound():
    upper, point = _problem(-((x - 0.9) ** 2), [x])
    res = maximise(
        upper, point, [(-1, 1)], rtol=0.0, atol=0.0, max_boxes=1, points=np.array([[0.9]])
    )
    assert res.lower == 0.0 and res.argmax == (0.9,)


def test_interval_reexports_its_parts():
    for name in ("MaxResult", "maximise"):
        assert getattr(interval, name) is getattr(branch_bound, name)
    for name in interval_arith.__all__:
        assert getattr(interval, name) is getattr(interval_arith, name)
        assert name in interval.__all__
    for spec in FUNCTIONS.values():  # the table names its interval functions in lmi.interval
        assert spec.interval_function() is getattr(interval_arith, spec.interval)
    assert isinstance(interval.Interval(0.0, 1.0), interval_arith.Interval)


def test_state_feedback_lives_in_fo_feedback_only():
    """lmi exports it from lmi.fo_feedback; lmi.fo_lmi (which fo_feedback builds on) no longer
    re-exports it, so the two modules do not import each other (issue 22)."""
    for name in ("FoStateFeedback", "UncontrollableMode", "fo_state_feedback"):
        assert getattr(fo_feedback, name) is getattr(lmi, name)
        assert name not in fo_lmi.__all__ and not hasattr(fo_lmi, name)


def test_every_public_lmi_name_resolves_to_its_module():
    # lmi.fo_lmi (imported above) loads the submodule lmi.matignon, which must not shadow the
    # function lmi.matignon
    assert callable(lmi.matignon) and lmi.matignon.__module__ == "lmi.matignon"
    for name in lmi.__all__:
        module = importlib.import_module(f"lmi.{lmi._EXPORTS[name]}")
        assert getattr(lmi, name) is getattr(module, name)
    assert Interval is interval_arith.Interval
