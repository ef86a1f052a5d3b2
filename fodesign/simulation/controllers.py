"""The controllers the simulator runs: one registry of canonical ids, and external callables.

:data:`CONTROLLERS` maps each canonical id to a *loop builder*
``build(scenario, *, faults, method) -> Loop`` (:mod:`fodesign.simulation.loops`); its display
name is what reports print. Registered here:

``"symbolic"`` (display "proposed")
    The paper's controller -- observers (6)-(7), law (9), adaptive laws (15)-(17) -- as the
    network's assembled CasADi right-hand side; the trapezoid gets the CasADi Jacobian.
``"pid"`` ("PID"), ``"type1"`` ("type-1 fuzzy")
    The comparison controllers of section 5.2 (:mod:`fodesign.baselines`), tracking the
    containment reference ``r_i = sum_k xi_ik v_k`` with integer-order states.

A new baseline is one call, e.g.
``CONTROLLERS.register("lqr", baseline_controller(make_lqr), display="LQR")`` with
``make_lqr(scenario) -> Baseline``; the CLI's ``--controller`` choices read the registry.

Besides registered ids, ``simulate(controller=...)`` takes a
:class:`fodesign.baselines.Baseline` object, or ``Q`` per-follower callables with the
named-input interface of :func:`fodesign.symbolic.follower_controller`
(:func:`fodesign.simulation.casadi_controller` wraps a CasADi Function so; compiled C
controllers have it). Wrap them in :class:`Callables` to give the run a name and, when they
implement the paper's law exactly, let the trapezoid use its Jacobian. The simulator never
builds C controllers itself: that is the composition root's job (CLI, report).
"""

from __future__ import annotations

from collections.abc import Callable, Iterator, Sequence
from typing import TYPE_CHECKING, Any

from fodesign.controller_names import COMPILED, PID, PROPOSED, TYPE1
from fodesign.errors import ScenarioError
from fodesign.registry import Registry

if TYPE_CHECKING:
    from fodesign.scenario.model import Scenario
    from fodesign.simulation.loops import Loop

__all__ = ["CONTROLLERS", "Callables", "baseline_controller", "build_loop", "resolve_controller"]

#: Expanding the MX network to SX makes each call ~30% cheaper; its build grows with Q.
EXPAND_UP_TO = 200

LoopBuilder = Callable[..., "Loop"]
#: Canonical controller ids -> loop builders ``build(scenario, *, faults, method) -> Loop``.
CONTROLLERS: Registry[LoopBuilder] = Registry("controller", "controller")


def _network(scenario: Scenario, faults: bool):
    from fodesign.symbolic.network import build_network

    return build_network(scenario, faults=faults, expand=scenario.n_followers <= EXPAND_UP_TO)


def proposed_controller(scenario: Scenario, *, faults: bool, method: str) -> Loop:
    """Loop builder of the paper's controller (eqs. (6)-(9), (15)-(17)), symbolic network."""
    from fodesign.simulation.loops import symbolic_loop

    return symbolic_loop(scenario, _network(scenario, faults), method)


def baseline_controller(factory: Callable[[Scenario], Any]) -> LoopBuilder:
    """Loop builder of a baseline: ``factory(scenario) -> fodesign.baselines.Baseline``."""

    def build(scenario: Scenario, *, faults: bool, method: str) -> Loop:
        from fodesign.simulation.loops import baseline_loop

        return baseline_loop(scenario, factory(scenario), faults, method)

    build.factory = factory  # type: ignore[attr-defined]
    return build


def _pid(scenario: Scenario):
    """The PID of ``scenario.baselines.pid`` (default: section 5.2)."""
    from fodesign.baselines.pid import pid_baseline

    p = scenario.baselines.pid
    return pid_baseline(scenario.n_state, kp=p.kp, ki=p.ki, kd=p.kd, filter_time=p.filter_time,
                        integral_limit=p.integral_limit)  # fmt: skip


def _type1(scenario: Scenario):
    """The type-1 fuzzy controller of ``scenario.baselines.type1`` (default: section 5.2)."""
    from fodesign.baselines.type1 import type1_baseline

    p = scenario.baselines.type1
    return type1_baseline(scenario.n_state, e_scale=p.input_scale, de_scale=p.rate_scale,
                          u_max=p.output_scale, filter_time=p.filter_time)  # fmt: skip


CONTROLLERS.register(
    PROPOSED,
    proposed_controller,
    display="proposed",
    doc="observers (6)-(7), law (9), adaptive laws (15)-(17)",
)
CONTROLLERS.register(
    PID,
    baseline_controller(_pid),
    display="PID",
    doc="classical PID of section 5.2 (K_p 0.8, K_i 0.5, K_d 0.2; scenario baselines.pid)",
)
CONTROLLERS.register(
    TYPE1,
    baseline_controller(_type1),
    display="type-1 fuzzy",
    doc="type-1 Mamdani fuzzy controller of section 5.2 (scenario baselines.type1)",
)


# ----------------------------------------------------------------------------- callables
class Callables(Sequence):
    """``Q`` per-follower controllers, with the name their run is recorded under.

    Parameters
    ----------
    controllers : sequence of callables
        Follower ``i``'s takes the named inputs of :func:`fodesign.symbolic.follower_controller`
        as keyword arguments and returns a mapping of its named outputs.
    name : str
        Recorded as ``Trajectory.controller`` (the CLI records compiled C controllers as
        ``"c"``).
    proposed_law : bool
        The callables implement the paper's law (6)-(7), (9), (15)-(17) exactly (as the
        compiled C controllers do): the trapezoid may then use the symbolic network's Jacobian
        instead of finite differences.
    """

    def __init__(self, controllers: Sequence[Callable], *, name: str = "callables",
                 proposed_law: bool = False) -> None:  # fmt: skip
        if not isinstance(name, str) or not name:
            raise ScenarioError("controller", f"expected a non-empty name, got {name!r}")
        self._items = tuple(controllers)
        self.name = name
        self.proposed_law = bool(proposed_law)

    def __len__(self) -> int:
        return len(self._items)

    def __getitem__(self, k):  # type: ignore[override]
        return self._items[k]

    def __iter__(self) -> Iterator[Callable]:
        return iter(self._items)


def resolve_controller(controller: object, scenario: Scenario) -> tuple[str, Any]:
    """Check ``controller`` before anything is built: ``(name of the run, what to build)``.

    What to build is a registered loop builder, a :class:`Callables` or a Baseline.

    Raises
    ------
    ScenarioError
        ``controller``: an unknown id (the message lists the registered ones), a sequence of
        the wrong length, or anything else.
    """
    from fodesign.baselines.base import Baseline

    q = scenario.n_followers
    if isinstance(controller, str):
        if controller == COMPILED and controller not in CONTROLLERS:
            raise ScenarioError("controller", (
                f"expected one of {CONTROLLERS.names()}, got 'c': compiled controllers are "
                "built by the caller (codegen.compile_controller for each follower) and passed "
                "as a sequence; the CLI does this for --controller c"))  # fmt: skip
        return controller, CONTROLLERS.get(controller)
    if isinstance(controller, Baseline):
        return controller.name, controller
    if isinstance(controller, Sequence) and all(callable(c) for c in controller):
        if len(controller) != q:
            raise ScenarioError(
                "controller", f"expected {q} per-follower callables, got {len(controller)}"
            )
        ctrls = controller if isinstance(controller, Callables) else Callables(controller)
        if scenario.controller.leader_info != "observer":
            # per-follower callables (compiled C) read their own observer and neighbours
            raise ScenarioError("controller.leader_info", (
                f"expected 'observer' for per-follower controllers ({ctrls.name!r}), got "
                f"{scenario.controller.leader_info!r}: ideal leader information runs with the "
                "registered 'symbolic' controller only"))  # fmt: skip
        return ctrls.name, ctrls
    raise ScenarioError(
        "controller",
        f"expected one of {CONTROLLERS.names()}, {q} callables or a Baseline, got "
        f"{type(controller).__name__}",
    )


def build_loop(what: Any, scenario: Scenario, *, faults: bool, method: str) -> Loop:
    """The :class:`Loop` of what :func:`resolve_controller` returned."""
    from fodesign.fde import METHODS
    from fodesign.simulation.casadi_call import jacobian
    from fodesign.simulation.loops import baseline_loop, callable_loop

    if isinstance(what, Callables):
        model = _network(scenario, faults)
        jac = (
            jacobian(model.jac_y, model.layout.size)
            if (what.proposed_law and METHODS[method].needs_jacobian)
            else None
        )
        return callable_loop(scenario, model, list(what), jac)
    if callable(what):  # a registered loop builder
        return what(scenario, faults=faults, method=method)
    return baseline_loop(scenario, what, faults, method)
