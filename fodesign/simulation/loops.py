"""Closed loops ready for the solver: the right-hand side and its companions, per controller kind.

A :class:`Loop` is what :func:`fodesign.fde.solve` needs (``f``, ``jac``, ``delay``,
``window``, ``g``, ``alpha``, ``y0``) plus how to recompute the commanded ``u`` of (9) at saved
states and how to name a state. Three builders:

:func:`symbolic_loop`
    The proposed controller -- observers (6)-(7), law (9), adaptive laws (15)-(17) -- as the
    network's assembled CasADi right-hand side (one buffered call per evaluation).
:func:`callable_loop`
    ``Q`` per-follower callables with the named-input interface of
    :func:`fodesign.symbolic.follower_controller` (e.g. compiled C controllers, through the flat
    fast path of :mod:`fodesign.simulation.flat` when they offer it).
:func:`baseline_loop`
    A reference-tracking :class:`fodesign.baselines.Baseline` (section 5.2).
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from fodesign.fde import METHODS
from fodesign.scenario.model import Scenario
from fodesign.simulation.casadi_call import (
    Buffered,
    jacobian,
    map_rows,
    time_function,
    vector_function,
)
from fodesign.simulation.flat import flat_controllers
from fodesign.symbolic.emitted import emitted_size, rhs_emit
from fodesign.symbolic.network import ADAPTIVE_VARIABLES, NetworkModel, formulation

__all__ = ["Loop", "LoopRecord", "baseline_loop", "callable_loop", "symbolic_loop"]


@dataclass(frozen=True)
class LoopRecord:
    """What a loop adds to its run's record (:class:`~fodesign.simulation.TrajectoryOptions`).

    ``baseline`` and ``baseline_parameters``: a baseline's name and gains (None for the
    proposed law); ``switching``: the record of a run over several topologies
    (:mod:`fodesign.simulation.switching`); ``extra``: options of a loop made outside
    fodesign, recorded in its order.
    """

    baseline: str | None = None
    baseline_parameters: Mapping[str, Any] | None = None
    switching: Mapping[str, Any] | None = None
    extra: Mapping[str, Any] = field(default_factory=dict)

    def as_options(self) -> dict[str, Any]:
        """The entries for the driver's options: the ones that apply, then ``extra``."""
        out = {k: v for k, v in (("baseline", self.baseline),
                                 ("baseline_parameters", self.baseline_parameters),
                                 ("switching", self.switching)) if v is not None}  # fmt: skip
        return out | dict(self.extra)


@dataclass(frozen=True, eq=False)
class Loop:
    """Right-hand side and its companions, ready for :func:`fodesign.fde.solve`.

    ``controls(t (T,), Y (T, dim)) -> (T, Q, n)``; ``locate(index) -> (agent, variable,
    name)``; ``state_names`` the controller-state columns of a baseline (empty for the proposed
    loop, whose layout is the network's); ``model`` the network model when it was built;
    ``record`` what the loop adds to the trajectory's record (:class:`LoopRecord`).
    """

    f: Callable
    jac: Callable | None
    delay: Callable | None
    window: Callable | None
    g: Callable | None
    alpha: np.ndarray
    y0: np.ndarray
    n_physical: int
    controls: Callable[[np.ndarray, np.ndarray], np.ndarray]
    locate: Callable[[int], tuple[str, str, str]]
    state_names: tuple[str, ...] = ()
    model: NetworkModel | None = None
    record: LoopRecord = field(default_factory=LoopRecord)
    #: ``() -> (casadi Function (t, y, p) -> u, p, Q, n)`` of ``controls``, for a compiled
    #: evaluation on the saved rows of a compiled run (None: ``controls`` only).
    controls_function: Callable[[], tuple] | None = None
    #: Whether ``||Ytil||`` after the ``Q n`` inputs u of the emitted rows of a compiled run
    #: (``Solution.emitted``, :func:`fodesign.symbolic.emitted.rhs_emit`) is the observer
    #: error of the run (the proposed law with ``leader_info: observer``).
    emits_observer_error: bool = False

    def emitted_parts(self, E: np.ndarray, q: int, n: int):
        """``(U (T, q, n), ||Ytil|| (T,) or None)`` of the emitted rows ``E`` (T, k)."""
        U = E[:, : q * n].reshape(len(E), q, n)
        return U, (E[:, q * n] if self.emits_observer_error else None)

    def controls_fast(self, t: np.ndarray, Y: np.ndarray, *, compiled: bool) -> np.ndarray:
        """``controls(t, Y)``, compiled to C when ``compiled`` and :attr:`controls_function`
        is known (the run's own loop was compiled, so a compiler works; cached per
        formulation), else :attr:`controls`."""
        if compiled and self.controls_function is not None and len(t):
            from fodesign.fde.compiled_build import row_function

            fn, p, q, n = self.controls_function()
            return row_function(fn, p)(t, Y).reshape(len(t), q, n)
        return self.controls(t, Y)


def _network_companions(model: NetworkModel):
    delay = time_function(model.delay, model.has_delay)
    window = time_function(model.window, model.has_window)
    g = vector_function(model.g) if window is not None else None
    return delay, window, g


def _locator(model: NetworkModel) -> Callable[[int], tuple[str, str, str]]:
    def locate(index: int) -> tuple[str, str, str]:
        loc = model.layout.locate(index)
        return loc.agent, loc.variable, loc.name

    return locate


def _gather(model: NetworkModel, t: np.ndarray, Y: np.ndarray, i: int) -> dict[str, np.ndarray]:
    """Follower ``i``'s controller inputs at every saved row (T, size) of ``Y``."""
    lay = model.layout
    nb = model.neighbors[i]
    empty = np.zeros((len(Y), 0))
    return {
        "s": Y[:, lay.plant(i)], "obs": Y[:, lay.observer(i)],
        **{v: Y[:, lay.adaptive(i, v)] for v in ADAPTIVE_VARIABLES},
        "obs_neighbors": np.concatenate([Y[:, lay.observer(j)] for j in nb.followers] or [empty],
                                        axis=1),
        "leaders": np.concatenate([Y[:, lay.leader(k)] for k in nb.leaders] or [empty], axis=1),
        "t": t[:, None],
    }  # fmt: skip


def _proposed_controls(scenario: Scenario, model: NetworkModel, callables=None):
    """``(t, Y) -> U`` of (9) over saved states: symbolic law mapped over T, or a loop."""
    lay = model.layout
    q, n = lay.n_followers, lay.n_state

    if callables is None:

        def controls_mapped(t: np.ndarray, Y: np.ndarray) -> np.ndarray:
            # the network's mapped law (9): one call per block of rows, not Q per row
            U = map_rows(model.formulation.controls, [np.asarray(t, dtype=float)[:, None], Y],
                         fixed=[model.p])  # fmt: skip
            return U.reshape(len(t), q, n)

        return controls_mapped

    def controls_loop(t: np.ndarray, Y: np.ndarray) -> np.ndarray:
        U = np.empty((len(t), q, n))
        for i, ctrl in enumerate(callables):
            cols = _gather(model, t, Y, i)
            for m in range(len(t)):
                out = ctrl(**{k: v[m] for k, v in cols.items()})
                U[m, i, :] = np.asarray(out["u"], dtype=float).ravel()
        return U

    return controls_loop


class _RhsCall:
    """``f(t, y, yd=y, z=0)`` of a buffered ``(t, y, y_delayed, z, p) -> dy`` Function with the
    parameters ``p`` set once, as a fresh array; writes the inputs straight into its buffers
    (the solver calls it twice per step).

    ``casadi_function`` / ``casadi_params`` / ``casadi_emit`` are what the compiled loop takes
    (:mod:`fodesign.fde.compiled_build`): the formulation's Function, the same for any
    numbers -- ``compiled()`` when given (the MX graph of mapped per-agent Functions, whose C
    does not grow with the network, with the emitted output ``e`` of ``rhs_emit`` second),
    else the buffered one. ``compiled`` is called only if the solver compiles.
    """

    def __init__(self, rhs: Buffered, p: np.ndarray, compiled: Callable | None = None,
                 emit: int = 0) -> None:  # fmt: skip
        self.buffered = rhs  # the buffers must outlive the trigger
        self._a = rhs.args
        self._a[4][:] = p
        self._trigger, self._out = rhs.trigger, rhs.res[0]
        self._compiled = compiled
        self.casadi_params = np.array(p, dtype=float)
        #: entries of ``compiled()``'s second output, which the compiled loop emits at the
        #: stored steps (0: none)
        self.casadi_emit = emit if compiled is not None else 0

    def __call__(self, t, y, yd=None, z=None):
        a_t, a_y, a_yd, a_z, _ = self._a
        a_t[0] = t
        a_y[:] = y
        a_yd[:] = y if yd is None else yd
        a_z[:] = 0.0 if z is None else z
        self._trigger()
        return self._out.copy()

    @property
    def casadi_function(self):
        return self.buffered.fn if self._compiled is None else self._compiled()


def symbolic_loop(scenario: Scenario, model: NetworkModel, method: str) -> Loop:
    """The proposed controller's loop from the network's assembled right-hand side."""

    def compiled():
        # the MX formulation (mapped per-agent Functions; built once per process), emitting
        # u and ||Ytil|| from the loop's last evaluation of each stored step
        return rhs_emit(formulation(scenario, faults=model.faults, expand=False))

    observer = scenario.controller.leader_info == "observer"
    f = _RhsCall(Buffered(model.formulation.rhs), model.p, compiled,
                 emit=emitted_size(model.formulation))  # fmt: skip
    delay, window, g = _network_companions(model)
    jac = jacobian(model.jac_y, model.layout.size) if METHODS[method].needs_jacobian else None
    return Loop(f=f, jac=jac, delay=delay, window=window, g=g, alpha=np.asarray(model.alpha),
                y0=np.asarray(model.y0), n_physical=model.layout.n_physical,
                controls=_proposed_controls(scenario, model), locate=_locator(model),
                model=model, controls_function=lambda: (
                    formulation(scenario, faults=model.faults, expand=False).controls, model.p,
                    model.layout.n_followers, model.layout.n_state),
                emits_observer_error=observer)  # fmt: skip


def callable_loop(scenario: Scenario, model: NetworkModel, callables: Sequence[Callable],
                  jac: Callable | None) -> Loop:  # fmt: skip
    """``Q`` per-follower callables on the network's open plant model ``rhs_plant``.

    ``jac``: the closed loop's Jacobian when known (None: the trapezoid's finite differences).
    """
    lay = model.layout
    plant = Buffered(model.rhs_plant)
    rng = range(lay.n_followers)
    flat = flat_controllers(model, callables)

    def f(t, y, yd=None, z=None):
        if yd is None:
            yd = y
        outs = [callables[i](**model.controller_args(t, y, i)) for i in rng]
        u = np.concatenate([np.asarray(o["u"], dtype=float).ravel() for o in outs])
        return model.assemble(plant(t, y, yd, 0.0 if z is None else z, u)[0], outs)

    def f_flat(t, y, yd=None, z=None):
        # the same entries as f, read and written through index arrays (simulation.flat)
        if yd is None:
            yd = y
        flat.evaluate(t, y)
        dy = np.empty(lay.size)
        dy[: lay.n_physical] = plant(t, y, yd, 0.0 if z is None else z, flat.u())[0]
        flat.states_into(dy)
        return dy

    delay, window, g = _network_companions(model)
    controls = _proposed_controls(scenario, model, callables) if flat is None else flat.controls
    return Loop(f=f if flat is None else f_flat, jac=jac, delay=delay, window=window, g=g,
                alpha=np.asarray(model.alpha), y0=np.asarray(model.y0),
                n_physical=lay.n_physical, controls=controls, locate=_locator(model),
                model=model)  # fmt: skip


def baseline_loop(scenario: Scenario, baseline, faults: bool, method: str) -> Loop:
    """A :class:`fodesign.baselines.Baseline` on the scenario's plants and leaders."""
    from fodesign.baselines.base import baseline_network

    bm = baseline_network(scenario, baseline, faults=faults)
    f = _RhsCall(Buffered(bm.formulation.rhs), bm.p, lambda: rhs_emit(bm.formulation),
                 emit=emitted_size(bm.formulation))  # fmt: skip
    delay = time_function(bm.delay, bm.has_delay)
    window = time_function(bm.window, bm.has_window)
    g = vector_function(bm.g) if window is not None else None
    jac = jacobian(bm.jac_y, bm.size) if METHODS[method].needs_jacobian else None

    def controls(t: np.ndarray, Y: np.ndarray) -> np.ndarray:
        lay = bm.layout
        U = map_rows(bm.formulation.controls, [t[:, None], Y], fixed=[bm.p])
        return U.reshape(len(t), lay.n_followers, lay.n_state)

    return Loop(f=f, jac=jac, delay=delay, window=window, g=g, alpha=bm.alpha, y0=bm.y0,
                n_physical=bm.layout.n_physical, controls=controls, locate=bm.locate,
                state_names=bm.state_names,
                record=LoopRecord(baseline=baseline.name,
                                  baseline_parameters=dict(baseline.parameters)),
                controls_function=lambda: (bm.formulation.controls, bm.p,
                                           bm.layout.n_followers, bm.layout.n_state))  # fmt: skip
