"""Closed-loop network model: every plant, leader, observer and adaptive state in one vector.

The fractional solver integrates ``D^alpha y = F(t, y, y_delayed, z)`` with
``y_delayed[j] = y_j(t - d_j(t))`` and ``z[j] = int_{t - tau_j(t)}^t G(y(r))_j dr``.
:func:`build_network` provides ``F`` (``rhs``), its Jacobian in ``y`` (``jac_y``), ``G``
(``g``), ``d`` and ``tau`` (``delay``, ``window``, per component, 0 where a component has no
delay), ``alpha`` and ``y0``, plus an *open* plant model for an external (compiled) controller.

State layout (:class:`Layout`), ``Q`` followers, ``R`` leaders, ``n`` states each, ``r`` rules,
``p = 4 + 2 r n`` adaptive states per follower; all blocks agent-major::

    [0, Qn)                     plants    s_1 .. s_Q            (follower i: [i n, (i+1) n))
    [Qn, (Q+R)n)                leaders   v_1 .. v_R
    [(Q+R)n, (2Q+R)n)           observers Upsilon_1 .. Upsilon_Q (eq. (6))
    [(2Q+R)n, (2Q+R)n + Q p)    adaptive  follower i at (2Q+R)n + i p:
                                  beta, mu, n_hat, m_hat, xi_lower (r n), xi_upper (r n)

``xi_lower``/``xi_upper`` are the ``(r, n)`` matrices row-major, as in
:mod:`fodesign.symbolic.controller`. The first ``(Q+R) n`` entries are the *physical* part
(what :attr:`NetworkModel.rhs_plant` returns), the rest the controller states.

Implementation: one SX :func:`~fodesign.symbolic.controller.controller_law` is mapped over all
followers, and one SX plant Function per distinct follower model (followers that share ``A``,
nonlinearities, uncertainty and faults share it) is mapped over its group; the network is an MX
graph of a handful of map calls, so the build time barely grows with ``Q``. ``expand=True``
inlines it into one SX Function: about the same right-hand-side cost, a Jacobian about 5x
cheaper to evaluate, but a Jacobian build that grows with ``Q`` (about 8 s at Q = 1000).

Open loop (an external, e.g. compiled C, controller with the signature of
:func:`~fodesign.symbolic.controller.follower_controller`), at each evaluation::

    outs = [ctrl[i](**model.controller_args(t, y, i)) for i in range(Q)]
    u = np.concatenate([np.ravel(o["u"]) for o in outs])          # Q n, follower-major
    dy = model.assemble(model.rhs_plant(t, y, y_delayed, z, u), outs)

which equals ``model.rhs(t, y, y_delayed, z)`` when ``ctrl[i]`` is the symbolic controller.
Calling CasADi Functions with numpy arrays costs ~25 us per argument for conversion; a
simulator in a loop should pass ``casadi.DM`` or use ``Function.buffer()``.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from functools import cached_property

import casadi as ca
import numpy as np

from fodesign.scenario.expr import t as t_symbol
from fodesign.scenario.expr import to_casadi
from fodesign.scenario.model import Follower, Scenario
from fodesign.symbolic.agents import integrand_function, leader_function, plant_function
from fodesign.symbolic.controller import (
    Neighbors,
    controller_law,
    in_neighbors,
)

#: Adaptive variables of one follower, in layout order.
ADAPTIVE_VARIABLES = ("beta", "mu", "n_hat", "m_hat", "xi_lower", "xi_upper")


@dataclass(frozen=True)
class Location:
    """What a flat state index is: agent, variable and 1-based component(s)."""

    index: int
    agent: str
    variable: str  # "s", "v", "obs", "beta", "mu", "n_hat", "m_hat", "xi_lower", "xi_upper"
    component: tuple[int, ...]  # () for scalars; (k,) for vectors; (rule, k) for xi, 1-based

    @property
    def name(self) -> str:
        if not self.component:
            return f"{self.agent}.{self.variable}"
        if self.variable in ("xi_lower", "xi_upper"):
            return f"{self.agent}.{self.variable}[{self.component[0]},{self.component[1]}]"
        return f"{self.agent}.{self.variable}{self.component[0]}"


@dataclass(frozen=True)
class Layout:
    """Offsets of every agent and block in the stacked state (module docstring).

    Slices are 0-based Python slices into ``y``; names of components are 1-based
    (``"F1.s2"``, ``"L6.v1"``, ``"F3.obs1"``, ``"F2.beta"``, ``"F5.xi_upper[3,2]"`` = rule 3,
    component 2).
    """

    n_followers: int
    n_leaders: int
    n_state: int
    n_rules: int
    follower_names: tuple[str, ...]
    leader_names: tuple[str, ...]

    @property
    def n_adaptive(self) -> int:
        """Adaptive states per follower: beta, mu, n_hat, m_hat and two ``r x n`` matrices."""
        return 4 + 2 * self.n_rules * self.n_state

    @property
    def plant_offset(self) -> int:
        return 0

    @property
    def leader_offset(self) -> int:
        return self.n_followers * self.n_state

    @property
    def observer_offset(self) -> int:
        return (self.n_followers + self.n_leaders) * self.n_state

    @property
    def adaptive_offset(self) -> int:
        return (2 * self.n_followers + self.n_leaders) * self.n_state

    @property
    def n_physical(self) -> int:
        """Plant and leader states: the length of the open model's output."""
        return self.observer_offset

    @property
    def size(self) -> int:
        return self.adaptive_offset + self.n_followers * self.n_adaptive

    def _check(self, i: int, count: int, kind: str) -> int:
        if isinstance(i, bool) or not isinstance(i, int | np.integer) or not 0 <= i < count:
            raise ValueError(f"{kind} index: expected an integer in [0, {count}), got {i!r}")
        return int(i)

    def plant(self, i: int) -> slice:
        """Follower ``i``'s state ``s_i``."""
        i = self._check(i, self.n_followers, "follower")
        return slice(i * self.n_state, (i + 1) * self.n_state)

    def leader(self, k: int) -> slice:
        """Leader ``k``'s state ``v_k``."""
        k = self._check(k, self.n_leaders, "leader")
        a = self.leader_offset + k * self.n_state
        return slice(a, a + self.n_state)

    def observer(self, i: int) -> slice:
        """Follower ``i``'s observer ``Upsilon_i``."""
        i = self._check(i, self.n_followers, "follower")
        a = self.observer_offset + i * self.n_state
        return slice(a, a + self.n_state)

    def adaptive(self, i: int, variable: str | None = None) -> slice:
        """Follower ``i``'s adaptive block, or one of :data:`ADAPTIVE_VARIABLES` in it."""
        i = self._check(i, self.n_followers, "follower")
        a = self.adaptive_offset + i * self.n_adaptive
        if variable is None:
            return slice(a, a + self.n_adaptive)
        rn = self.n_rules * self.n_state
        sizes = dict(zip(ADAPTIVE_VARIABLES, (1, 1, 1, 1, rn, rn), strict=True))
        if variable not in sizes:
            raise ValueError(
                f"variable: expected one of {list(ADAPTIVE_VARIABLES)}, got {variable!r}"
            )
        for name in ADAPTIVE_VARIABLES:
            if name == variable:
                return slice(a, a + sizes[name])
            a += sizes[name]
        raise AssertionError  # pragma: no cover

    def locate(self, index: int) -> Location:
        """Agent, variable and component of flat index ``index`` (for blow-up messages)."""
        if isinstance(index, bool) or not isinstance(index, int | np.integer):
            raise ValueError(f"index: expected an integer, got {index!r}")
        idx = int(index)
        if not 0 <= idx < self.size:
            raise ValueError(f"index: expected an integer in [0, {self.size}), got {idx}")
        n = self.n_state
        if idx < self.leader_offset:
            return Location(idx, self.follower_names[idx // n], "s", (idx % n + 1,))
        if idx < self.observer_offset:
            m = idx - self.leader_offset
            return Location(idx, self.leader_names[m // n], "v", (m % n + 1,))
        if idx < self.adaptive_offset:
            m = idx - self.observer_offset
            return Location(idx, self.follower_names[m // n], "obs", (m % n + 1,))
        m = idx - self.adaptive_offset
        agent = self.follower_names[m // self.n_adaptive]
        m %= self.n_adaptive
        if m < 4:
            return Location(idx, agent, ADAPTIVE_VARIABLES[m], ())
        m -= 4
        rn = self.n_rules * n
        var = "xi_lower" if m < rn else "xi_upper"
        m %= rn
        return Location(idx, agent, var, (m // n + 1, m % n + 1))

    def name(self, index: int) -> str:
        """Readable name of flat index ``index``, e.g. ``"F2.xi_lower[3,1]"``."""
        return self.locate(index).name

    def names(self) -> tuple[str, ...]:
        """Names of all components, in layout order."""
        return tuple(self.locate(k).name for k in range(self.size))


def layout_of(scenario: Scenario) -> Layout:
    """The :class:`Layout` of ``scenario``'s closed loop."""
    return Layout(
        n_followers=scenario.n_followers,
        n_leaders=scenario.n_leaders,
        n_state=scenario.n_state,
        n_rules=scenario.fuzzy.n_rules,
        follower_names=tuple(f.name for f in scenario.followers),
        leader_names=tuple(ld.name for ld in scenario.leaders),
    )


@dataclass(frozen=True, eq=False)
class NetworkModel:
    """Closed-loop model of a scenario, ready for the fractional solver.

    Attributes
    ----------
    layout : Layout
        Where each agent's states sit in ``y``.
    rhs : casadi.Function
        ``(t, y, y_delayed, z) -> dy``: ``D^alpha y``, all of (4)-(6), (9), (15)-(17).
    rhs_plant : casadi.Function
        Open variant ``(t, y, y_delayed, z, u) -> dy_plant`` with ``u`` the ``Q n`` stacked
        control inputs (follower-major): the first ``layout.n_physical`` entries of ``dy``
        (plants and leaders). See :meth:`controller_args` and :meth:`assemble`.
    g : casadi.Function
        ``y -> G(y)``: ``g_i2(s_i)`` in follower ``i``'s plant slots, 0 elsewhere.
    delay, window : casadi.Function
        ``t -> d(t)`` and ``t -> tau(t)``, length ``N``; ``d_i(t)``, ``tau_i(t)`` in follower
        ``i``'s plant slots, 0 elsewhere (raw expressions: a negative window is the
        simulator's policy, NOTATION 14).
    has_delay, has_window : ndarray of bool
        Components whose delay / window expression is not identically 0.
    alpha : ndarray
        Fractional order per component (followers' observers and adaptive laws use the
        follower's order, NOTATION 7).
    y0 : ndarray
        Initial state: plants, leaders, observers, adaptive initial values.
    neighbors : tuple of Neighbors
        In-neighbours of each follower (the order of ``obs_neighbors`` and ``leaders``).
    faults : bool
        Whether actuator faults are applied.
    """

    layout: Layout
    rhs: ca.Function
    rhs_plant: ca.Function
    g: ca.Function
    delay: ca.Function
    window: ca.Function
    has_delay: np.ndarray
    has_window: np.ndarray
    alpha: np.ndarray
    y0: np.ndarray
    neighbors: tuple[Neighbors, ...]
    faults: bool
    _symbols: tuple = field(repr=False, default=())

    @cached_property
    def jac_y(self) -> ca.Function:
        """``(t, y, y_delayed, z) -> d rhs / d y`` (sparse ``N x N``), built on first use."""
        tt, y, yd, z, dy = self._symbols
        jac = ca.jacobian(dy, y)
        f = ca.Function("network_jac_y", [tt, y, yd, z], [jac], ["t", "y", "y_delayed", "z"],
                        ["jac_y"])  # fmt: skip
        return f.expand() if self.rhs.is_a("SXFunction") else f

    def controller_args(self, t: float, y: np.ndarray, i: int) -> dict[str, np.ndarray]:
        """Inputs of ``follower_controller(scenario, i)`` read from the flat state ``y``.

        Keys are :data:`~fodesign.symbolic.controller.CONTROLLER_INPUTS`.
        """
        lay = self.layout
        y = np.asarray(y, dtype=float).ravel()
        if y.shape != (lay.size,):
            raise ValueError(f"y: expected shape ({lay.size},), got {y.shape}")
        nb = self.neighbors[lay._check(i, lay.n_followers, "follower")]
        args = {
            "s": y[lay.plant(i)],
            "obs": y[lay.observer(i)],
            **{v: y[lay.adaptive(i, v)] for v in ADAPTIVE_VARIABLES},
            "obs_neighbors": np.concatenate([y[lay.observer(j)] for j in nb.followers] or [[]]),
            "leaders": np.concatenate([y[lay.leader(k)] for k in nb.leaders] or [[]]),
            "t": np.array([float(t)]),
        }
        return args

    def assemble(
        self, dy_plant: np.ndarray, outputs: Sequence[Mapping[str, np.ndarray]]
    ) -> np.ndarray:
        """Full ``dy`` from the open plant model and one controller output mapping per follower.

        ``dy = [dy_plant, d_obs_1..d_obs_Q, (d_beta, d_mu, d_n_hat, d_m_hat, d_xi_lower,
        d_xi_upper)_1..Q]``; the same outputs' ``u`` values, stacked, are what ``rhs_plant``
        took as ``u``. Keys as :data:`~fodesign.symbolic.controller.CONTROLLER_OUTPUTS`.
        """
        lay = self.layout
        if len(outputs) != lay.n_followers:
            raise ValueError(
                f"outputs: expected {lay.n_followers} controller outputs, got {len(outputs)}"
            )
        dy = np.empty(lay.size)
        dy[: lay.n_physical] = np.asarray(dy_plant, dtype=float).ravel()
        for i, out in enumerate(outputs):
            dy[lay.observer(i)] = np.asarray(out["d_obs"], dtype=float).ravel()
            for v in ADAPTIVE_VARIABLES:
                dy[lay.adaptive(i, v)] = np.asarray(out[f"d_{v}"], dtype=float).ravel()
        return dy


def _follower_key(f: Follower, faults: bool) -> tuple:
    """Hashable identity of a follower's plant model (sympy expressions hash structurally)."""
    fk = tuple((w.start, w.end, w.effectiveness, w.bias) for w in f.faults) if faults else ()
    return (f.A.shape, f.A.tobytes(), f.g_delayed, f.g_unknown, f.uncertainty, fk)


def _groups(keys: Sequence[tuple]) -> list[tuple[tuple, list[int]]]:
    out: dict[tuple, list[int]] = {}
    for idx, key in enumerate(keys):
        out.setdefault(key, []).append(idx)
    return list(out.items())


def _map_columns(groups, functions, args, total: int):
    """Apply ``functions[g]`` mapped over column groups, restoring the original column order.

    ``args`` are MX arguments: matrices with ``total`` columns are sliced by group, anything
    else (e.g. the scalar ``t``) is broadcast to every call.
    """
    pieces, order = [], []
    for (_, idx), fn in zip(groups, functions, strict=True):
        sub = [a[:, idx] if a.size2() == total and len(idx) < total else a for a in args]
        fmap = fn.map(len(idx)) if len(idx) > 1 else fn
        pieces.append(fmap(*sub))
        order.extend(idx)
    out = ca.horzcat(*pieces)
    if order != list(range(total)):
        out = out[:, [int(j) for j in np.argsort(order)]]
    return out


def _laplacian_blocks(scenario: Scenario, neighbors: Sequence[Neighbors]):
    """Sparse ``Omega_1`` (Q x Q) and ``Omega_2`` (Q x R) of Lemma 6 from the in-neighbours."""
    q, r = scenario.n_followers, scenario.n_leaders
    r1, c1, v1, r2, c2, v2 = [], [], [], [], [], []
    for i, nb in enumerate(neighbors):
        total = sum(nb.follower_weights) + sum(nb.leader_weights)
        if total:
            r1.append(i), c1.append(i), v1.append(total)
        for j, w in zip(nb.followers, nb.follower_weights, strict=True):
            r1.append(i), c1.append(j), v1.append(-w)
        for k, w in zip(nb.leaders, nb.leader_weights, strict=True):
            r2.append(i), c2.append(k), v2.append(-w)
    # DM.triplet keeps each value with its (row, col); DM(Sparsity, values) would not
    om1 = ca.DM.triplet(r1, c1, ca.DM(v1), q, q) if r1 else ca.DM(q, q)
    om2 = ca.DM.triplet(r2, c2, ca.DM(v2), q, r) if r2 else ca.DM(q, r)
    return om1, om2


def _time_vector(exprs: Sequence, tt, layout: Layout):
    """Per-component vector of expressions of ``t`` in the followers' plant slots."""
    cache: dict = {}
    entries = []
    for e in exprs:
        if e not in cache:
            cache[e] = to_casadi(e, {t_symbol: tt})
        entries.extend([cache[e]] * layout.n_state)
    rest = layout.size - len(entries)
    return ca.vertcat(*entries, ca.SX(rest, 1))


def build_network(scenario: Scenario, *, faults: bool = True, expand: bool = False) -> NetworkModel:
    """Assemble the closed-loop model of all agents (eqs. (4)-(7), (9), (15)-(17)).

    Parameters
    ----------
    scenario : Scenario
        Any number of followers, leaders, states and rules.
    faults : bool
        Apply the followers' actuator fault windows (``False``: fault-free comparison).
    expand : bool
        Inline the MX graph into a single SX Function (see the module docstring).

    Returns
    -------
    NetworkModel
    """
    lay = layout_of(scenario)
    q, r, n, nr = lay.n_followers, lay.n_leaders, lay.n_state, lay.n_rules
    p, big = lay.n_adaptive, lay.size
    neighbors = tuple(in_neighbors(scenario, i) for i in range(q))

    tt = ca.MX.sym("t")
    y, yd, z = ca.MX.sym("y", big), ca.MX.sym("y_delayed", big), ca.MX.sym("z", big)
    u_in = ca.MX.sym("u", q * n)

    S = ca.reshape(y[: q * n], n, q)
    V = ca.reshape(y[lay.leader_offset : lay.observer_offset], n, r)
    O = ca.reshape(y[lay.observer_offset : lay.adaptive_offset], n, q)
    P = ca.reshape(y[lay.adaptive_offset :], p, q)
    Sd = ca.reshape(yd[: q * n], n, q)
    Z = ca.reshape(z[: q * n], n, q)

    # observer errors (7)/(13): Ytil = Omega1 x Upsilon + Omega2 x v, here column-wise
    om1, om2 = _laplacian_blocks(scenario, neighbors)
    Ytil = ca.mtimes(O, om1.T) + ca.mtimes(V, om2.T)

    rn = nr * n
    law = controller_law(scenario).map(q) if q > 1 else controller_law(scenario)
    gamma = ca.DM(np.asarray(scenario.controller.gamma, dtype=float).T)
    U, dO, dB, dMu, dN, dM, dXl, dXu = law(
        S, O, P[0, :], P[1, :], P[2, :], P[3, :], P[4 : 4 + rn, :], P[4 + rn :, :], Ytil, gamma
    )

    # plants, grouped by identical models so a group shares one mapped SX Function
    pgroups = _groups([_follower_key(f, faults) for f in scenario.followers])
    pfuns = [
        plant_function(scenario.followers[idx[0]], n, faults=faults, name=f"plant_model{g}")
        for g, (_, idx) in enumerate(pgroups)
    ]
    lgroups = _groups([ld.dynamics for ld in scenario.leaders])
    lfuns = [
        leader_function(scenario.leaders[idx[0]], n, name=f"leader_model{g}")
        for g, (_, idx) in enumerate(lgroups)
    ]
    dV = _map_columns(lgroups, lfuns, [tt, V], r)

    def plants(u_mat):
        return _map_columns(pgroups, pfuns, [tt, S, Sd, Z, u_mat], q)

    dS = plants(U)
    dy = ca.vertcat(
        ca.vec(dS), ca.vec(dV), ca.vec(dO), ca.vec(ca.vertcat(dB, dMu, dN, dM, dXl, dXu))
    )
    dy_open = ca.vertcat(ca.vec(plants(ca.reshape(u_in, n, q))), ca.vec(dV))

    names = ["t", "y", "y_delayed", "z"]
    rhs = ca.Function("network_rhs", [tt, y, yd, z], [dy], names, ["dy"])
    rhs_plant = ca.Function(
        "network_rhs_plant", [tt, y, yd, z, u_in], [dy_open], [*names, "u"], ["dy_plant"]
    )

    # distributed-delay integrands G(y): g_i2 in the plant slots
    igroups = _groups([f.g_distributed for f in scenario.followers])
    ifuns = [
        integrand_function(scenario.followers[idx[0]], n, name=f"integrand_model{g}")
        for g, (_, idx) in enumerate(igroups)
    ]
    G = _map_columns(igroups, ifuns, [S], q)
    g_fun = ca.Function(
        "network_g", [y], [ca.vertcat(ca.vec(G), ca.MX(big - q * n, 1))], ["y"], ["g"]
    )

    ts = ca.SX.sym("t")
    delay = ca.Function(
        "network_delay", [ts], [_time_vector([f.delay for f in scenario.followers], ts, lay)],
        ["t"], ["d"],
    )  # fmt: skip
    window = ca.Function(
        "network_window", [ts], [_time_vector([f.window for f in scenario.followers], ts, lay)],
        ["t"], ["tau"],
    )  # fmt: skip

    has_delay = np.zeros(big, dtype=bool)
    has_window = np.zeros(big, dtype=bool)
    alpha = np.empty(big)
    for i, f in enumerate(scenario.followers):
        has_delay[lay.plant(i)] = f.delay != 0
        has_window[lay.plant(i)] = f.window != 0
        alpha[lay.plant(i)] = f.order
        alpha[lay.observer(i)] = f.order
        alpha[lay.adaptive(i)] = f.order
    for k, ld in enumerate(scenario.leaders):
        alpha[lay.leader(k)] = ld.order

    c = scenario.controller
    adaptive0 = np.concatenate(
        [
            [c.initial_beta, c.initial_mu, c.initial_n_hat, c.initial_m_hat],
            np.full(2 * rn, c.initial_xi),
        ]
    )
    y0 = np.concatenate(
        [*(f.initial for f in scenario.followers), *(ld.initial for ld in scenario.leaders),
         *(f.observer_initial for f in scenario.followers), np.tile(adaptive0, q)]
    )  # fmt: skip
    for a in (alpha, y0, has_delay, has_window):
        a.flags.writeable = False

    if expand:
        rhs, rhs_plant, g_fun = rhs.expand(), rhs_plant.expand(), g_fun.expand()
    return NetworkModel(
        layout=lay, rhs=rhs, rhs_plant=rhs_plant, g=g_fun, delay=delay, window=window,
        has_delay=has_delay, has_window=has_window, alpha=alpha, y0=y0,
        neighbors=neighbors, faults=faults, _symbols=(tt, y, yd, z, dy),
    )  # fmt: skip
