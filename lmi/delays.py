"""Checks of the delay assumptions of eq. (5) and the bars d̄, τ̄ used in (18)–(19).

The paper assumes ``0 < ḋ_i ≤ d̄_i < 1``, ``0 < τ̇_i ≤ τ̄_i < 1`` and ``0 < τ_i ≤ τ̄_i`` (one τ̄
for both, eq. (5)); the proof of Theorem 1 (eq. (31)) only uses the upper bounds. Given sympy
expressions d(t), τ(t), this module bounds the ranges of d, ḋ, τ, τ̇ over t ≥ 0 and reports
``d̄ = sup ḋ`` and ``τ̄ = max(sup τ, sup τ̇)``, plus each broken assumption (NOTATION item 14).

How a range over the half-line [0, ∞) is bounded (``Range.method``):

``constant``
    The expression does not depend on t.
``periodic``
    ``sympy.periodicity`` gives a period T; the range over t ≥ 0 is the range over [0, T],
    enclosed by interval branch-and-bound (:func:`lmi.interval.maximise`) — rigorous.
``decaying``
    Substituting ``t = −log u`` maps t ∈ [0, ∞) onto u ∈ (0, 1]; when the result is free of t and
    of ``log u`` (e.g. ``0.3 e^{−t} → 0.3 u``), interval branch-and-bound over u ∈ [0, 1]
    encloses the range over t ≥ 0 together with its limit as t → ∞ — rigorous.
``sampled``
    Otherwise: dense sampling on [0, horizon], flagged ``rigorous=False`` (a limit at ∞ that
    sympy finds to be ±∞ still makes that side infinite).

Every range also carries a sampled inner bound (values attained, or approached as t → ∞), so
``sampled_upper ≤ sup ≤ upper`` and ``lower ≤ inf ≤ sampled_lower``.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np
import sympy
from scipy.optimize import minimize_scalar

from lmi.errors import LmiError
from lmi.interval import DomainIssue, Interval, compile_intervals, compile_numpy, maximise

__all__ = ["DelayCheck", "DelayViolation", "Range", "check_delays", "signal_range"]

_TOL = 1e-9  # values within this of a threshold count as on it


@dataclass(frozen=True)
class Range:
    """Bounds of a signal over t ≥ 0: ``lower ≤ inf ≤ sampled_lower``, ``sampled_upper ≤ sup ≤
    upper`` (the outer pair is rigorous when ``rigorous``)."""

    lower: float
    upper: float
    sampled_lower: float
    sampled_upper: float
    rigorous: bool
    method: str
    expression: str


@dataclass(frozen=True)
class DelayViolation:
    """One broken assumption of eq. (5).

    ``kind`` is one of ``negative_delay``, ``negative_window``, ``delay_rate_bound``,
    ``window_bound``, ``delay_rate_lower``, ``window_rate_lower``, ``not_rigorous``;
    ``quantity`` one of ``d``, ``d_dot``, ``tau``, ``tau_dot``; ``severity`` ``error`` or
    ``warning``; ``value`` the offending bound.
    """

    kind: str
    quantity: str
    severity: str
    message: str
    value: float


@dataclass(frozen=True)
class DelayCheck:
    """Ranges of d, ḋ, τ, τ̇ over t ≥ 0, the bars of (18)–(19), and the violations of (5)."""

    delay: Range
    delay_rate: Range
    window: Range
    window_rate: Range
    d_bar: float
    tau_bar: float
    violations: tuple[DelayViolation, ...]
    rigorous: bool

    @property
    def ok(self) -> bool:
        """No violation of severity ``error``."""
        return not any(v.severity == "error" for v in self.violations)


def _as_expr(x: object, t: sympy.Symbol, field: str) -> sympy.Expr:
    if isinstance(x, bool) or not isinstance(x, sympy.Basic | int | float):
        raise LmiError(
            field,
            "expected a sympy expression of t or a number, got "
            f"{type(x).__name__} (parse strings with the scenario parser first)",
        )
    e = sympy.sympify(x)
    extra = e.free_symbols - {t}
    if extra:
        raise LmiError(
            field,
            f"expected an expression of {t} only, got symbols {sorted(str(s) for s in extra)}",
        )
    return e


def _enclose(
    f: sympy.Expr, var: sympy.Symbol, lo: float, hi: float, *, n_samples: int, max_boxes: int
) -> tuple[float, float, float, float]:
    """(lower, upper, sampled_lower, sampled_upper) of f over [lo, hi]; raises DomainIssue.

    Each sub-box is bounded by the natural interval extension intersected with the mean-value
    form f(c) + f'(X)·(X − c), whose O(width²) overestimate keeps the boxes from clustering
    around a smooth extremum.
    """
    prog = compile_intervals([f, sympy.diff(f, var)], [var])
    num = compile_numpy([f], [var])
    pts = np.linspace(lo, hi, n_samples)[:, None]

    def enclosure(b: list[Interval]) -> Interval:
        (x,) = b
        nat, slope = prog(b)
        c = 0.5 * x.lo + 0.5 * x.hi
        try:
            fc, _ = prog([Interval(c, c)])
        except DomainIssue:
            return nat
        spread = slope.mag() * max(x.hi - c, c - x.lo) * (1 + 1e-15) + 5e-324
        return Interval(max(nat.lo, fc.lo - spread), min(nat.hi, fc.hi + spread))

    def hi_fn(b: list[Interval]) -> tuple[float, str | None]:
        try:
            return enclosure(b).hi, None
        except DomainIssue as issue:
            return math.inf, issue.reason

    def lo_fn(b: list[Interval]) -> tuple[float, str | None]:
        try:
            return -enclosure(b).lo, None
        except DomainIssue as issue:
            return math.inf, issue.reason

    up = maximise(
        hi_fn,
        lambda p: num(p)[:, 0],
        [(lo, hi)],
        rtol=1e-12,
        atol=_TOL,
        max_boxes=max_boxes,
        points=pts,
    )
    dn = maximise(
        lo_fn,
        lambda p: -num(p)[:, 0],
        [(lo, hi)],
        rtol=1e-12,
        atol=_TOL,
        max_boxes=max_boxes,
        points=pts,
    )
    if math.isinf(up.upper) or math.isinf(dn.upper):
        raise DomainIssue(up.reason or dn.reason or "unbounded")
    return -dn.upper + 0.0, up.upper + 0.0, -dn.lower + 0.0, up.lower + 0.0


def _period(f: sympy.Expr, t: sympy.Symbol) -> float | None:
    try:
        T = sympy.periodicity(f, t)
    except Exception:  # sympy raises assorted errors on shapes it cannot analyse
        return None
    if T is None or not T.is_number or not T.is_positive or not T.is_finite:
        return None
    return compile_intervals([T], [])([])[0].hi


def _refine(num, grid: np.ndarray, vals: np.ndarray, h: float, *, sense: float) -> float:
    """Least of sense·f near the best grid point (bounded scalar search on its neighbours)."""
    k = int(np.argmin(vals))
    best = float(vals[k])
    lo, hi = max(grid[0], grid[k] - h), min(grid[-1], grid[k] + h)
    res = minimize_scalar(
        lambda x: sense * float(num(np.array([[x]]))[0, 0]),
        bounds=(lo, hi),
        method="bounded",
        options={"xatol": 1e-12},
    )
    if res.success and np.isfinite(res.fun) and res.fun < best:
        best = float(res.fun)
    return best


def signal_range(
    expr: sympy.Expr,
    t: sympy.Symbol,
    *,
    horizon: float = 100.0,
    n_samples: int = 4001,
    max_boxes: int = 4000,
) -> Range:
    """Bound the range of ``expr(t)`` over t ≥ 0 (see the module docstring for the methods).

    Parameters
    ----------
    expr : sympy expression or number
    t : sympy Symbol
    horizon : float
        Interval [0, horizon] sampled when no rigorous method applies.
    n_samples : int
        Points of the sampled inner bound (per period, or on [0, 1] in u; at least 100001 on
        [0, horizon], refined around the extremes).
    max_boxes : int
        Budget of the interval branch-and-bound (per side).
    """
    if not isinstance(t, sympy.Symbol):
        raise LmiError("t", f"expected a sympy Symbol, got {type(t).__name__}")
    return _range_of(_as_expr(expr, t, "expr"), t, float(horizon), int(n_samples),
                     int(max_boxes))  # fmt: skip


@functools.lru_cache(maxsize=512)
def _range_of(f: sympy.Expr, t: sympy.Symbol, horizon: float, n_samples: int,
              max_boxes: int) -> Range:  # fmt: skip
    # keyed by the expression: a network's followers repeat a few models (a 1000-follower
    # `scenario scale` cycles five), and sympy's periodicity and the enclosure cost ~0.3 s each
    text = str(f)
    if t not in f.free_symbols:
        (iv,) = compile_intervals([f], [])([])
        v = float(f)
        return Range(iv.lo, iv.hi, v, v, True, "constant", text)
    T = _period(f, t)
    if T is not None:
        try:
            lo, hi, slo, shi = _enclose(f, t, 0.0, T, n_samples=n_samples, max_boxes=max_boxes)
            return Range(lo, hi, slo, shi, True, f"periodic (T = {T:.6g}, over [0, T])", text)
        except DomainIssue:
            pass
    u = sympy.Symbol("u", positive=True)  # safe: f depends on t only
    fu = f.subs(t, -sympy.log(u))
    logs_in_u = any(isinstance(a, sympy.log) and a.has(u) for a in sympy.preorder_traversal(fu))
    if not fu.has(t) and not logs_in_u:
        try:
            lo, hi, slo, shi = _enclose(fu, u, 0.0, 1.0, n_samples=n_samples, max_boxes=max_boxes)
            return Range(
                lo, hi, slo, shi, True, f"decaying (u = e^-t: {fu} over u in [0, 1])", text
            )
        except DomainIssue:
            pass
    num = compile_numpy([f], [t])
    grid = np.linspace(0.0, horizon, max(n_samples, 100_001))
    vals = num(grid[:, None])[:, 0]
    ok = np.isfinite(vals)
    slo = shi = math.nan
    if ok.any():
        h = grid[1] - grid[0]
        slo = _refine(num, grid, np.where(ok, vals, np.inf), h, sense=1.0)
        shi = -_refine(num, grid, np.where(ok, -vals, np.inf), h, sense=-1.0)
    lo, hi = slo, shi
    try:
        lim = sympy.limit(f, t, sympy.oo)
        if lim == sympy.oo:
            hi = math.inf
        elif lim == -sympy.oo:
            lo = math.inf * -1
    except Exception:  # limit is best effort only
        pass
    return Range(lo, hi, slo, shi, False, f"sampled on [0, {horizon:g}] (not rigorous)", text)


def check_delays(
    *,
    delay: sympy.Expr,
    window: sympy.Expr,
    t: sympy.Symbol,
    horizon: float = 100.0,
    n_samples: int = 4001,
    max_boxes: int = 4000,
) -> DelayCheck:
    """Check one follower's delays against eq. (5) and return d̄, τ̄ for (18)–(19).

    Parameters
    ----------
    delay : sympy expression
        The discrete delay d_i(t) of g_i1(s(t − d_i(t))).
    window : sympy expression
        The window τ_i(t) of the distributed delay ∫_{t−τ_i(t)}^t g_i2(s(r)) dr.
    t : sympy Symbol
        Time.
    horizon, n_samples, max_boxes
        Passed to :func:`signal_range`.

    Returns
    -------
    DelayCheck
        ``d_bar`` is the upper bound of ḋ, ``tau_bar`` the larger of the upper bounds of τ and
        τ̇ (conservative: rigorous upper bounds, not the sampled values).
    """
    d = _as_expr(delay, t, "delay")
    tau = _as_expr(window, t, "window")
    kw = {"horizon": horizon, "n_samples": n_samples, "max_boxes": max_boxes}
    rd = signal_range(d, t, **kw)
    rdd = signal_range(sympy.diff(d, t), t, **kw)
    rt = signal_range(tau, t, **kw)
    rtd = signal_range(sympy.diff(tau, t), t, **kw)
    d_bar = rdd.upper
    tau_bar = max(rt.upper, rtd.upper)
    out = _sign_violations(rd, rt)
    out += _bar_violations(d_bar, tau_bar, "tau" if rt.upper >= rtd.upper else "tau_dot")
    out += _rate_warnings(rdd, rtd)
    rig = all(r.rigorous for r in (rd, rdd, rt, rtd))
    out += _rigour_warnings(rd, rdd, rt, rtd)
    return DelayCheck(
        delay=rd,
        delay_rate=rdd,
        window=rt,
        window_rate=rtd,
        d_bar=d_bar,
        tau_bar=tau_bar,
        violations=tuple(out),
        rigorous=rig,
    )


def _sign_violations(rd: Range, rt: Range) -> list[DelayViolation]:
    """d(t) < 0 or τ(t) < 0 for some t ≥ 0 (or not shown to be ≥ 0): eq. (5) needs both ≥ 0."""
    found = (
        _negative(rd, "negative_delay", "d", "the delayed state s(t - d) would lie in the future"),
        _negative(
            rt,
            "negative_window",
            "tau",
            "the window [t - tau(t), t] reaches into the future (eq. (5) assumes 0 < tau)",
        ),
    )
    return [v for v in found if v is not None]


def _negative(r: Range, kind: str, qty: str, what: str) -> DelayViolation | None:
    """A sampled negative value of a delay or window (or no proof that it is >= 0), eq. (5)."""
    if r.sampled_lower < -_TOL:
        return DelayViolation(
            kind,
            qty,
            "error",
            f"{qty}(t) = {r.expression} < 0 for some t >= 0 (min ≈ {r.sampled_lower:.6g}): {what}",
            r.sampled_lower,
        )
    if r.lower < -_TOL:
        return DelayViolation(
            kind,
            qty,
            "error",
            f"could not show {qty}(t) = {r.expression} >= 0 (lower bound {r.lower:.6g}): {what}",
            r.lower,
        )
    return None


def _bar_violations(d_bar: float, tau_bar: float, tau_which: str) -> list[DelayViolation]:
    """d̄ ≥ 1 or τ̄ ≥ 1: conditions (19) cannot hold (``tau_which`` names the larger bound)."""
    out = []
    if d_bar >= 1 - _TOL:
        out.append(
            DelayViolation(
                "delay_rate_bound",
                "d_dot",
                "error",
                f"sup d'(t) <= {d_bar:.6g} is not < 1: conditions (19) cannot hold "
                "(2 gamma1 (1 - d_bar) <= 0)",
                d_bar,
            )
        )
    if tau_bar >= 1 - _TOL:
        out.append(
            DelayViolation(
                "window_bound",
                tau_which,
                "error",
                f"tau_bar = max(sup tau, sup tau') <= {tau_bar:.6g} is not < 1: conditions (19) "
                "cannot hold",
                tau_bar,
            )
        )
    return out


def _rate_warnings(rdd: Range, rtd: Range) -> list[DelayViolation]:
    """Rates not bounded away from 0: eq. (5) assumes 0 < ḋ, 0 < τ̇ (unused by Theorem 1)."""
    out = []
    for r, kind, qty in ((rdd, "delay_rate_lower", "d_dot"), (rtd, "window_rate_lower", "tau_dot")):
        if r.sampled_lower <= _TOL:
            out.append(
                DelayViolation(
                    kind,
                    qty,
                    "warning",
                    f"eq. (5) assumes 0 < {qty}, but inf {qty} ≈ {r.sampled_lower:.6g}; the proof "
                    "of Theorem 1 only uses the upper bound",
                    r.sampled_lower,
                )
            )
    return out


def _rigour_warnings(rd: Range, rdd: Range, rt: Range, rtd: Range) -> list[DelayViolation]:
    """One warning per range that was only sampled."""
    return [
        DelayViolation(
            "not_rigorous",
            qty,
            "warning",
            f"range of {qty} = {r.expression} only sampled ({r.method})",
            r.upper,
        )
        for r, qty in ((rd, "d"), (rdd, "d_dot"), (rt, "tau"), (rtd, "tau_dot"))
        if not r.rigorous
    ]
