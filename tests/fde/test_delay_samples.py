"""d(t) and τ(t) sampled on the grid before the loop (fodesign/fde/delay_samples.py).

The sampled/vectorised path must give what per-step evaluation gives: the ``grid`` attribute
the same bits as plain calls, the per-component (vector) stencils with their caching the same
values as the independent scalar path, and bad values or failing calls must surface at their
own step (after a blow-up: not at all).
"""

from __future__ import annotations

import numpy as np
import pytest

from fodesign.fde import DelayError, WindowError, solve


def with_grid(fn, *, shape_bug=False, fail=False):
    """fn plus a vectorised ``grid`` (optionally returning a wrong shape or raising)."""

    def wrapped(t):
        return fn(t)

    def grid(ts):
        if fail:
            raise RuntimeError("grid broken")
        out = np.array([np.asarray(fn(float(t)), dtype=float) for t in ts])
        return out[:, :1] if shape_bug and out.ndim == 2 else out

    wrapped.grid = grid
    return wrapped


def d_vec(t):
    # component 0 passes through 0 (d < h: stencils on the current estimate), 1 starts at 0
    return np.array([0.5 * (t - 0.3) ** 2, 0.2 * np.sin(3.0 * t) ** 2, 0.0])


def tau_vec(t):
    # component 0 is negative on part of [0, 1] (clipped to an empty window), 1 positive
    return np.array([0.1 * np.cos(5.0 * t), 0.15 + 0.1 * np.sin(2.0 * t), 0.0])


def f3(t, y, yd, z):
    return np.array([-y[0] + 0.5 * yd[1] + z[0], -0.3 * y[1] * yd[0] + z[1], -y[2] + yd[2]])


def g3(y):
    return np.array([y[0] * y[1], np.sin(y[1]), 0.0])


def run(delay, window, method="pece", **kw):
    return solve(
        f3,
        [1.0, 0.5, 0.2],
        [0.6, 0.8, 0.7],
        1.0,
        1 / 200,
        delay=delay,
        window=window,
        g=g3,
        method=method,
        window_policy="clip",
        **kw,
    )


@pytest.mark.parametrize("method", ["pece", "trapezoid"])
def test_grid_attribute_gives_the_same_bits_as_calls(method):
    ref = run(d_vec, tau_vec, method)
    for kw in ({}, {"shape_bug": True}, {"fail": True}):  # the last two fall back to calls
        s = run(with_grid(d_vec, **kw), with_grid(tau_vec, **kw), method)
        assert np.array_equal(s.y, ref.y)
        assert s.stats == ref.stats
    assert ref.stats["window_policy_applied"] > 0


@pytest.mark.parametrize("method", ["pece", "trapezoid"])
def test_vector_stencils_agree_with_the_scalar_path(method):
    # all components share one d and τ: the scalar path (interp_scalar) is an independent
    # implementation of the same interpolation
    # d < t, so t − d > 0 from step 1 on (there the two paths' ``touched`` rules differ);
    # d < 3h on the first steps: stencils on the current estimate
    d = lambda t: 0.3 * t * (1.0 + 0.5 * np.sin(5.0 * t))  # noqa: E731
    tau = lambda t: 0.08 + 0.07 * np.sin(4.0 * t)  # noqa: E731
    a = run(d, tau, method)
    b = run(lambda t: np.full(3, d(t)), lambda t: np.full(3, tau(t)), method)
    assert np.abs(a.y - b.y).max() <= 1e-13 * (1.0 + np.abs(a.y).max())


def test_zero_delay_and_empty_window_components():
    # d = 0 reads the current estimate, τ = 0 gives z = 0: the same as leaving them out
    def f(t, y, yd, z):
        return np.array([-yd[0] + z[0], -0.5 * y[1] + yd[1] * 0.1])

    d = lambda t: np.array([0.0, 0.2])  # noqa: E731
    tau = lambda t: np.array([0.0, 0.1])  # noqa: E731
    s = solve(f, [1.0, 1.0], 0.7, 1.0, 0.01, delay=d, window=tau, g=lambda y: y)
    r = solve(
        lambda t, y, yd, z: np.array([-y[0], -0.5 * y[1] + yd[1] * 0.1]),
        [1.0, 1.0],
        0.7,
        1.0,
        0.01,
        delay=lambda t: np.array([0.0, 0.2]),
    )
    assert np.array_equal(s.y, r.y)


def test_bad_delay_raises_at_its_step_and_not_after_a_blowup():
    bad_late = lambda t: 0.1 if t < 0.8 else -1.0  # noqa: E731
    with pytest.raises(DelayError) as info:
        solve(lambda t, y, yd, z: -yd, [1.0], 0.5, 1.0, 0.01, delay=bad_late)
    assert info.value.t == pytest.approx(0.8)
    # y' = y through a bound of 2 at t = ln 2 < 0.8: the run stops there with a BlowUp
    s = solve(lambda t, y, yd, z: yd, [1.0], 1.0, 1.0, 0.01, delay=bad_late, bound=2.0)
    assert s.blowup is not None and s.blowup.reason == "bound" and s.blowup.t < 0.8


def test_failing_window_call_raises_at_its_step():
    def tau(t):
        if t > 0.5:
            raise RuntimeError("no tau here")
        return 0.1

    with pytest.raises(RuntimeError, match="no tau here"):
        solve(lambda t, y, yd, z: -y + z, [1.0], 0.5, 1.0, 0.01, window=tau, g=lambda y: y)
    s = solve(
        lambda t, y, yd, z: y + z, [1.0], 1.0, 1.0, 0.01, window=tau, g=lambda y: y, bound=1.5
    )
    assert s.blowup is not None and s.blowup.t <= 0.5
    with pytest.raises(WindowError):
        solve(
            lambda t, y, yd, z: -y + z,
            [1.0],
            0.5,
            1.0,
            0.01,
            window=lambda t: 0.3 - t,
            g=lambda y: y,
        )
