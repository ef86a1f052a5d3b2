"""The compiled loop's per-call set-up once per formulation (issue 20): the wrapped Functions
and the cache key of an f seen before are reused, with the call's own parameters."""

from __future__ import annotations

import casadi as ca
import numpy as np

from fodesign.fde import compiled_build


class _F:
    """An f carrying a CasADi Function with a parameter input, like the simulator's."""

    def __init__(self, fn, params):
        self.casadi_function = fn
        self.casadi_params = np.asarray(params, dtype=float)


def _fn() -> ca.Function:
    t, y, yd, z, p = ca.MX.sym("t"), ca.MX.sym("y", 2), ca.MX.sym("yd", 2), ca.MX.sym("z", 2), \
        ca.MX.sym("p", 2)  # fmt: skip
    return ca.Function("f", [t, y, yd, z, p], [-p * y + yd])


def test_the_same_function_with_other_numbers_reuses_the_wrapping_and_the_key(monkeypatch):
    fn = _fn()
    a = compiled_build.rhs_functions(_F(fn, [1.0, 2.0]), None, 2, delayed=True)
    b = compiled_build.rhs_functions(_F(fn, [3.0, 4.0]), None, 2, delayed=True)
    assert b.f is a.f and list(b.params) == [3.0, 4.0] and list(a.params) == [1.0, 2.0]
    calls = []
    real = compiled_build._compute_key
    monkeypatch.setattr(compiled_build, "_compute_key", lambda *x: calls.append(1) or real(*x))
    cmd = ["cc"]
    assert compiled_build._key(a, cmd) == compiled_build._key(b, cmd)
    n = len(calls)
    assert n <= 1  # computed at most once for the two calls
    # another Function (another formulation) is wrapped anew and keyed anew
    c = compiled_build.rhs_functions(_F(_fn(), [1.0, 2.0]), None, 2, delayed=True)
    assert c.f is not a.f
    compiled_build._key(c, cmd)
    assert len(calls) == n + 1


def test_a_parameter_vector_of_the_wrong_size_is_still_refused():
    fn = _fn()
    compiled_build.rhs_functions(_F(fn, [1.0, 2.0]), None, 2, delayed=True)
    reason = compiled_build.rhs_functions(_F(fn, [1.0, 2.0, 3.0]), None, 2, delayed=True)
    assert isinstance(reason, str) and "casadi_params" in reason
