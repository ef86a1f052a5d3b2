"""lmi.delays: ranges of d, ḋ, τ, τ̇ over t ≥ 0, the bars d̄, τ̄ and the violations of (5)."""

from __future__ import annotations

import math

import numpy as np
import pytest
import sympy

from lmi import LmiError, check_delays, signal_range

t = sympy.Symbol("t", real=True)
PAPER = [  # section 5: (d_i, τ_i)
    (0.5 * sympy.sin(t) ** 2, 0.3 * sympy.cos(t)),
    (0.4 * sympy.cos(t) ** 2, 0.5 * sympy.sin(t)),
    (0.3 * sympy.exp(-t), 0.2 * sympy.sin(t)),
    (0.3 * sympy.cos(t) ** 2, 0.2 * sympy.exp(-t)),
    (0.2 * sympy.sin(t) ** 2, 0.4 * sympy.exp(-t)),
]
T_DENSE = np.linspace(0.0, 60.0, 600_001)  # ~10 periods, and e^{-60} ≈ 0


def _dense(expr):
    return np.broadcast_to(sympy.lambdify(t, expr, "numpy")(T_DENSE), T_DENSE.shape)


@pytest.mark.parametrize("k", range(5))
def test_paper_bars_match_dense_sampling(k):
    d, tau = PAPER[k]
    c = check_delays(delay=d, window=tau, t=t)
    assert c.rigorous
    dd = _dense(sympy.diff(d, t))
    tv, td = _dense(tau), _dense(sympy.diff(tau, t))
    # rigorous bound ≥ dense sample, and within a small gap
    assert c.d_bar >= dd.max() - 1e-15
    assert c.d_bar - dd.max() < 1e-6
    tau_sampled = max(tv.max(), td.max())
    assert c.tau_bar >= tau_sampled - 1e-15 and c.tau_bar - tau_sampled < 1e-6
    for rng_, vals in (
        (c.delay, _dense(d)),
        (c.delay_rate, dd),
        (c.window, tv),
        (c.window_rate, td),
    ):
        assert rng_.lower <= vals.min() + 1e-15 and rng_.upper >= vals.max() - 1e-15
        assert vals.min() - rng_.lower < 1e-6 and rng_.upper - vals.max() < 1e-6
        assert rng_.lower <= rng_.sampled_lower and rng_.sampled_upper <= rng_.upper


def test_paper_violations():
    kinds = []
    for d, tau in PAPER:
        c = check_delays(delay=d, window=tau, t=t)
        kinds.append({(v.kind, v.severity) for v in c.violations})
    for k in range(3):  # τ₁, τ₂, τ₃ are negative half the time (NOTATION item 14)
        assert ("negative_window", "error") in kinds[k]
    for k in (3, 4):
        assert not any(sev == "error" for _, sev in kinds[k])
    for ks in kinds:  # no follower satisfies the (unused) lower bounds of (5)
        assert ("delay_rate_lower", "warning") in ks
        assert ("window_rate_lower", "warning") in ks
        assert ("negative_delay", "error") not in ks


def test_paper_bar_values():
    bars = [check_delays(delay=d, window=w, t=t) for d, w in PAPER]
    expected_d = [0.5, 0.4, 0.0, 0.3, 0.2]
    expected_tau = [0.3, 0.5, 0.2, 0.2, 0.4]
    for c, ed, et in zip(bars, expected_d, expected_tau, strict=True):
        assert c.d_bar == pytest.approx(ed, abs=1e-6) and c.tau_bar == pytest.approx(et, abs=1e-6)


def test_rate_bound_and_negative_delay_are_errors():
    c = check_delays(delay=0.3 * sympy.sin(4 * t), window=0.9 + 0.05 * sympy.sin(t), t=t)
    kinds = {(v.kind, v.severity) for v in c.violations}
    assert ("delay_rate_bound", "error") in kinds  # sup ḋ = 1.2
    assert ("negative_delay", "error") in kinds
    assert c.d_bar == pytest.approx(1.2, abs=1e-6)
    assert ("window_bound", "error") not in kinds  # τ̄ = 0.95 < 1
    c = check_delays(delay=0.1, window=1.5 - sympy.exp(-t), t=t)
    assert c.tau_bar == pytest.approx(1.5, abs=1e-6)
    assert any(v.kind == "window_bound" and v.severity == "error" for v in c.violations)
    assert c.delay.method == "constant" and c.d_bar == 0.0


def test_decaying_and_fallback_methods():
    r = signal_range(0.2 * sympy.exp(-2 * t) + 0.1, t)
    assert r.rigorous and r.method.startswith("decaying")
    assert r.upper == pytest.approx(0.3, abs=1e-9) and r.lower == pytest.approx(0.1, abs=1e-9)
    r = signal_range(0.1 + 0.05 * sympy.sin(t) * sympy.exp(-t), t)
    assert not r.rigorous and "sampled" in r.method
    dense = _dense(0.1 + 0.05 * sympy.sin(t) * sympy.exp(-t))
    assert r.sampled_upper == pytest.approx(dense.max(), abs=1e-6)
    r = signal_range(0.01 * t, t)
    assert not r.rigorous and math.isinf(r.upper)  # the limit at ∞ is ∞
    c = check_delays(delay=0.1 + 0.05 * sympy.sin(t) * sympy.exp(-t), window=0.1, t=t)
    assert not c.rigorous and any(v.kind == "not_rigorous" for v in c.violations)


def test_inputs_checked():
    with pytest.raises(LmiError) as err:
        check_delays(delay="0.5*sin(t)", window=0.1, t=t)
    assert err.value.field == "delay"
    s = sympy.Symbol("s")
    with pytest.raises(LmiError) as err:
        check_delays(delay=0.1 * s, window=0.1, t=t)
    assert err.value.field == "delay"
    with pytest.raises(TypeError):
        check_delays(delay=0.1, window=0.1, t=t, period=3)  # type: ignore[call-arg]


def test_equal_expressions_are_bounded_once(monkeypatch):
    # a network's followers repeat a few delay models: each distinct one is analysed once
    import lmi.delays as dl

    calls = []
    real = dl._period
    monkeypatch.setattr(dl, "_period", lambda f, t: calls.append(f) or real(f, t))
    dl._range_of.cache_clear()
    first = dl.signal_range(sympy.Rational(3, 7) * sympy.sin(2 * t) + 1, t)
    again = dl.signal_range(1 + 3 * sympy.sin(2 * t) / 7, t)  # built anew, equal
    other = dl.signal_range(sympy.Rational(3, 7) * sympy.sin(3 * t) + 1, t)
    assert again is first and len(calls) == 2 and other.upper == pytest.approx(10 / 7)
    assert first.rigorous and first.upper == pytest.approx(10 / 7, abs=1e-9)
