"""Switching topologies in the simulator: the Laplacian of (6)-(7), (9) piecewise in time.

A scenario whose ``topology`` lists several modes (:class:`fodesign.scenario.model.TopologySpec`)
is simulated with one loop per mode -- each built exactly as for a fixed graph, from the
scenario with that mode's edges, so the observer (6)-(7) and the law (9) of every follower see
the active graph -- and a right-hand side that calls the active mode's loop at each time.

Switching instants on the grid: the solver evaluates f only at grid times t_m = m·h
(:mod:`fodesign.fde.delay_samples`). The dwell time is rounded to a whole number of steps,
m_d = max(1, round(dwell / h)), so the switches are the grid points t = j·m_d·h and the mode
is a function of the step index, σ(t_m) = seq[m // m_d] with m = round(t_m / h): no switch
falls between two grid points, and rounding t/h removes the float error of t_m. The signal is
right-continuous: the evaluation at a switching instant already uses the new mode. The dwell
actually used is recorded in the trajectory's options (``switching.dwell``).

Sequences: ``periodic`` visits the modes in file order; ``random`` starts in the first mode
and at each switch draws one of the *other* modes uniformly from
``numpy.random.default_rng(seed)`` (so every switch changes the graph), reproducibly.

Plant terms (delays, windows, distributed-delay integrands) do not depend on the graph and are
taken from the first mode's loop, as are the layout, initial state and orders.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import replace
from typing import Any

import numpy as np
from scipy import sparse

from fodesign.errors import ScenarioError
from fodesign.scenario.model import Scenario, SwitchingSpec
from fodesign.simulation.controllers import Callables
from fodesign.simulation.loops import Loop

#: Dwell intervals whose mode the trajectory's record lists (``switching.first_modes``).
RECORDED_INTERVALS = 32

__all__ = ["active_modes", "dwell_steps", "mode_scenarios", "mode_sequence",
           "observer_error_norm", "routed_loop", "schedule"]  # fmt: skip


#: Most steps per dwell interval: beyond any run's steps, and int64-safe for numpy's index
#: arithmetic (``dwell: 1e16`` at h = 1e-3 was 1e19 steps: OverflowError).
MAX_DWELL_STEPS = 2**62


def dwell_steps(dwell: float, step: float) -> int:
    """Steps per dwell interval: ``max(1, round(dwell / step))`` (switches on grid points),
    at most :data:`MAX_DWELL_STEPS` (a dwell longer than any run: the first mode throughout)."""
    if not (math.isfinite(dwell) and dwell > 0 and math.isfinite(step) and step > 0):
        raise ScenarioError(
            "topology.switching.dwell", f"expected dwell > 0 and step > 0, got {dwell!r}, {step!r}"
        )
    q = dwell / step
    return MAX_DWELL_STEPS if q >= MAX_DWELL_STEPS else max(1, int(round(q)))


def mode_sequence(spec: SwitchingSpec, n_modes: int, n_intervals: int) -> np.ndarray:
    """Mode index of each dwell interval 0..n_intervals-1 (interval 0 is the first mode)."""
    if n_modes < 1 or n_intervals < 1:
        raise ValueError(f"n_modes, n_intervals: expected >= 1, got {n_modes}, {n_intervals}")
    if spec.sequence == "periodic" or n_modes == 1:
        return np.arange(n_intervals) % n_modes
    if spec.sequence != "random":
        raise ScenarioError("topology.switching.sequence",
                            f"expected periodic or random, got {spec.sequence!r}")  # fmt: skip
    rng = np.random.default_rng(spec.seed)
    seq = np.zeros(n_intervals, dtype=int)
    for j in range(1, n_intervals):  # one of the other modes: every switch changes the graph
        pick = int(rng.integers(n_modes - 1))
        seq[j] = pick + (pick >= seq[j - 1])
    return seq


def active_modes(t: np.ndarray, step: float, per_dwell: int, seq: np.ndarray) -> np.ndarray:
    """σ(t) at grid times ``t``: ``seq[round(t/step) // per_dwell]`` (last interval held)."""
    m = np.rint(np.asarray(t, dtype=float) / step).astype(np.int64)
    return seq[np.minimum(np.maximum(m, 0) // per_dwell, len(seq) - 1)]


def mode_scenarios(scenario: Scenario) -> tuple[Scenario, ...]:
    """One fixed-graph scenario per mode (its edges; everything else shared)."""
    return tuple(replace(scenario, edges=m.edges, topology=None) for m in scenario.modes)


def routed_loop(build: Callable[..., Loop], what: Any, scenario: Scenario, *, faults: bool,
                method: str, step: float, t_end: float) -> Loop:  # fmt: skip
    """The solver's :class:`Loop`: ``build`` (:func:`~fodesign.simulation.controllers.build_loop`)
    for a fixed graph, else the switching loop over one ``build`` per mode (module docstring:
    instants on the grid, sequences)."""
    spec = scenario.topology
    if spec is None or not spec.switches:
        return build(what, scenario, faults=faults, method=method)
    if isinstance(what, Callables) and len({m.edges for m in spec.modes}) > 1:
        # external controllers (e.g. compiled C) bake one graph's neighbour inputs in
        raise ScenarioError("controller", (
            f"expected a controller that follows the active graph, got {what.name!r} callables "
            f"built for one graph, but the modes {[m.name for m in spec.modes]} differ; use a "
            "registered controller (e.g. symbolic)"))  # fmt: skip
    loops = [build(what, sc, faults=faults, method=method) for sc in mode_scenarios(scenario)]
    per, seq = schedule(spec.switching, len(loops), step=step, t_end=t_end)
    return _switching_loop(loops, scenario, spec.switching, step, per, seq)


def schedule(sw: SwitchingSpec, n_modes: int, *, step: float, t_end: float
             ) -> tuple[int, np.ndarray]:  # fmt: skip
    """``(steps per dwell, mode of each dwell interval)`` covering the grid up to ``t_end``."""
    per = dwell_steps(sw.dwell, step)
    n_steps = int(math.ceil(t_end / step - 1e-9)) + 1
    return per, mode_sequence(sw, n_modes, n_steps // per + 2)


#: Saved rows per sparse product in :func:`observer_error_norm` (bounds its temporary memory).
CHUNK_ROWS = 2048


def observer_error_norm(scenario: Scenario, t: np.ndarray, Y: np.ndarray, *, step: float,
                        t_end: float) -> np.ndarray:  # fmt: skip
    """``||Ytil(t)||`` of (7), (13) with the Laplacian blocks of the mode active at each ``t``.

    Under switching each row uses its own mode's (Ω₁⁽ᵏ⁾, Ω₂⁽ᵏ⁾), on the grid rule of this
    module; a fixed graph is the one-mode case.
    """
    from fodesign.graph import mode_laplacian_blocks
    from fodesign.symbolic.network import layout_of

    lay = layout_of(scenario)
    blocks = mode_laplacian_blocks(scenario)
    if len(blocks) == 1:
        act = np.zeros(len(t), dtype=int)
    else:
        per, seq = schedule(scenario.topology.switching, len(blocks), step=step, t_end=t_end)
        act = active_modes(t, step, per, seq)
    T = Y.shape[0]
    O = Y[:, lay.observer_offset : lay.adaptive_offset].reshape(T, lay.n_followers, lay.n_state)
    V = Y[:, lay.leader_offset : lay.observer_offset].reshape(T, lay.n_leaders, lay.n_state)
    out = np.empty(T)
    q, r, n = lay.n_followers, lay.n_leaders, lay.n_state
    for k in np.unique(act):
        rows = np.flatnonzero(act == k)
        om1, om2 = (sparse.csr_matrix(b) for b in blocks[k])  # O(edges) per row, not O(Q^2)
        for c in range(0, len(rows), CHUNK_ROWS):
            sel = rows[c : c + CHUNK_ROWS]
            m = len(sel)
            o = O[sel].transpose(1, 0, 2).reshape(q, m * n)
            v = V[sel].transpose(1, 0, 2).reshape(r, m * n)
            ytil = (om1 @ o + om2 @ v).reshape(q, m, n)
            out[sel] = np.sqrt((ytil**2).sum(axis=(0, 2)))
    return out


def _switching_loop(loops: list[Loop], scenario: Scenario, sw: SwitchingSpec, step: float,
                    per: int, seq: np.ndarray) -> Loop:  # fmt: skip
    fs = [lp.f for lp in loops]
    last = len(seq) - 1

    def mode(t: float) -> int:
        return int(seq[min(max(int(round(t / step)), 0) // per, last)])

    def f(t, *args):
        return fs[mode(t)](t, *args)

    jac = None
    if all(lp.jac is not None for lp in loops):
        jacs = [lp.jac for lp in loops]

        def jac(t, *args):
            return jacs[mode(t)](t, *args)

    def controls(t: np.ndarray, Y: np.ndarray) -> np.ndarray:
        act = active_modes(t, step, per, seq)
        U = None
        for k in np.unique(act):
            rows = np.flatnonzero(act == k)
            part = loops[k].controls(t[rows], Y[rows])
            if U is None:
                U = np.empty((len(t), *part.shape[1:]))
            U[rows] = part
        return np.empty((0, scenario.n_followers, scenario.n_state)) if U is None else U

    first = loops[0]
    names = [m.name for m in scenario.modes]
    record = {"modes": names, "dwell": per * step, "dwell_requested": sw.dwell,
              "dwell_steps": per, "sequence": sw.sequence, "seed": sw.seed,
              "first_modes": [names[k] for k in seq[:RECORDED_INTERVALS]]}  # fmt: skip
    return replace(first, f=f, jac=jac, controls=controls,
                   record=replace(first.record, switching=record))  # fmt: skip
