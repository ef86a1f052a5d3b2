"""Type-1 Mamdani fuzzy baseline of section 5.2 (5 triangular sets per input, 25 rules).

Per component of the tracking error ``e = r_i - s_i``, with the filtered derivative
``e_dot_f = (e - x_f) / T_f`` (one integer-order state ``x_f`` per component, as for the PID)::

    e_n = clip(e / e_scale, -1, 1),   de_n = clip(e_dot_f / de_scale, -1, 1),
    u = u_max * c(e_n, de_n) / c(1, 1),

where ``c`` is the Mamdani controller:

- inputs and output on [-1, 1], 5 triangular sets NB, NS, Z, PS, PB centred at
  -1, -0.5, 0, 0.5, 1 with half-width 0.5 (a partition of unity);
- the standard 25-rule table "output index = clip(i_e + i_de - 2, 0, 4)" (sets indexed 0..4:
  NB,NB -> NB; Z,Z -> Z; PB,NB -> Z; PS,PS -> PB ...);
- AND = min, implication = min (clipping), aggregation = max;
- centroid defuzzification, computed *exactly*: between two adjacent output centres only two
  clipped sets are non-zero, so the aggregate is ``max(min(A, 1 - x), min(B, x))`` in the local
  coordinate x in [0, 1], piecewise linear with kinks only at x in {1-A, B, A, 1-B, 1/2};
  sorting those (a 9-comparator network) and integrating each linear piece gives the area and
  first moment in closed form. ``c(1, 1) = 5/6`` (the PB triangle's centroid), so ``u_max`` is
  the output at full saturation: the fuzzy output "scaled to match the control input range".

The output is odd, ``c(-e, -de) = -c(e, de)``, and non-decreasing in ``e`` for small rates
(``|de_n| < 0.27``); like every max-min Mamdani controller with centroid defuzzification it is
*not* monotone everywhere: at large rates it dips slightly (by < 1e-3) as ``e_n`` crosses a set
centre (tests/baselines/test_type1.py shows one, confirmed by an independent grid reference).

The scalings are the tunable parameters (scenario data ``baselines.type1``: ``input_scale`` =
``e_scale``, ``rate_scale`` = ``de_scale``, ``output_scale`` = ``u_max``), each a number or one
per state component (per axis), shared by all followers. The small-signal gains at the origin
are ``du/de = 1.5 u_max / (5/6) / e_scale`` and ``du/de_dot = 1.5 u_max / (5/6) / de_scale``
(the slope of ``c`` at 0 is 3/2 in each input alone); ``u_max`` alone sets the saturation level.

Defaults (not in the paper): ``u_max = 20``; ``e_scale`` and ``de_scale`` chosen so that those
small-signal gains equal the PID's section 5.2 ``K_p = 0.8`` and ``K_d = 0.2`` (``e_scale =
45``, ``de_scale = 180``: the scenario data's defaults; :func:`type1_baseline` called without
them derives them from its ``u_max`` the same way); ``T_f = 0.05`` s as for the PID.
"""

from __future__ import annotations

import functools

import casadi as ca
import numpy as np

from fodesign.baselines.base import Baseline, bind_law, per_axis
from fodesign.controller_names import TYPE1
from fodesign.options import integer, positive
from fodesign.scenario.baselines import FILTER_TIME, KD, KP, U_MAX, Gain

CENTERS = (-1.0, -0.5, 0.0, 0.5, 1.0)
HALF_WIDTH = 0.5
#: rule table: output set index of (error set, derivative set), standard diagonal PD table
RULES = tuple(tuple(min(max(a + b - 2, 0), 4) for b in range(5)) for a in range(5))
SATURATED = 5.0 / 6.0  # c(1, 1): centroid of the PB triangle on [0.5, 1]
SMALL_SIGNAL_SLOPE = 1.5  # dc/de_n = dc/dde_n at the origin, one-sided limit (tested)
_SORT5 = ((0, 1), (3, 4), (2, 4), (2, 3), (0, 3), (0, 2), (1, 4), (1, 3), (1, 2))


def _tri(x, c):
    return ca.fmax(0.0, 1.0 - ca.fabs(x - c) / HALF_WIDTH)


def _moments(a, b):
    """Exact integral and first moment over [0, 1] of ``max(min(a, 1-x), min(b, x))``."""

    def f(x):
        return ca.fmax(ca.fmin(a, 1.0 - x), ca.fmin(b, x))

    pts = [ca.fmin(ca.fmax(v, 0.0), 1.0) for v in (1.0 - a, b, a, 1.0 - b)] + [0.5]
    for i, j in _SORT5:
        pts[i], pts[j] = ca.fmin(pts[i], pts[j]), ca.fmax(pts[i], pts[j])
    nodes = [0.0, *pts, 1.0]
    vals = [f(x) for x in nodes]
    f0 = f1 = 0.0
    for (xa, fa), (xb, fb) in zip(
        zip(nodes, vals, strict=True), zip(nodes[1:], vals[1:], strict=True), strict=False
    ):
        w = xb - xa
        f0 = f0 + w * (fa + fb) / 2.0
        f1 = f1 + w / 6.0 * ((2.0 * xa + xb) * fa + (xa + 2.0 * xb) * fb)
    return f0, f1


def mamdani_expression(en, dn):
    """Centroid ``c(e_n, de_n)`` of the Mamdani controller (module docstring) for SX scalars."""
    en = ca.fmin(ca.fmax(en, -1.0), 1.0)
    dn = ca.fmin(ca.fmax(dn, -1.0), 1.0)
    me = [_tri(en, c) for c in CENTERS]
    md = [_tri(dn, c) for c in CENTERS]
    strength: list = [0.0] * 5
    for a in range(5):
        for b in range(5):
            o = RULES[a][b]
            strength[o] = ca.fmax(strength[o], ca.fmin(me[a], md[b]))
    num = den = 0.0
    for j in range(4):
        f0, f1 = _moments(strength[j], strength[j + 1])
        # y = c_j + HALF_WIDTH x on interval j: dy = HALF_WIDTH dx
        num = num + HALF_WIDTH * (CENTERS[j] * f0 + HALF_WIDTH * f1)
        den = den + HALF_WIDTH * f0
    return num / den  # den >= 1/4: some rule always fires with strength >= 1/2


def mamdani_function() -> ca.Function:
    """``mamdani(e_n, de_n) -> c`` as a scalar CasADi Function (map it for vectors)."""
    en, dn = ca.SX.sym("e_n"), ca.SX.sym("de_n")
    return ca.Function("mamdani", [en, dn], [mamdani_expression(en, dn)], ["e_n", "de_n"], ["c"])


@functools.lru_cache(maxsize=32)
def type1_parametric_law(n: int) -> ca.Function:
    """``type1(e, x, theta) -> (u, dx)``: :func:`type1_law` with ``theta`` =
    ``[e_scale (n), de_scale (n), u_max (n), T_f]`` (one Function per ``n``)."""
    e, x = ca.SX.sym("e", n), ca.SX.sym("x", n)
    th = ca.SX.sym("theta", 3 * n + 1)
    es, ds, um, tf = th[:n], th[n : 2 * n], th[2 * n : 3 * n], th[3 * n]
    de = (e - x) / tf
    u = ca.vertcat(*[um[k] / SATURATED * mamdani_expression(e[k] / es[k], de[k] / ds[k])
                     for k in range(n)])  # fmt: skip
    return ca.Function("type1_p", [e, x, th], [u, de], ["e", "x", "theta"], ["u", "dx"])


def type1_theta(n: int, *, e_scale: Gain, de_scale: Gain, u_max: Gain = U_MAX,
                filter_time: float = FILTER_TIME) -> np.ndarray:  # fmt: skip
    """``theta`` of :func:`type1_parametric_law`, each scaling validated (names the key)."""
    es = per_axis(e_scale, n, "e_scale", positive=True)
    ds = per_axis(de_scale, n, "de_scale", positive=True)
    um = per_axis(u_max, n, "u_max", positive=True)
    tf = positive(filter_time, "filter_time")
    return np.array([*es, *ds, *um, tf], dtype=float)


def type1_law(
    n: int,
    *,
    e_scale: Gain,
    de_scale: Gain,
    u_max: Gain = U_MAX,
    filter_time: float = FILTER_TIME,
) -> ca.Function:
    """``type1(e, x) -> (u, dx)`` with ``x = x_f`` (n), the derivative filter states.

    ``e_scale``, ``de_scale``, ``u_max`` (> 0): a number or ``n`` numbers, one per component.
    """
    theta = type1_theta(n, e_scale=e_scale, de_scale=de_scale, u_max=u_max,
                        filter_time=filter_time)  # fmt: skip
    return bind_law(type1_parametric_law(n), theta, "type1")


def _record(g: tuple[float, ...]) -> float | list[float]:
    return g[0] if len(set(g)) == 1 else list(g)


def type1_baseline(
    n: int,
    *,
    e_scale: Gain | None = None,
    de_scale: Gain | None = None,
    u_max: Gain = U_MAX,
    filter_time: float = FILTER_TIME,
) -> Baseline:
    """The type-1 fuzzy baseline for ``n``-dimensional followers (shared by all followers).

    Parameters
    ----------
    n : int
        State dimension per follower.
    e_scale, de_scale : float or sequence of n floats, optional
        Error and derivative at which the inputs saturate; default: small-signal gains equal
        to the PID's ``K_p`` and ``K_d`` (``e_scale = 1.5 u_max / (5/6) / K_p`` etc.).
    u_max : float or sequence of n floats
        Output magnitude at full saturation (default 20, not in the paper).
    filter_time : float
        Derivative filter time constant.

    Returns
    -------
    Baseline
        States ``filt1..filtn`` per follower.
    """
    n = integer(n, "n", lo=1)
    um = per_axis(u_max, n, "u_max", positive=True)
    gain = [u / SATURATED * SMALL_SIGNAL_SLOPE for u in um]
    es = tuple(g / KP for g in gain) if e_scale is None else per_axis(
        e_scale, n, "e_scale", positive=True)  # fmt: skip
    ds = tuple(g / KD for g in gain) if de_scale is None else per_axis(
        de_scale, n, "de_scale", positive=True)  # fmt: skip
    theta = type1_theta(n, e_scale=es, de_scale=ds, u_max=um, filter_time=filter_time)
    parametric = type1_parametric_law(n)
    law = bind_law(parametric, theta, "type1")

    def initial(e0: np.ndarray) -> np.ndarray:
        return np.asarray(e0, dtype=float).copy()

    return Baseline(name=TYPE1, law=law, state_labels=tuple(f"filt{k + 1}" for k in range(n)),
                    initial=initial,
                    parameters={"e_scale": _record(es), "de_scale": _record(ds),
                                "u_max": _record(um),
                                "filter_time": float(filter_time)},
                    parametric=parametric, theta=theta)  # fmt: skip
