"""The compiled time loop (``engine="c"``) against the Python loop and against exact solutions.

Two independent paths must agree: the C driver (c/loop.c) re-implements the step, the delay
stencils' use, the running integral and the SOE recurrences; only the lag sums and the mode
fold add in another order than numpy's BLAS, so the two agree to a few units of rounding.
"""

from __future__ import annotations

import math

import casadi as ca
import numpy as np
import pytest

from fodesign.fde import BlowUp, DelayError, FdeInputError, solve
from fodesign.fde import compiled_build as cb

from .fde_support import fitted_order, ml_relaxation, needs_compiler
from .test_delays import ALPHA, G_INT, G_POLYS, POLYS, Y0, d_scalar, d_vector, tau_vector

pytestmark = [
    pytest.mark.filterwarnings("error"),
    needs_compiler,
]

_t, _y2 = ca.SX.sym("t"), ca.SX.sym("y", 2)
_yd, _z = ca.SX.sym("yd", 2), ca.SX.sym("z", 2)
F2 = ca.Function(
    "f2",
    [_t, _y2, _yd, _z],
    [ca.vertcat(-_y2[0] + 0.8 * _yd[1] + _z[0] + ca.sin(_t), -0.5 * _y2[1] * _yd[0] + 0.7 * _z[1])],
)
G2 = ca.Function("g2", [_y2], [ca.vertcat(_y2[0] * _y2[1], _y2[1] ** 2)])


def _relax(lam=1.0):
    t, y = ca.SX.sym("t"), ca.SX.sym("y")
    return ca.Function("relax", [t, y], [-lam * y])


def _tau_scalar(t):
    return 0.3 + 0.2 * np.sin(3 * t)


CASES = {
    "vector": (d_vector, tau_vector),
    "scalar": (d_scalar, _tau_scalar),
    "delay only": (d_vector, None),
    "window only": (None, tau_vector),
}


def _both(f, y0, alpha, t_end, h, **kw):
    c = solve(f, y0, alpha, t_end, h, history="soe", engine="c", **kw)
    p = solve(f, y0, alpha, t_end, h, history="soe", engine="python", **kw)
    assert c.stats["engine"] == "c" and p.stats["engine"] == "python"
    return c, p


@pytest.mark.parametrize("correctors", [1, 2])
@pytest.mark.parametrize("every", [1, 7])
@pytest.mark.parametrize("case", list(CASES))
def test_c_equals_python_on_delay_and_window_problems(case, every, correctors):
    d, w = CASES[case]
    c, p = _both(F2, Y0, ALPHA, 2.0, 1 / 400, delay=d, window=w, g=None if w is None else G2,
                 save_every=every, correctors=correctors)  # fmt: skip
    assert np.array_equal(c.t, p.t) and c.y.shape == p.y.shape
    assert np.abs(c.y - p.y).max() <= 1e-14 * np.abs(p.y).max()
    for key in ("f_evals", "g_evals", "window_policy_applied", "soe_modes", "steps"):
        assert c.stats[key] == p.stats[key], key
    assert c.stats["history_error_bound"] == pytest.approx(p.stats["history_error_bound"])


def test_c_equals_python_with_mixed_orders_and_a_negative_window_policy():
    lam = np.array([1.0, 0.5, 2.0])
    t, y = ca.SX.sym("t"), ca.SX.sym("y", 3)
    yd, z = ca.SX.sym("yd", 3), ca.SX.sym("z", 3)
    f = ca.Function("f3", [t, y, yd, z], [-lam * y + 0.3 * yd[::-1] + z])
    g = ca.Function("g3", [y], [ca.tanh(y)])
    win = lambda t: np.array([0.2 * np.sin(5 * t), 0.1, 0.0])  # noqa: E731  (negative at times)
    kw = dict(delay=lambda t: np.array([0.0, 0.05, 0.3 * t]), window=win, g=g, window_policy="abs")
    c, p = _both(f, np.ones(3), [0.4, 1.0, 0.7], 3.0, 1e-2, **kw)
    assert np.abs(c.y - p.y).max() <= 1e-14 * np.abs(p.y).max()
    assert c.stats["window_policy_applied"] == p.stats["window_policy_applied"] > 0


@pytest.mark.parametrize("alpha", [0.3, 0.5, 0.85])
def test_c_keeps_the_order_of_pece_against_mittag_leffler(alpha):
    exact = ml_relaxation(np.array([1.0]), alpha)[0]
    hs = [1 / 128, 1 / 256, 1 / 512, 1 / 1024]
    errs = []
    for h in hs:
        sol = solve(_relax(), [1.0], alpha, 1.0, h, history="soe", engine="c")
        errs.append(abs(sol.y[-1, 0] - exact))
    assert fitted_order(hs, errs) >= 1 + alpha - 0.1, errs


def test_c_long_relaxation_within_fft_error_plus_tol():
    T, h, tol = 40.0, 1e-2, 1e-7
    exact = ml_relaxation(h * np.arange(round(T / h) + 1), 0.5)
    fft = solve(lambda t, y: -y, [1.0], 0.5, T, h)
    c = solve(_relax(), [1.0], 0.5, T, h, history="soe", soe_tol=tol, engine="c")
    assert np.abs(c.y[:, 0] - exact).max() <= np.abs(fft.y[:, 0] - exact).max() + tol


def _poly(p, x):
    out = 0.0 * x
    for c in reversed(list(p.coef)):
        out = out * x + float(c)
    return out


def _manufactured():
    """The delay/window problem of test_delays.make_problem(d_vector, tau_vector) in CasADi."""
    t, y, yd, z = _t, _y2, _yd, _z

    def ye(s, j):
        return ca.if_else(s > 0, _poly(POLYS[j], ca.fmax(s, 0)), float(POLYS[j](0.0)))

    dv = [0.5 * (t - 0.5) ** 2, 0.25 + 0.2 * ca.sin(4 * t)]
    tv = [0.3 + 0.2 * ca.sin(3 * t), 0.15 + 0.1 * ca.cos(2 * t)]

    def wexact(j):
        a = t - tv[j]
        neg = float(G_POLYS[j](0.0)) * (ca.fmin(t, 0) - ca.fmin(a, 0))
        return neg + _poly(G_INT[j], ca.fmax(t, 0)) - _poly(G_INT[j], ca.fmax(a, 0))

    yde = [ye(t - dv[0], 0), ye(t - dv[1], 1)]
    ze = [wexact(0), wexact(1)]
    forcing = []
    for p, a in zip(POLYS, ALPHA, strict=True):
        term = 0.0
        for k, c in enumerate(p.coef):
            if k and c:
                term = term + c * math.gamma(k + 1) / math.gamma(k + 1 - a) * t ** (k - a)
        forcing.append(term)
    rhs = [-y[0] + 0.8 * yd[1] + z[0], -0.5 * y[1] * yd[0] + 0.7 * z[1]]
    rhs_e = [-ye(t, 0) + 0.8 * yde[1] + ze[0], -0.5 * ye(t, 1) * yde[0] + 0.7 * ze[1]]
    out = ca.vertcat(*[rhs[j] + forcing[j] - rhs_e[j] for j in range(2)])
    return ca.Function("manufactured", [t, y, yd, z], [out])


def test_c_delay_and_window_convergence_on_a_manufactured_solution():
    f = _manufactured()
    hs = [1 / 50, 1 / 100, 1 / 200, 1 / 400]
    errs = []
    for h in hs:
        s = solve(f, Y0, ALPHA, 1.0, h, delay=d_vector, window=tau_vector, g=G2,
                  history="soe", engine="c")  # fmt: skip
        exact = np.array([p(s.t[-1]) for p in POLYS])
        errs.append(np.abs(s.y[-1] - exact).max())
    assert fitted_order(hs, errs) >= 1 + ALPHA.min() - 0.15, errs


@pytest.mark.parametrize("bound, reason", [(np.inf, "non-finite"), (5.0, "bound")])
def test_blow_up_is_reported_as_the_python_loop_reports_it(bound, reason):
    # D^0.8 y = y^2 escapes in finite time: same step, component and reason in both loops
    t, y = ca.SX.sym("t"), ca.SX.sym("y", 2)
    f = ca.Function("escape", [t, y], [ca.vertcat(-y[0], y[1] ** 2)])
    c, p = _both(f, [1.0, 1.0], 0.8, 5.0, 1e-3, bound=bound)
    assert isinstance(c.blowup, BlowUp) and (c.blowup.t, c.blowup.index) == (p.blowup.t, 1)
    assert c.blowup.reason == p.blowup.reason == reason
    if reason == "bound":  # the growth amplifies rounding: relative, not bitwise
        assert c.blowup.value == pytest.approx(p.blowup.value, rel=1e-8)
    assert np.array_equal(c.t, p.t) and np.abs(c.y - p.y).max() <= 1e-10 * np.abs(p.y).max()


def test_a_bad_delay_raises_at_its_time_in_both_loops():
    def delay(t):
        return np.array([0.1, 0.1 if t < 0.7 else -1.0])

    errs = []
    for engine in ("c", "python"):
        with pytest.raises(DelayError) as e:
            solve(F2, Y0, ALPHA, 2.0, 1e-2, delay=delay, history="soe", engine=engine)
        errs.append(str(e.value))
    assert errs[0] == errs[1] and "0.7" in errs[0]


def test_progress_is_monotone_and_ends_at_one():
    seen: list[float] = []
    solve(_relax(), [1.0], 0.5, 3.0, 1e-3, history="soe", engine="c", progress=seen.append)
    assert seen == sorted(seen) and seen[-1] == 1.0 and 50 <= len(seen) <= 101


@pytest.mark.parametrize(
    "kwargs, reason",
    [
        (dict(method="trapezoid"), "trapezoid"),
        (dict(history="fft"), "fft"),
        (dict(f=lambda t, y: -y), "not a CasADi Function"),
    ],
)
def test_engine_c_refuses_what_it_cannot_run_and_auto_says_why(kwargs, reason):
    f = kwargs.pop("f", _relax())
    kw = dict(history="soe") | kwargs
    with pytest.raises(FdeInputError) as e:
        solve(f, [1.0], 0.5, 0.1, 1e-2, engine="c", **kw)
    assert e.value.field == "engine" and reason in str(e.value) and "\n" not in str(e.value)
    s = solve(f, [1.0], 0.5, 0.1, 1e-2, **kw)
    assert s.stats["engine"] == "python" and reason in s.stats["engine_reason"]


def test_unknown_engine_names_the_field():
    with pytest.raises(FdeInputError) as e:
        solve(_relax(), [1.0], 0.5, 0.1, 1e-2, engine="C")
    assert e.value.field == "engine" and "'C'" in str(e.value)


def test_no_compiler_falls_back_under_auto_and_fails_in_one_line_under_c(monkeypatch):
    monkeypatch.setenv("CC", "no-such-compiler-fodesign")
    s = solve(_relax(), [1.0], 0.5, 0.1, 1e-2, history="soe")
    assert s.stats["engine"] == "python" and "CompilerNotFoundError" in s.stats["engine_reason"]
    with pytest.raises(FdeInputError) as e:
        solve(_relax(), [1.0], 0.5, 0.1, 1e-2, history="soe", engine="c")
    assert e.value.field == "engine" and "\n" not in str(e.value)


def test_library_is_cached_on_disk_by_formulation(tmp_path, monkeypatch):
    monkeypatch.setenv("FODESIGN_CACHE_DIR", str(tmp_path))
    monkeypatch.setattr(cb, "_LOADED", {})
    solve(_relax(0.7), [1.0], 0.5, 0.1, 1e-2, history="soe", engine="c")
    libs = sorted(tmp_path.glob("fde/*/libfdeloop.so"))
    assert len(libs) == 1
    stamp = libs[0].stat().st_mtime_ns
    monkeypatch.setattr(cb, "_LOADED", {})
    solve(_relax(0.7), [1.0], 0.5, 0.1, 1e-2, history="soe", engine="c")  # reused, not rebuilt
    assert libs[0].stat().st_mtime_ns == stamp
    solve(_relax(0.9), [1.0], 0.5, 0.1, 1e-2, history="soe", engine="c")  # another formulation
    assert len(list(tmp_path.glob("fde/*/libfdeloop.so"))) == 2


@pytest.mark.parametrize("engine", ["c", "python"])
@pytest.mark.parametrize("every", [1, 50])
def test_observe_sees_every_step_once_in_order_whatever_is_kept(engine, every):
    seen_t, seen_y = [], []

    def observe(t, Y):
        seen_t.append(t.copy())
        seen_y.append(Y.copy())

    kw = dict(delay=d_vector, window=tau_vector, g=G2, history="soe", engine=engine)
    full = solve(F2, Y0, ALPHA, 2.0, 1 / 400, **kw)
    part = solve(F2, Y0, ALPHA, 2.0, 1 / 400, save_every=every, observe=observe, **kw)
    t, Y = np.concatenate(seen_t), np.concatenate(seen_y)
    assert np.array_equal(t, full.t) and np.array_equal(Y, full.y)
    assert max(len(b) for b in seen_t) <= 256 and part.stats["observe_seconds"] >= 0.0
    assert np.array_equal(part.y, full.y[::every])  # 800 steps: the last one is a kept row


@pytest.mark.parametrize("engine", ["c", "python"])
def test_observe_stops_at_the_last_good_step_of_a_blow_up(engine):
    t, y = ca.SX.sym("t"), ca.SX.sym("y")
    rows = []

    def observe(t, Y):
        rows.append(Y[:, 0].copy())

    s = solve(ca.Function("esc", [t, y], [y**2]), [1.0], 0.8, 5.0, 1e-3, history="soe",
              engine=engine, save_every=10, observe=observe)  # fmt: skip
    seen = np.concatenate(rows)
    assert s.blowup is not None and len(seen) == round(s.blowup.t / 1e-3)
    assert seen[-1] == s.y[-1, 0]  # the last kept row is the last good step


def test_an_entry_gives_the_same_bits_wherever_it_sits():
    """The driver's row passes are vectorised over a block of entries, with scalar edges, and
    run per order's run of components (c/loop.c); each entry's operations are the same, so
    rotating the components of a decoupled system (every entry moves to another lane, edge or
    run) permutes the trajectories bit for bit."""
    n, shift = 13, 3
    lam, y0 = np.linspace(0.5, 2.0, n), np.linspace(1.0, 2.0, n)
    alphas = np.array([0.6] * 5 + [0.9] * (n - 5))
    runs = []
    for k in (0, shift):
        t, y = ca.SX.sym("t"), ca.SX.sym("y", n)
        f = ca.Function("rot", [t, y], [-np.roll(lam, k) * y])
        runs.append(solve(f, np.roll(y0, k), list(np.roll(alphas, k)), 1.0, 1e-2,
                          history="soe", engine="c"))  # fmt: skip
    assert runs[0].stats["engine"] == "c" and runs[0].stats["soe_modes"] > 4
    assert np.array_equal(np.roll(runs[0].y, shift, axis=1), runs[1].y)


@pytest.mark.parametrize("n_steps", [1, 2, 7, 8, 9, 16, 17, 300])
def test_c_equals_python_whatever_the_steps_and_the_fold_blocks(n_steps):
    """The fold of each block of B steps into the modes runs in the next step's lag sums (a
    rule of the step number, across calls of 256 steps); B = min(LOCAL, N) covers B = 1."""
    t, y = ca.SX.sym("t"), ca.SX.sym("y", 2)
    f = ca.Function("fold2", [t, y], [ca.vertcat(-y[0] + ca.sin(t), -0.5 * y[1] * y[0])])
    c, p = _both(f, [1.0, 0.5], [0.4, 0.9], n_steps * 1e-2, 1e-2)
    assert np.abs(c.y - p.y).max() <= 1e-14 * np.abs(p.y).max()
