"""The contract of a baseline controller and its closed loop with the scenario's plants.

A baseline (section 5.2: "a classical PID controller and a Type-1 fuzzy logic controller ...
subjected to the same trajectory reference and external disturbance inputs") is a
per-follower law, the same for every follower::

    law(e, x) -> (u, dx),    e = r_i - s_i,   r_i(t) = sum_k xi_ik v_k(t),

with ``xi = -Omega_1^{-1} Omega_2`` the containment weights of Lemma 6 (the reference the
proposed observers (6) converge to, eq. (24), here handed to the baseline directly: it has no
observer), ``x`` the controller's own *integer-order* states (``D^1 x = dx``, the fde solver's
alpha = 1) and ``u`` the commanded input, which goes through the same actuator fault map
``u^F = beta^F u + bias`` (NOTATION 11), delays and uncertainties as the proposed controller.

:func:`baseline_network` builds the closed loop as one CasADi Function, reusing the network's
open plant model ``rhs_plant``; its state is ``[plants, leaders, x_1 .. x_Q]``.
"""

from __future__ import annotations

import hashlib
from collections import OrderedDict
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from functools import cached_property

import casadi as ca
import numpy as np

from fodesign.graph import hull_weights
from fodesign.scenario.model import Scenario
from fodesign.symbolic.network import (
    Layout,
    bind_parameters,
    cached_build,
    formulation,
)


def per_axis(value: object, n: int, field: str, *, positive: bool = False) -> tuple[float, ...]:
    """``n`` gains from a number (every axis) or a sequence of ``n`` numbers, each >= 0
    (> 0 when ``positive``); errors name ``field`` or ``field[k]``."""
    from fodesign.errors import ScenarioError
    from fodesign.options import number

    if isinstance(value, Sequence | np.ndarray) and not isinstance(value, str):
        vals = list(value.ravel()) if isinstance(value, np.ndarray) else list(value)
        if len(vals) != n:
            raise ScenarioError(field, f"expected a number or {n} numbers (one per state "
                                       f"component), got {len(vals)}")  # fmt: skip
        return tuple(number(v, f"{field}[{k}]", lo=0.0, lo_open=positive)
                     for k, v in enumerate(vals))  # fmt: skip
    return (number(value, field, lo=0.0, lo_open=positive),) * n


@dataclass(frozen=True, eq=False)
class Baseline:
    """A reference-tracking controller with integer-order states.

    Attributes
    ----------
    name : str
        ``"pid"``, ``"type1"`` or a user's name (recorded in the trajectory when the Baseline
        object itself is passed to ``simulate``; a registered controller is recorded by its id).
    law : casadi.Function
        ``(e, x) -> (u, dx)`` for one follower: ``e`` (n) the tracking error ``r_i - s_i``,
        ``x`` (m) the controller states; ``u`` (n), ``dx`` (m).
    state_labels : tuple of str
        ``m`` labels of the entries of ``x`` (``"int1"``, ``"filt2"``, ...).
    initial : callable
        ``initial(e0) -> x0`` from the initial tracking error (e.g. a derivative filter
        started at ``e0`` so there is no derivative kick).
    parameters : mapping
        The gains and scalings, for the record (a number, or a list per axis).
    parametric : casadi.Function, optional
        ``(e, x, theta) -> (u, dx)``: ``law`` with its numbers as the input ``theta``, so the
        closed loop takes them as parameters (:mod:`fodesign.symbolic.parameters`) and other
        gains reuse the built and compiled loop. None: ``law`` has its numbers built in.
    theta : ndarray
        The numbers ``law`` fixes in ``parametric`` (empty without ``parametric``).
    """

    name: str
    law: ca.Function
    state_labels: tuple[str, ...]
    initial: Callable[[np.ndarray], np.ndarray]
    parameters: Mapping[str, object] = field(default_factory=dict)
    parametric: ca.Function | None = None
    theta: np.ndarray = field(default_factory=lambda: np.zeros(0))

    @property
    def n_states(self) -> int:
        return len(self.state_labels)


def bind_law(law: ca.Function, theta: np.ndarray, name: str) -> ca.Function:
    """``law(e, x, theta)`` with ``theta`` fixed: the ``(e, x) -> (u, dx)`` of a Baseline."""
    e, x = ca.SX.sym("e", law.size1_in(0)), ca.SX.sym("x", law.size1_in(1))
    return ca.Function(name, [e, x], law(e, x, ca.DM(theta)), ["e", "x"], ["u", "dx"])


@dataclass(frozen=True, eq=False)
class BaselineFormulation:
    """The closed loop of a baseline with its numbers and the network's as ``p`` =
    ``[network p, theta]``: ``rhs(t, y, y_delayed, z, p)``, ``controls(t, y, p)``; built once
    per structure (:func:`baseline_network`)."""

    key: str
    layout: Layout
    size: int
    rhs: ca.Function
    g: ca.Function
    delay: ca.Function
    window: ca.Function
    controls: ca.Function
    has_delay: np.ndarray
    has_window: np.ndarray
    _symbols: tuple = field(repr=False, default=())

    @cached_property
    def jac_y(self) -> ca.Function:
        """``(t, y, y_delayed, z, p) -> d rhs / d y``."""
        tt, y, yd, z, p, dy = self._symbols[:6]
        return ca.Function("baseline_jac_y", [tt, y, yd, z, p], [ca.jacobian(dy, y)],
                           ["t", "y", "y_delayed", "z", "p"], ["jac_y"])  # fmt: skip


@dataclass(frozen=True, eq=False)
class BaselineModel:
    """Closed loop of a baseline with the scenario's plants and leaders, for the fde solver.

    ``rhs(t, y, y_delayed, z) -> dy`` over ``y = [plants, leaders, x_1..x_Q]`` (``size``
    entries); ``g``, ``delay``, ``window``, ``has_delay``, ``has_window``, ``alpha``, ``y0``
    as in :class:`fodesign.symbolic.NetworkModel` (``alpha = 1`` for the controller states);
    ``controls(t, y) -> u`` (Q n, follower-major); ``xi`` the reference weights. ``rhs``,
    ``controls`` and ``jac_y`` are the :class:`BaselineFormulation`'s bound to ``p``.
    """

    formulation: BaselineFormulation
    baseline: Baseline
    p: np.ndarray
    alpha: np.ndarray
    y0: np.ndarray
    xi: np.ndarray

    layout = property(lambda self: self.formulation.layout)
    size = property(lambda self: self.formulation.size)
    g = property(lambda self: self.formulation.g)
    delay = property(lambda self: self.formulation.delay)
    window = property(lambda self: self.formulation.window)
    has_delay = property(lambda self: self.formulation.has_delay)
    has_window = property(lambda self: self.formulation.has_window)

    @cached_property
    def rhs(self) -> ca.Function:
        return bind_parameters(self.formulation.rhs, self.p, "baseline_rhs")

    @cached_property
    def controls(self) -> ca.Function:
        return bind_parameters(self.formulation.controls, self.p, "baseline_controls")

    @cached_property
    def jac_y(self) -> ca.Function:
        """``(t, y, y_delayed, z) -> d rhs / d y``."""
        return bind_parameters(self.formulation.jac_y, self.p, "baseline_jac_y")

    @property
    def state_names(self) -> tuple[str, ...]:
        """Names of the controller-state entries, ``"F1.int1"`` ..., in ``y`` order."""
        return tuple(f"{a}.{lab}" for a in self.layout.follower_names
                     for lab in self.baseline.state_labels)  # fmt: skip

    def locate(self, index: int) -> tuple[str, str, str]:
        """``(agent, variable, name)`` of flat index ``index``."""
        p = self.layout.n_physical
        if index < p:
            loc = self.layout.locate(index)
            return loc.agent, loc.variable, loc.name
        m = self.baseline.n_states
        i, k = divmod(index - p, m)
        return (
            self.layout.follower_names[i],
            self.baseline.state_labels[k],
            self.state_names[index - p],
        )


_CACHE: OrderedDict[str, BaselineFormulation] = OrderedDict()
_LAW_DIGESTS: dict[int, tuple[ca.Function, str]] = {}


def _law_digest(fn: ca.Function) -> str:
    """SHA-256 of a law's serialization, memoised per Function object (laws are cached)."""
    hit = _LAW_DIGESTS.get(id(fn))
    if hit is None or hit[0] is not fn:
        hit = (fn, hashlib.sha256(fn.serialize().encode()).hexdigest())
        _LAW_DIGESTS[id(fn)] = hit
    return hit[1]


def baseline_network(
    scenario: Scenario, baseline: Baseline, *, faults: bool = True
) -> BaselineModel:
    """Closed loop of ``baseline`` on ``scenario``'s plants (4)-(5) and leaders (40).

    The Functions are built once per structure -- the network's
    :func:`~fodesign.symbolic.network.formulation` and the baseline's ``parametric`` law --
    and bound to the scenario's and the baseline's numbers (a bounded LRU per process).

    Parameters
    ----------
    scenario : Scenario
    baseline : Baseline
    faults : bool
        Apply the actuator fault windows, as for the proposed controller.

    Returns
    -------
    BaselineModel
    """
    net = formulation(scenario, faults=faults)
    law = baseline.parametric if baseline.parametric is not None else baseline.law
    theta = np.asarray(baseline.theta if baseline.parametric is not None else (), dtype=float)
    # the network key holds the edges, hence the reference weights xi
    key = hashlib.sha256(repr((net.key, baseline.n_states, _law_digest(law))).encode()).hexdigest()
    form = cached_build(
        _CACHE, key, lambda: _build(scenario, net, law, baseline.n_states, theta.size, key)
    )
    model = net.bind(scenario)
    lay = form.layout
    q, r, n = lay.n_followers, lay.n_leaders, lay.n_state
    p, m = lay.n_physical, baseline.n_states
    xi = hull_weights(scenario)

    def ext(a, fill):
        out = np.concatenate([np.asarray(a)[:p], np.full(q * m, fill, dtype=np.asarray(a).dtype)])
        out.flags.writeable = False
        return out

    y0p = np.asarray(model.y0)[:p]
    S0 = y0p[: q * n].reshape(q, n)
    V0 = y0p[lay.leader_offset : p].reshape(r, n)
    E0 = xi @ V0 - S0
    x0 = np.concatenate([np.asarray(baseline.initial(E0[i]), dtype=float).ravel()
                         for i in range(q)]) if m else np.zeros(0)  # fmt: skip
    y0 = np.concatenate([y0p, x0])
    pv = np.concatenate([model.p, theta])
    for a in (y0, pv):
        a.flags.writeable = False
    return BaselineModel(formulation=form, baseline=baseline, p=pv, alpha=ext(model.alpha, 1.0),
                         y0=y0, xi=xi)  # fmt: skip


def _build(scenario: Scenario, net, law: ca.Function, m: int, n_theta: int,
           key: str) -> BaselineFormulation:  # fmt: skip
    """The baseline's closed-loop Functions with ``p = [network p, theta]``."""
    lay = net.layout
    q, r, n = lay.n_followers, lay.n_leaders, lay.n_state
    p = lay.n_physical
    size = p + q * m
    pad = lay.size - p
    n_net = net.parameters.size
    xi = hull_weights(scenario)

    tt = ca.MX.sym("t")
    y, yd, z = ca.MX.sym("y", size), ca.MX.sym("y_delayed", size), ca.MX.sym("z", size)
    pv = ca.MX.sym("p", n_net + n_theta)

    def full(v):  # the network's open model takes the full proposed-loop layout
        return ca.vertcat(v[:p], ca.DM.zeros(pad, 1))

    S = ca.reshape(y[: q * n], n, q)
    V = ca.reshape(y[lay.leader_offset : p], n, r)
    X = ca.reshape(y[p:], m, q) if m else ca.MX(0, q)
    E = ca.mtimes(V, ca.DM(xi).T) - S  # e_i = r_i - s_i, columns
    fmap = law.map(q) if q > 1 else law
    if law.n_in() == 3:
        U, dX = fmap(E, X, ca.repmat(pv[n_net:], 1, q))
    else:
        U, dX = fmap(E, X)
    dphys = net.rhs_plant(tt, full(y), full(yd), full(z), ca.vec(U), pv[:n_net])
    dy = ca.vertcat(dphys, ca.vec(dX))
    names = ["t", "y", "y_delayed", "z", "p"]
    rhs = ca.Function("baseline_rhs_p", [tt, y, yd, z, pv], [dy], names, ["dy"])
    controls = ca.Function("baseline_controls_p", [tt, y, pv], [ca.vec(U)], ["t", "y", "p"],
                           ["u"])  # fmt: skip

    g = ca.Function("baseline_g", [y], [ca.vertcat(net.g(full(y))[:p], ca.MX(q * m, 1))],
                    ["y"], ["g"])  # fmt: skip
    ts = ca.MX.sym("t")
    delay = ca.Function(
        "baseline_delay", [ts], [ca.vertcat(net.delay(ts)[:p], ca.MX(q * m, 1))], ["t"], ["d"]
    )
    window = ca.Function(
        "baseline_window", [ts], [ca.vertcat(net.window(ts)[:p], ca.MX(q * m, 1))], ["t"], ["tau"]
    )

    def ext(a):
        out = np.concatenate([np.asarray(a)[:p], np.zeros(q * m, dtype=bool)])
        out.flags.writeable = False
        return out

    return BaselineFormulation(
        key=key, layout=lay, size=size, rhs=rhs, g=g, delay=delay, window=window,
        controls=controls, has_delay=ext(net.has_delay), has_window=ext(net.has_window),
        _symbols=(tt, y, yd, z, pv, dy, ca.vec(U), None),
    )  # fmt: skip
