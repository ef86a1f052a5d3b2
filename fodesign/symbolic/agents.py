"""Agent models of eqs. (4)-(5): follower plants, the actuator fault map, leader dynamics.

Follower ``i``'s plant is the object ``follower.plant`` (:mod:`fodesign.scenario.plants`); the
paper's (eq. (4) first line with (5)) is

``D^alpha s_i = A_i s_i + g_i1(s_i(t - d_i(t))) + z_i + g_i3(s_i) + u_i^F + Delta_i(t, s_i)``,

with ``z_i = int_{t - tau_i(t)}^t g_i2(s_i(r)) dr`` an *input*: delays and the distributed-delay
integral are resolved by the simulator (the fractional solver keeps the history), not here.
Leader ``k``: ``D^alpha v_k = Phi_k(v_k)`` (eq. (4) second line).

Actuator faults (docs gap 11): ``u^F = beta^F u + bias(t)`` on each window ``start <= t <= end``;
with several active windows the effectiveness factors multiply and the biases add.
"""

from __future__ import annotations

import casadi as ca
import numpy as np
import sympy as sp

from fodesign.scenario.expr import state_symbols, t, to_casadi
from fodesign.scenario.model import FaultWindow, Follower, Leader, Scenario
from fodesign.scenario.plants import casadi_vector


def _index(scenario: Scenario, i: object, kind: str) -> int:
    count = scenario.n_followers if kind == "follower" else scenario.n_leaders
    if isinstance(i, bool) or not isinstance(i, int | np.integer) or not 0 <= i < count:
        raise ValueError(f"{kind} index: expected an integer in [0, {count}), got {i!r}")
    return int(i)


def fault_expression(faults: tuple[FaultWindow, ...], tt, u, theta=None):
    """``u^F`` of (4) for a CasADi time ``tt`` and input column ``u`` (docs gap 11).

    ``theta`` (optional): the windows' numbers as CasADi entries -- per window ``start``,
    ``end``, ``effectiveness`` and each bias component that is a number, as laid out by
    :func:`fodesign.symbolic.parameters.parameter_layout` -- used in place of the values.
    """
    n = u.shape[0]
    eff = 1.0
    bias = [0.0] * n
    pos = 0
    for w in faults:
        if theta is None:
            start, end, effectiveness = w.start, w.end, w.effectiveness
        else:
            start, end, effectiveness = theta[pos], theta[pos + 1], theta[pos + 2]
            pos += 3
        active = tt >= start
        if theta is not None or np.isfinite(w.end):
            active = ca.logic_and(active, tt <= end)  # an end of inf stays inf in p
        eff = eff * ca.if_else(active, effectiveness, 1.0)
        if theta is None or not w.options:
            pos = _add_bias(bias, w.bias, active, tt, theta, pos)
            continue
        # one_of: each form masked by its own pick, so the sum is the picked form exactly
        pick, pos = theta[pos], pos + 1
        for j, option in enumerate(w.options):
            pos = _add_bias(bias, option, ca.logic_and(active, pick == j), tt, theta, pos)
    return eff * u + ca.vertcat(*bias)


def _add_bias(bias: list, form: tuple, active, tt, theta, pos: int) -> int:
    """Add ``form`` on ``active`` to ``bias``; its numbers from ``theta[pos:]`` when given."""
    for k, b in enumerate(form):
        if theta is not None and sp.sympify(b).is_Number:
            bias[k] = bias[k] + ca.if_else(active, theta[pos], 0.0)
            pos += 1
        elif b != 0:
            # if_else, not active*b: a bias that is not finite outside its window stays masked
            bias[k] = bias[k] + ca.if_else(active, to_casadi(b, {t: tt}), 0.0)
    return pos


def plant_expression(follower: Follower, tt, s, s_delayed, z, u, *, faults: bool = True,
                     theta=None):  # fmt: skip
    """Right-hand side of ``follower``'s plant as a CasADi column: the plant object's
    :meth:`~fodesign.scenario.plants.Plant.casadi_rhs` with the actuator ``u^F`` of (4)
    (``theta``: the fault numbers as entries, :func:`fault_expression`)."""
    u_f = fault_expression(follower.faults, tt, u, theta) if faults else u
    return follower.plant.casadi_rhs(tt, s, s_delayed, z, u_f)


def plant_function(
    follower: Follower, n: int, *, faults: bool = True, name: str = "", n_theta: int | None = None
) -> ca.Function:
    """``casadi.Function`` ``(t, s, s_delayed, z, u) -> ds`` of one follower; with ``n_theta``
    a sixth input ``theta`` holds its ``n_theta`` fault numbers (:func:`fault_expression`)."""
    tt = ca.SX.sym("t")
    s, sd, z, u = (ca.SX.sym(nm, n) for nm in ("s", "s_delayed", "z", "u"))
    ins, names = [tt, s, sd, z, u], ["t", "s", "s_delayed", "z", "u"]
    theta = None
    if n_theta is not None:
        theta = ca.SX.sym("theta", n_theta)
        ins, names = [*ins, theta], [*names, "theta"]
    ds = plant_expression(follower, tt, s, sd, z, u, faults=faults, theta=theta)
    return ca.Function(name or f"plant_{follower.name}", ins, [ds], names, ["ds"])


def follower_plant(scenario: Scenario, i: int, *, faults: bool = True) -> ca.Function:
    """Plant of follower ``i`` (0-based), eqs. (4)-(5).

    Parameters
    ----------
    scenario : Scenario
    i : int
        0-based follower index.
    faults : bool
        Apply the actuator fault windows (``False`` gives the fault-free comparison).

    Returns
    -------
    casadi.Function
        ``plant_<name>(t, s, s_delayed, z, u) -> ds`` where ``s_delayed = s(t - d_i(t))`` and
        ``z = int_{t - tau_i(t)}^t g_i2(s(r)) dr``, all columns of ``n_state``.
    """
    i = _index(scenario, i, "follower")
    return plant_function(scenario.followers[i], scenario.n_state, faults=faults)


def fault_map(scenario: Scenario, i: int) -> ca.Function:
    """Actuator fault map ``faults_<name>(t, u) -> u_F`` of follower ``i`` (docs gap 11)."""
    i = _index(scenario, i, "follower")
    f = scenario.followers[i]
    tt, u = ca.SX.sym("t"), ca.SX.sym("u", scenario.n_state)
    return ca.Function(
        f"faults_{f.name}", [tt, u], [fault_expression(f.faults, tt, u)], ["t", "u"], ["u_F"]
    )


def leader_expression(leader: Leader, tt, v):
    """``Phi_k(v)`` of (4) as a CasADi column."""
    syms = state_symbols("v", v.shape[0])
    return casadi_vector(leader.dynamics, {sym: v[k] for k, sym in enumerate(syms)} | {t: tt})


def leader_function(leader: Leader, n: int, *, name: str = "") -> ca.Function:
    """``casadi.Function`` ``(t, v) -> dv`` of one leader."""
    tt, v = ca.SX.sym("t"), ca.SX.sym("v", n)
    return ca.Function(
        name or f"leader_{leader.name}", [tt, v], [leader_expression(leader, tt, v)],
        ["t", "v"], ["dv"],
    )  # fmt: skip


def leader_dynamics(scenario: Scenario, k: int) -> ca.Function:
    """Leader ``k`` (0-based): ``leader_<name>(t, v) -> dv = Phi_k(v)`` (eq. (4))."""
    k = _index(scenario, k, "leader")
    return leader_function(scenario.leaders[k], scenario.n_state)


def integrand_function(follower: Follower, n: int, *, name: str = "") -> ca.Function:
    """``casadi.Function`` ``s -> g_i2(s)``, the distributed-delay integrand of (5)."""
    s = ca.SX.sym("s", n)
    syms = state_symbols("s", n)
    g = casadi_vector(follower.plant.integrand(n), {sym: s[k] for k, sym in enumerate(syms)})
    return ca.Function(name or f"integrand_{follower.name}", [s], [g], ["s"], ["g"])


def distributed_integrand(scenario: Scenario, i: int) -> ca.Function:
    """Follower ``i``'s integrand ``integrand_<name>(s) -> g_i2(s)`` of (5)."""
    i = _index(scenario, i, "follower")
    return integrand_function(scenario.followers[i], scenario.n_state)
