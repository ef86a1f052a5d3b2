"""Pieces of the symbolic network that :func:`~fodesign.symbolic.network.build_formulation`
assembles: follower grouping (one mapped Function per group of equal plants), the Laplacian
blocks of Lemma 6 as sparse matrices, delays and windows per component, fractional orders and
the initial state, and the leader information law (9) receives."""

from __future__ import annotations

from collections.abc import Sequence

import casadi as ca
import numpy as np

from fodesign.graph import hull_weights, laplacian_blocks
from fodesign.scenario.expr import t as t_symbol
from fodesign.scenario.expr import to_casadi
from fodesign.scenario.model import Follower, Scenario
from fodesign.scenario.plants import value_key
from fodesign.symbolic.layout import Layout, layout_of
from fodesign.symbolic.parameters import bias_options, numeric_bias

__all__ = ["initial_adaptive"]


def _follower_key(f: Follower, faults: bool) -> tuple:
    """Identity of everything that enters a follower's plant Function: the *whole* plant value
    (:meth:`~fodesign.scenario.plants.Plant.key`, every field), its state size and, when
    applied, the structure of its fault windows (their numbers are ``theta``, a column of
    ``p``). Followers with equal keys share one mapped Function."""
    if not faults:
        return (f.plant.key(), f.n_state, False)

    def form(w):
        return tuple(tuple(None if numeric_bias(b) else b for b in o) for o in bias_options(w))

    biases = tuple((bool(w.options), form(w)) for w in f.faults)
    return (f.plant.key(), f.n_state, True, value_key(biases))


def _groups(keys: Sequence[tuple]) -> list[tuple[tuple, list[int]]]:
    out: dict[tuple, list[int]] = {}
    for idx, key in enumerate(keys):
        out.setdefault(key, []).append(idx)
    return list(out.items())


def _map_columns(groups, functions, args, total: int, per_group=None):
    """Apply ``functions[g]`` mapped over column groups, restoring the original column order.

    ``args`` are MX arguments: matrices with ``total`` columns are sliced by group, anything
    else (e.g. the scalar ``t``) is broadcast to every call; ``per_group[g]`` (optional) is a
    last argument of group ``g`` with one column per member.
    """
    pieces, order = [], []
    for g, ((_, idx), fn) in enumerate(zip(groups, functions, strict=True)):
        sub = [a[:, idx] if a.size2() == total and len(idx) < total else a for a in args]
        if per_group is not None:
            sub.append(per_group[g])
        fmap = fn.map(len(idx)) if len(idx) > 1 else fn
        pieces.append(fmap(*sub))
        order.extend(idx)
    out = ca.horzcat(*pieces)
    if order != list(range(total)):
        out = out[:, [int(j) for j in np.argsort(order)]]
    return out


def _laplacian_blocks(scenario: Scenario):
    """Sparse ``Omega_1`` (Q x Q) and ``Omega_2`` (Q x R) of Lemma 6, from :mod:`fodesign.graph`."""
    return tuple(_sparse_dm(om) for om in laplacian_blocks(scenario))


def _sparse_dm(a: np.ndarray) -> ca.DM:
    # only the nonzeros: the MX products then skip the structural zeros
    rows, cols = np.nonzero(a)
    if not rows.size:
        return ca.DM(*a.shape)
    return ca.DM.triplet(
        [int(r) for r in rows], [int(c) for c in cols], ca.DM(a[rows, cols]), *a.shape
    )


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


def _delays(scenario: Scenario, lay: Layout):
    """``t -> d(t)`` and ``t -> tau(t)`` per component (each follower's plant slots) and the
    components where they are not identically 0, from each plant object."""
    ts = ca.SX.sym("t")
    delays = [f.plant.delay_expression() for f in scenario.followers]
    windows = [f.plant.window_expression() for f in scenario.followers]
    delay = ca.Function("network_delay", [ts], [_time_vector(delays, ts, lay)], ["t"], ["d"])
    window = ca.Function("network_window", [ts], [_time_vector(windows, ts, lay)], ["t"], ["tau"])
    has_delay = np.zeros(lay.size, dtype=bool)
    has_window = np.zeros(lay.size, dtype=bool)
    for i in range(lay.n_followers):
        has_delay[lay.plant(i)] = delays[i] != 0
        has_window[lay.plant(i)] = windows[i] != 0
    for a in (has_delay, has_window):
        a.flags.writeable = False
    return delay, window, has_delay, has_window


def _orders_and_initial(scenario: Scenario, lay: Layout) -> tuple[np.ndarray, np.ndarray]:
    """Fractional order per component (a follower's observer and adaptive laws use its order,
    docs gap 7) and the initial state (adaptive parameters from the controller's values)."""
    alpha = np.empty(lay.size)
    for i, f in enumerate(scenario.followers):
        alpha[lay.plant(i)] = f.order
        alpha[lay.observer(i)] = f.order
        alpha[lay.adaptive(i)] = f.order
    for k, ld in enumerate(scenario.leaders):
        alpha[lay.leader(k)] = ld.order
    y0 = np.concatenate(
        [*(f.initial for f in scenario.followers), *(ld.initial for ld in scenario.leaders),
         *(f.observer_initial for f in scenario.followers),
         initial_adaptive(scenario).ravel()]
    )  # fmt: skip
    for a in (alpha, y0):
        a.flags.writeable = False
    return alpha, y0


def initial_adaptive(scenario: Scenario) -> np.ndarray:
    """Initial adaptive states, shape ``(Q, 4 + 2 r n)``: row ``i`` is follower ``i``'s block
    ``beta, mu, n_hat, m_hat, xi_lower, xi_upper`` (row-major matrices) of the Layout, from
    ``controller.initial`` (a number is every follower's; ``xi`` fills a matrix not given).

    Raises
    ------
    ValueError
        A per-follower array of a hand-built ControllerSpec has the wrong shape.
    """
    lay = layout_of(scenario)
    c = scenario.controller
    q, shape = lay.n_followers, (lay.n_followers, lay.n_rules, lay.n_state)

    def fill(name: str, value, want: tuple[int, ...]) -> np.ndarray:
        if value is None and name.startswith("initial_xi_"):
            value = c.initial_xi
        a = np.asarray(value, dtype=float)
        if a.shape not in ((), want):
            raise ValueError(f"controller.{name}: expected a number or shape {want}, got "
                             f"shape {a.shape}")  # fmt: skip
        return np.broadcast_to(a, want)

    scalars = [fill(f"initial_{v}", getattr(c, f"initial_{v}"), (q,))
               for v in ("beta", "mu", "n_hat", "m_hat")]  # fmt: skip
    mats = [fill(f"initial_{v}", getattr(c, f"initial_{v}"), shape).reshape(q, -1)
            for v in ("xi_lower", "xi_upper")]  # fmt: skip
    return np.concatenate([np.stack(scalars, 1), *mats], axis=1)


def _leader_information(scenario: Scenario, O, V, Ytil):
    """What law (9) gets as ``(Upsilon, Ytil)``: the observers and (7), or, for
    ``leader_info: ideal``, the hull reference ``V xi^T`` (columns ``r_i``) and zeros."""
    if scenario.controller.leader_info == "observer":
        return O, Ytil
    if scenario.controller.leader_info != "ideal":
        raise ValueError(f"controller.leader_info: expected 'observer' or 'ideal', got "
                         f"{scenario.controller.leader_info!r}")  # fmt: skip
    xi = hull_weights(scenario)  # Q x R, rows >= 0 summing to 1 (Lemma 6)
    return ca.mtimes(V, _sparse_dm(xi).T), ca.MX(*Ytil.shape)
