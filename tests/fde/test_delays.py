"""Discrete and distributed delays against manufactured solutions."""

from __future__ import annotations

import numpy as np
import pytest
from numpy.polynomial import Polynomial as P

from fodesign.fde import solve
from fodesign.fde.delays import interp_scalar, interp_vector

from .fde_support import caputo_poly, fitted_order

ALPHA = np.array([0.6, 0.8])
# exact y on t ≥ 0 (y = y(0) before): smooth, y(0) = y0
POLYS = [P([1.0, 0.0, 1.0]), P([0.5, 0.0, -0.4, 0.6])]  # no t¹ term: f stays C¹-ish at 0
Y0 = np.array([p(0.0) for p in POLYS])


def y_exact(t):
    t = np.asarray(t, dtype=float)
    return np.array([np.where(t > 0, p(np.maximum(t, 0)), p(0.0)) for p in POLYS])


def g_fun(y):
    return np.array([y[0] * y[1], y[1] ** 2])


# g(y_exact(r)) as polynomials, and their antiderivatives, for exact window integrals
G_POLYS = [POLYS[0] * POLYS[1], POLYS[1] ** 2]
G_INT = [q.integ() for q in G_POLYS]


def window_exact(t, tau):
    a = t - tau
    out = []
    for q, Q in zip(G_POLYS, G_INT, strict=True):
        # constant history g(y0) on r < 0, the polynomial on r ≥ 0
        neg = q(0.0) * (min(t, 0.0) - min(a, 0.0))
        out.append(neg + Q(max(t, 0.0)) - Q(max(a, 0.0)))
    return np.array(out)


def d_scalar(t):
    # passes through 0 at t = 0.5, so it is below h for every h on a neighbourhood
    return 0.5 * (t - 0.5) ** 2


def d_vector(t):
    return np.array([0.5 * (t - 0.5) ** 2, 0.25 + 0.2 * np.sin(4 * t)])


def tau_vector(t):
    return np.array([0.3 + 0.2 * np.sin(3 * t), 0.15 + 0.1 * np.cos(2 * t)])


def make_problem(delay, window):
    def f(t, y, yd, z):
        ye = y_exact(t)
        dd = np.broadcast_to(delay(t), (2,))
        yde = np.array([y_exact(t - dd[j])[j] for j in range(2)])
        tt = np.broadcast_to(window(t), (2,))
        ze = np.array([window_exact(t, tt[j])[j] for j in range(2)])
        forcing = np.array([caputo_poly(p.coef, a, t) for p, a in zip(POLYS, ALPHA, strict=True)])
        rhs = np.array([-y[0] + 0.8 * yd[1] + z[0], -0.5 * y[1] * yd[0] + 0.7 * z[1]])
        rhs_e = np.array([-ye[0] + 0.8 * yde[1] + ze[0], -0.5 * ye[1] * yde[0] + 0.7 * ze[1]])
        return rhs + (forcing - rhs_e)

    return f


@pytest.mark.parametrize("method", ["pece", "trapezoid"])
@pytest.mark.parametrize("shape", ["scalar", "vector"])
def test_delay_and_window_convergence(method, shape):
    delay = d_scalar if shape == "scalar" else d_vector
    window = (lambda t: 0.3 + 0.2 * np.sin(3 * t)) if shape == "scalar" else tau_vector
    f = make_problem(delay, window)
    hs = [1 / 50, 1 / 100, 1 / 200, 1 / 400]
    errs = []
    for h in hs:
        s = solve(f, Y0, ALPHA, 1.0, h, delay=delay, window=window, g=g_fun, method=method)
        errs.append(np.abs(s.y - y_exact(s.t).T).max())
    # the exact solution is smooth in t: rate 1 + min α (pece), trapezoid at least that
    assert fitted_order(hs, errs) >= 1 + ALPHA.min() - 0.15, errs
    assert errs[-1] < 1e-4


def test_interpolation_exact_for_cubics_including_current_node():
    h, m = 0.1, 7
    t = h * np.arange(m + 1)
    A = np.column_stack([1 + 2 * t - t**2 + 0.5 * t**3, -(t**3)])
    for s in [0.0, 0.05, 0.33, 0.65, 0.69, 0.7]:  # 0.65..0.7 lies in the last step
        exact = np.array([1 + 2 * s - s**2 + 0.5 * s**3, -(s**3)])
        assert np.allclose(interp_scalar(A, s / h, m), exact, atol=1e-13)
        v = interp_vector(A, np.full(2, s / h), m, np.arange(2))
        assert np.allclose(v, exact, atol=1e-13)


def test_delay_below_step_uses_the_current_estimate():
    # D^α y = y(t − d) with d ≡ 0 is D^α y = y: must match the delay-free solution
    # (the stencil's right node is the current step's estimate)
    h = 1e-2
    a = solve(lambda t, y, yd, z: yd, [1.0], 0.7, 1.0, h, delay=lambda t: 0.0)
    b = solve(lambda t, y: y, [1.0], 0.7, 1.0, h)
    assert np.abs(a.y - b.y).max() < 1e-13
    # delays that are small fractions of h: the solution moves linearly in d (smoothly)
    c1 = solve(lambda t, y, yd, z: yd, [1.0], 0.7, 1.0, h, delay=lambda t: 0.01 * h)
    c2 = solve(lambda t, y, yd, z: yd, [1.0], 0.7, 1.0, h, delay=lambda t: 0.02 * h)
    d1, d2 = np.abs(c1.y - b.y).max(), np.abs(c2.y - b.y).max()
    assert 0 < d1 < 1e-2 * h**0.5
    assert d2 / d1 == pytest.approx(2.0, rel=0.05)


def test_history_before_zero_is_y0():
    # with d ≥ t the delayed value is y0: D^α y = y(t − 2) on [0, 1] is D^α y = y0
    s = solve(lambda t, y, yd, z: yd, [2.0], 0.5, 1.0, 1e-2, delay=lambda t: 2.0)
    exact = 2.0 + 2.0 * s.t**0.5 / 0.886226925452758  # y0 (1 + t^α/Γ(1+α))
    assert np.abs(s.y[:, 0] - exact).max() < 1e-12


@pytest.mark.parametrize("method", ["pece", "trapezoid"])
def test_window_without_delay_passes_y_as_y_delayed(method):
    seen = []

    def f(t, y, yd, z):
        seen.append(np.array_equal(y, yd))
        return -y + 0.5 * z

    s = solve(f, [1.0], 0.7, 0.5, 1e-2, window=lambda t: 0.1, g=lambda y: y, method=method)
    assert s.blowup is None and all(seen)


def test_trapezoid_iterates_on_components_without_delay():
    # y_delayed[1] with d_1 ≡ 0 is y_1(t) itself: reading it must give the solution of the
    # problem that reads y_1 (an explicit predicted value would be O(h) off in f)
    def f(t, y, yd, z, *, via_yd):
        y1 = yd[1] if via_yd else y[1]
        return np.array([-y[0] + 0.5 * yd[0] * y1, -40.0 * y1 + np.sin(y[0]) + 0.3 * yd[0]])

    delay = lambda t: np.array([0.2 + 0.1 * np.sin(3.0 * t), 0.0])  # noqa: E731
    runs = [
        solve(
            lambda t, y, yd, z, v=v: f(t, y, yd, z, via_yd=v),
            [1.0, -0.5],
            [0.7, 0.9],
            2.0,
            1e-2,
            delay=delay,
            method="trapezoid",
        )
        for v in (True, False)
    ]
    assert all(s.blowup is None for s in runs)
    assert np.abs(runs[0].y - runs[1].y).max() <= 1e-11
    # d_0 ≥ 3h throughout: no stencil reads the current step, so nothing is solved twice
    assert runs[0].stats["delay_resolves"] == 0


def test_trapezoid_resolves_exactly_where_a_stencil_reads_the_current_step():
    h = 1e-2
    d0 = lambda t: 2.0 * (t - 0.5) ** 2  # noqa: E731  (below 3h on a neighbourhood of 0.5)
    delay = lambda t: np.array([d0(t), 0.0, 0.25])  # noqa: E731

    def f(t, y, yd, z):
        return np.array([-yd[0] + 0.2 * yd[2], -y[1] + yd[1] * yd[0], -0.5 * yd[2]])

    s = solve(f, [1.0, 0.5, -0.3], 0.8, 1.0, h, delay=delay, method="trapezoid")
    t = s.t[1:]
    d = np.array([d0(x) for x in t])
    reads = (d < 3 * h) & (t > d)  # the cubic stencil holds node m; t − d ≤ 0 reads y0 instead
    assert 0 < reads.sum() < len(t) / 2
    assert s.stats["delay_resolves"] == reads.sum()
    # a window, even τ < 3h, weighs y_m by O(h) only: no second solve
    w = solve(
        lambda t, y, yd, z: -y + z,
        [1.0],
        0.7,
        0.5,
        h,
        window=lambda t: h,
        g=lambda y: y,
        method="trapezoid",
    )
    assert w.stats["delay_resolves"] == 0


@pytest.mark.parametrize("method", ["pece", "trapezoid"])
def test_short_memory_buffer_keeps_only_the_delayed_components(method):
    """The ring buffer of a save_every > 1 run holds the delayed columns only, and gives the
    same steps as the full output doubling as the buffer (delays below 3h read node m)."""
    from fodesign.fde.delays import Aux

    lam = np.array([1.0, 0.5, 2.0, 1.5, 0.7])
    base = np.array([0.0, 0.05, 0.0, 0.0015, 0.0])  # components 1 and 3; 3 reads node m

    def delay(t):
        return base * (1.0 + 0.5 * np.sin(5.0 * t))

    def f(t, y, yd, z):
        return -lam * y + 0.3 * np.roll(yd, 1) + 0.2 * z

    def window(t):
        return np.array([0.0, 0.0, 0.02, 0.0, 0.001])

    def g(y):
        return np.array([0.0, 0.0, y[2] ** 2, 0.0, np.sin(y[4])])

    kw = dict(delay=delay, window=window, g=g, method=method, history="soe")
    full = solve(f, np.ones(5), 0.7, 0.6, 1e-3, **kw)
    part = solve(f, np.ones(5), 0.7, 0.6, 1e-3, save_every=9, **kw)
    assert np.array_equal(part.y[:-1], full.y[::9]) and np.array_equal(part.y[-1], full.y[-1])
    aux = Aux(Y=None, n_rows=601, y0=np.ones(5), h=1e-3, delay=delay, window=window, g=g,
              window_policy="error", stats={"g_evals": 0, "window_policy_applied": 0})  # fmt: skip
    assert aux.Y.shape[1] == 2 and aux.Y.shape[0] < 601
