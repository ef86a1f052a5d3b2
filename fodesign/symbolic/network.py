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
followers, and one SX plant Function per distinct follower model (followers whose plant values
are equal in every field and that share their faults share it, :func:`_follower_key`) is
mapped over its group; the network is an MX
graph of a handful of map calls, so the build time barely grows with ``Q``. ``expand=True``
inlines it into one SX Function: about the same right-hand-side cost, a Jacobian about 5x
cheaper to evaluate, but a Jacobian build that grows with ``Q`` (about 8 s at Q = 1000).

Open loop (an external, e.g. compiled C, controller with the signature of
:func:`~fodesign.symbolic.controller.follower_controller`), at each evaluation::

    outs = [ctrl[i](**model.controller_args(t, y, i)) for i in range(Q)]
    u = np.concatenate([np.ravel(o["u"]) for o in outs])          # Q n, follower-major
    dy = model.assemble(model.rhs_plant(t, y, y_delayed, z, u), outs)

which equals ``model.rhs(t, y, y_delayed, z)`` when ``ctrl[i]`` is the symbolic controller.

**Ideal leader information** (``controller.leader_info: ideal``, an ablation of issue 13): the
law (9) of follower ``i`` gets the true containment reference ``r_i = sum_k xi_ik v_k``
(``xi`` = :func:`fodesign.graph.hull_weights`, Lemma 6) in place of ``Upsilon_i``, and the
observer error is ``Ytil := 0``, so the terms ``sgn(Ytil) M`` and ``mu Ytil`` vanish; the
observer states, and with ``leakage`` 0 also ``mu`` and ``M`` (their laws are driven by
``Ytil``), stay at their initial values.
The open model and :meth:`NetworkModel.controller_args` keep the observer interface:
per-follower external controllers cannot run this mode (the simulator refuses them).
Calling CasADi Functions with numpy arrays costs ~25 us per argument for conversion; a
simulator in a loop should pass ``casadi.DM`` or use ``Function.buffer()``.
"""

from __future__ import annotations

import threading
from collections import OrderedDict
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from functools import cached_property

import casadi as ca
import numpy as np

from fodesign.scenario.model import Scenario
from fodesign.symbolic.agents import integrand_function, leader_function, plant_function
from fodesign.symbolic.assembly import (
    _delays,
    _follower_key,
    _groups,
    _laplacian_blocks,
    _leader_information,
    _map_columns,
    _orders_and_initial,
)
from fodesign.symbolic.controller import (
    Neighbors,
    in_neighbors,
    parametric_law,
)
from fodesign.symbolic.layout import ADAPTIVE_VARIABLES, Layout, layout_of
from fodesign.symbolic.parameters import (
    CONTROLLER_CONSTANTS,
    ParameterLayout,
    formulation_key,
    parameter_layout,
)


@dataclass(frozen=True, eq=False)
class Formulation:
    """A scenario's closed loop with its numbers as the parameter vector ``p``
    (:mod:`fodesign.symbolic.parameters`): built once per :attr:`key`, bound to any scenario of
    the same structure by :meth:`bind`.

    Attributes
    ----------
    key : str
        :func:`~fodesign.symbolic.parameters.formulation_key` of the structure.
    parameters : ParameterLayout
        Where each number sits in ``p``.
    rhs : casadi.Function
        ``(t, y, y_delayed, z, p) -> dy``.
    rhs_plant : casadi.Function
        ``(t, y, y_delayed, z, u, p) -> dy_plant`` (the open model).
    controls : casadi.Function
        ``(t, y, p) -> u``.
    g, delay, window, has_delay, has_window, neighbors, faults, layout
        As in :class:`NetworkModel` (no numbers of ``p`` in them).
    """

    key: str
    layout: Layout
    parameters: ParameterLayout
    rhs: ca.Function
    rhs_plant: ca.Function
    controls: ca.Function
    g: ca.Function
    delay: ca.Function
    window: ca.Function
    has_delay: np.ndarray
    has_window: np.ndarray
    neighbors: tuple[Neighbors, ...]
    faults: bool
    _symbols: tuple = field(repr=False, default=())

    @cached_property
    def jac_y(self) -> ca.Function:
        """``(t, y, y_delayed, z, p) -> d rhs / d y`` (sparse ``N x N``), built on first use."""
        tt, y, yd, z, p, dy = self._symbols[:6]
        f = ca.Function("network_jac_y", [tt, y, yd, z, p], [ca.jacobian(dy, y)],
                        ["t", "y", "y_delayed", "z", "p"], ["jac_y"])  # fmt: skip
        return f.expand() if self.rhs.is_a("SXFunction") else f

    def bind(self, scenario: Scenario) -> NetworkModel:
        """The model of ``scenario`` (same structure, :attr:`key`): its ``p``, ``y0``, ``alpha``."""
        alpha, y0 = _orders_and_initial(scenario, self.layout)
        return NetworkModel(formulation=self, p=self.parameters.values(scenario), alpha=alpha,
                            y0=y0)  # fmt: skip


def bind_parameters(fn: ca.Function, p: np.ndarray, name: str) -> ca.Function:
    """``fn`` with its last input ``p`` fixed (the signature of the public API without ``p``);
    an SX Function stays one (its graph copied with ``p`` folded in)."""
    sx = fn.is_a("SXFunction")
    ins = (fn.sx_in() if sx else fn.mx_in())[:-1]
    const = ca.SX(ca.DM(p)) if sx else ca.DM(p)
    return ca.Function(name, ins, fn.call([*ins, const]), fn.name_in()[:-1], fn.name_out())


@dataclass(frozen=True, eq=False)
class NetworkModel:
    """Closed-loop model of a scenario, ready for the fractional solver: a
    :class:`Formulation` bound to the scenario's numbers ``p``.

    Attributes
    ----------
    formulation : Formulation
        The Functions with ``p`` as their last input (shared by every scenario of its key).
    p : ndarray
        The scenario's numbers (:mod:`fodesign.symbolic.parameters`).
    alpha : ndarray
        Fractional order per component (followers' observers and adaptive laws use the
        follower's order, docs gap 7).
    y0 : ndarray
        Initial state: plants, leaders, observers, adaptive initial values.

    The bound Functions (built on first use; the simulator calls the formulation's):

    - ``rhs``: ``(t, y, y_delayed, z) -> dy``, ``D^alpha y``, all of (4)-(6), (9), (15)-(17);
    - ``rhs_plant``: ``(t, y, y_delayed, z, u) -> dy_plant`` with ``u`` the ``Q n`` stacked
      control inputs (follower-major): the first ``layout.n_physical`` entries of ``dy``
      (plants and leaders). See :meth:`controller_args` and :meth:`assemble`;
    - ``controls``: ``(t, y) -> u``, the ``Q n`` stacked inputs of (9);
    - ``jac_y``: ``(t, y, y_delayed, z) -> d rhs / d y``.

    And from the formulation: ``layout``; ``g`` (``y -> G(y)``: ``g_i2(s_i)`` in follower
    ``i``'s plant slots, 0 elsewhere); ``delay``, ``window`` (``t -> d(t)``, ``t -> tau(t)``
    per component, 0 where a component has none; a negative window is the simulator's policy,
    docs gap 14); ``has_delay``, ``has_window``; ``neighbors`` (in-neighbours of each follower,
    the order of ``obs_neighbors`` and ``leaders``); ``faults``.
    """

    formulation: Formulation
    p: np.ndarray
    alpha: np.ndarray
    y0: np.ndarray

    layout = property(lambda self: self.formulation.layout)
    g = property(lambda self: self.formulation.g)
    delay = property(lambda self: self.formulation.delay)
    window = property(lambda self: self.formulation.window)
    has_delay = property(lambda self: self.formulation.has_delay)
    has_window = property(lambda self: self.formulation.has_window)
    neighbors = property(lambda self: self.formulation.neighbors)
    faults = property(lambda self: self.formulation.faults)

    @cached_property
    def rhs(self) -> ca.Function:
        return bind_parameters(self.formulation.rhs, self.p, "network_rhs")

    @cached_property
    def rhs_plant(self) -> ca.Function:
        return bind_parameters(self.formulation.rhs_plant, self.p, "network_rhs_plant")

    @cached_property
    def controls(self) -> ca.Function:
        return bind_parameters(self.formulation.controls, self.p, "network_controls")

    @cached_property
    def jac_y(self) -> ca.Function:
        return bind_parameters(self.formulation.jac_y, self.p, "network_jac_y")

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


#: Formulations kept per process (a campaign worker reuses its models across cases).
FORMULATION_CACHE_SIZE = 8
_FORMULATIONS: OrderedDict[str, Formulation] = OrderedDict()
_LOCK = threading.Lock()
#: How many formulations this process built and how many builds a cached one saved.
BUILD_STATS = {"built": 0, "reused": 0}


def build_network(scenario: Scenario, *, faults: bool = True, expand: bool = False) -> NetworkModel:
    """Assemble the closed-loop model of all agents (eqs. (4)-(7), (9), (15)-(17)).

    The Functions are those of the scenario's :class:`Formulation` (built once per
    :func:`~fodesign.symbolic.parameters.formulation_key` and process, a bounded LRU),
    bound to its numbers: a scenario that differs from an earlier one in numbers only
    (gains, fault values, initial states) rebuilds nothing.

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
    return formulation(scenario, faults=faults, expand=expand).bind(scenario)


def formulation(scenario: Scenario, *, faults: bool = True, expand: bool = False) -> Formulation:
    """The :class:`Formulation` of ``scenario``'s structure, from this process's cache or
    built (:func:`build_formulation`)."""
    key = formulation_key(scenario, faults=faults, extra=("network", bool(expand)))
    return cached_build(
        _FORMULATIONS,
        key,
        lambda: build_formulation(scenario, faults=faults, expand=expand, key=key),
    )


def cached_build(cache: OrderedDict, key: str, build):
    """``cache[key]``, else ``build()`` stored there (an LRU of :data:`FORMULATION_CACHE_SIZE`);
    counted in :data:`BUILD_STATS`. The build runs outside the lock."""
    with _LOCK:
        hit = cache.get(key)
        if hit is not None:
            cache.move_to_end(key)
            BUILD_STATS["reused"] += 1
            return hit
    built = build()
    with _LOCK:
        cache[key] = built
        while len(cache) > FORMULATION_CACHE_SIZE:
            cache.popitem(last=False)
        BUILD_STATS["built"] += 1
    return built


def build_formulation(
    scenario: Scenario, *, faults: bool = True, expand: bool = False, key: str = ""
) -> Formulation:
    """Build the Functions of ``scenario``'s structure with its numbers as ``p`` (no cache)."""
    lay = layout_of(scenario)
    q, r, n, nr = lay.n_followers, lay.n_leaders, lay.n_state, lay.n_rules
    p_len, big = lay.n_adaptive, lay.size
    neighbors = tuple(in_neighbors(scenario, i) for i in range(q))
    par = parameter_layout(scenario, faults=faults)

    tt = ca.MX.sym("t")
    y, yd, z = ca.MX.sym("y", big), ca.MX.sym("y_delayed", big), ca.MX.sym("z", big)
    u_in = ca.MX.sym("u", q * n)
    pv = ca.MX.sym("p", par.size)

    S = ca.reshape(y[: q * n], n, q)
    V = ca.reshape(y[lay.leader_offset : lay.observer_offset], n, r)
    O = ca.reshape(y[lay.observer_offset : lay.adaptive_offset], n, q)
    P = ca.reshape(y[lay.adaptive_offset :], p_len, q)
    Sd = ca.reshape(yd[: q * n], n, q)
    Z = ca.reshape(z[: q * n], n, q)

    # observer errors (7)/(13): Ytil = Omega1 x Upsilon + Omega2 x v, here column-wise
    om1, om2 = _laplacian_blocks(scenario)
    Ytil = ca.mtimes(O, om1.T) + ca.mtimes(V, om2.T)

    rn = nr * n
    law = parametric_law(scenario)
    law = law.map(q) if q > 1 else law
    gamma = ca.reshape(pv[par.gamma], 8, q)  # column i: follower i's gamma1..gamma8
    constants = pv[: len(CONTROLLER_CONSTANTS)]
    ups, ytil = _leader_information(scenario, O, V, Ytil)
    U, dO, dB, dMu, dN, dM, dXl, dXu = law(
        S, ups, P[0, :], P[1, :], P[2, :], P[3, :], P[4 : 4 + rn, :], P[4 + rn :, :], ytil, gamma,
        constants,
    )  # fmt: skip

    # plants, grouped by identical structure so a group shares one mapped SX Function; each
    # follower's fault numbers are its column of theta
    pgroups = _groups([_follower_key(f, faults) for f in scenario.followers])
    pfuns = [
        plant_function(scenario.followers[idx[0]], n, faults=faults, name=f"plant_model{g}",
                       n_theta=len(par.faults[idx[0]]))
        for g, (_, idx) in enumerate(pgroups)
    ]  # fmt: skip
    # one gather per group (not one node per follower: the C would grow with Q)
    theta = [ca.reshape(pv[[j for i in idx for j in par.faults[i]]], len(par.faults[idx[0]]),
                        len(idx)) if par.faults[idx[0]] else ca.MX(0, len(idx))
             for _, idx in pgroups]  # fmt: skip
    lgroups = _groups([ld.dynamics for ld in scenario.leaders])
    lfuns = [
        leader_function(scenario.leaders[idx[0]], n, name=f"leader_model{g}")
        for g, (_, idx) in enumerate(lgroups)
    ]
    dV = _map_columns(lgroups, lfuns, [tt, V], r)

    def plants(u_mat):
        return _map_columns(pgroups, pfuns, [tt, S, Sd, Z, u_mat], q, per_group=theta)

    dS = plants(U)
    dy = ca.vertcat(
        ca.vec(dS), ca.vec(dV), ca.vec(dO), ca.vec(ca.vertcat(dB, dMu, dN, dM, dXl, dXu))
    )
    dy_open = ca.vertcat(ca.vec(plants(ca.reshape(u_in, n, q))), ca.vec(dV))

    names = ["t", "y", "y_delayed", "z"]
    rhs = ca.Function("network_rhs_p", [tt, y, yd, z, pv], [dy], [*names, "p"], ["dy"])
    rhs_plant = ca.Function("network_rhs_plant_p", [tt, y, yd, z, u_in, pv], [dy_open],
                            [*names, "u", "p"], ["dy_plant"])  # fmt: skip

    # distributed-delay integrands G(y): g_i2 in the plant slots
    igroups = _groups([f.plant.integrand(n) for f in scenario.followers])
    ifuns = [
        integrand_function(scenario.followers[idx[0]], n, name=f"integrand_model{g}")
        for g, (_, idx) in enumerate(igroups)
    ]
    G = _map_columns(igroups, ifuns, [S], q)
    g_fun = ca.Function(
        "network_g", [y], [ca.vertcat(ca.vec(G), ca.MX(big - q * n, 1))], ["y"], ["g"]
    )

    delay, window, has_delay, has_window = _delays(scenario, lay)

    controls = ca.Function("network_controls_p", [tt, y, pv], [ca.vec(U)], ["t", "y", "p"],
                           ["u"])  # fmt: skip
    if expand:
        rhs, rhs_plant, g_fun = rhs.expand(), rhs_plant.expand(), g_fun.expand()
        controls = controls.expand()
    return Formulation(
        key=key, layout=lay, parameters=par, rhs=rhs, rhs_plant=rhs_plant, controls=controls,
        g=g_fun, delay=delay, window=window, has_delay=has_delay, has_window=has_window,
        neighbors=neighbors, faults=faults, _symbols=(tt, y, yd, z, pv, dy, ca.vec(U), ytil),
    )  # fmt: skip
