"""Is a leader chaotic? Divergence of nearby trajectories of its fractional dynamics (40).

Method: each start ``v0`` is integrated together with a copy displaced by ``delta0`` (along
(1, ..., 1)/sqrt(n)) by the Caputo solver :func:`fodesign.fde.solve` (explicit ABM). The
finite-time exponent of a start is the least-squares slope of ``ln |v'(t) - v(t)|`` over
``t >= t_fit`` while the separation stays below ``saturation`` (linear regime). The separation
is *not* renormalised: a fractional system remembers its whole history, so a renormalised copy
would not be a trajectory of the system. The largest exponent over the starts estimates the
largest Lyapunov exponent; chaos needs it positive. Where a trajectory ends at an equilibrium
(Newton's method from ``v(T)`` finds a root of ``Phi`` close by, and the trajectory is still
approaching it), Matignon's test on the Jacobian there says whether the equilibrium is
locally asymptotically stable at that order (|arg lambda| > alpha pi / 2).

The same measurement at order 1 (the classical, integer-order system; Lorenz's exponent is
about 0.906) is the positive control: it shows the method detects chaos when there is some.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import casadi as ca
import numpy as np

import lmi
from fodesign.fde import solve
from fodesign.scenario.expr import state_symbols, to_casadi
from fodesign.scenario.model import Scenario

#: Chaos is claimed when the largest finite-time exponent exceeds this (1/s): below it, the
#: fit cannot tell slow growth from the power-law decay of a fractional system.
CHAOS_THRESHOLD = 0.01
#: ... and the largest pair separation must have grown by at least this factor.
MIN_GROWTH = 10.0


@dataclass(frozen=True)
class StartResult:
    """One start: leader, initial state, exponent, separation ratio, end state."""

    leader: str
    initial: tuple[float, ...]
    exponent: float
    fit_window: tuple[float, float]
    ratio: float  # |delta(T)| / delta0
    final: tuple[float, ...]
    equilibrium: bool
    matignon_margin_deg: float | None  # at the equilibrium the trajectory approaches


@dataclass(frozen=True)
class DivergenceResult:
    """Divergence of nearby trajectories at one order."""

    alpha: float
    t_end: float
    step: float
    delta0: float
    starts: tuple[StartResult, ...]
    t: np.ndarray  # (T,) for the figure
    log_separation: np.ndarray  # (T, starts): ln |delta(t)|

    @property
    def largest_exponent(self) -> float:
        return max(s.exponent for s in self.starts)

    @property
    def chaotic(self) -> bool:
        # a positive exponent alone is not divergence: a neutral oscillator's pair separation
        # grows by ~1/alpha and stops (moving's leaders: +0.011/s over 5 s, ratio 1.07)
        return (
            self.largest_exponent > CHAOS_THRESHOLD
            and max(s.ratio for s in self.starts) >= MIN_GROWTH
        )


def _leader_function(scenario: Scenario, k: int) -> ca.Function:
    n = scenario.n_state
    x = ca.SX.sym("v", n)
    sym = state_symbols("v", n)
    mapping = {s: x[j] for j, s in enumerate(sym)}
    rhs = ca.vertcat(*[to_casadi(e, mapping) for e in scenario.leaders[k].dynamics])
    return ca.Function(f"phi{k}", [x], [rhs, ca.jacobian(rhs, x)])


def _nearby_equilibrium(fun: ca.Function, v: np.ndarray, *, rel: float = 0.05) -> np.ndarray | None:
    """Newton's method on ``Phi = 0`` from ``v``; the root if it lies within ``rel (1 + |v|)``."""
    x = np.asarray(v, dtype=float).copy()
    for _ in range(50):
        phi, jac = (np.asarray(a) for a in fun(x))
        phi = phi.ravel()
        if np.linalg.norm(phi) <= 1e-12 * (1.0 + np.linalg.norm(x)):
            break
        try:
            x = x - np.linalg.solve(jac, phi)
        except np.linalg.LinAlgError:
            return None
    else:
        return None
    if not np.all(np.isfinite(x)) or np.linalg.norm(x - v) > rel * (1.0 + np.linalg.norm(v)):
        return None
    return x


def leader_starts(
    scenario: Scenario, *, extra: int = 2, seed: int = 0
) -> list[tuple[int, np.ndarray]]:
    """Each leader's own initial state, then ``extra`` seeded starts near it.

    The extra starts are ``v0 + U(-w, w)`` per component with ``w = 1 + max|v0|``, so they probe
    the same region of the state space at the scenario's own scale.
    """
    rng = np.random.default_rng(seed)
    out = []
    for k, ld in enumerate(scenario.leaders):
        v0 = np.asarray(ld.initial, dtype=float)
        out.append((k, v0))
        w = 1.0 + float(np.max(np.abs(v0)))
        for _ in range(extra):
            out.append((k, v0 + rng.uniform(-w, w, size=v0.shape)))
    return out


def _start_result(
    leader: str,
    v0: np.ndarray,
    fun: ca.Function,
    order: float,
    t: np.ndarray,
    traj: np.ndarray,
    sep: np.ndarray,
    logsep: np.ndarray,
    *,
    t_fit: float,
    delta0: float,
) -> StartResult:
    """Exponent (LSQ slope of ln|delta| in the linear regime) and end state of one start."""
    scale = 1.0 + float(np.max(np.abs(traj)))
    sat = 1e-3 * scale
    ok = (t >= min(t_fit, t[-1] / 2)) & np.isfinite(logsep)
    # linear regime: up to the first time the separation reaches saturation
    over = np.nonzero(ok & (sep >= sat))[0]
    if over.size:
        ok &= np.arange(len(t)) < over[0]
    tt, ll = t[ok], logsep[ok]
    slope = float(np.polyfit(tt, ll, 1)[0]) if tt.size >= 10 else float("nan")
    vT = traj[-1]
    star = _nearby_equilibrium(fun, vT)
    # an equilibrium the trajectory is still approaching at T (fractional convergence is
    # algebraic, so v(T) is near but not at it)
    eq = star is not None and bool(
        np.linalg.norm(vT - star) < np.linalg.norm(traj[len(t) // 2] - star)
    )
    margin = None
    if eq:
        mr = lmi.matignon(np.asarray(fun(star)[1]), alpha=order)
        margin = float(math.degrees(mr.min_margin))
    return StartResult(
        leader=leader, initial=tuple(map(float, v0)), exponent=slope,
        fit_window=(float(tt[0]), float(tt[-1])) if tt.size else (math.nan, math.nan),
        ratio=float(sep[-1] / delta0), final=tuple(map(float, vT)), equilibrium=eq,
        matignon_margin_deg=margin,
    )  # fmt: skip


def leader_divergence(
    scenario: Scenario,
    *,
    alpha: float | None = None,
    t_end: float = 50.0,
    step: float = 1e-3,
    delta0: float = 1e-8,
    extra: int = 2,
    t_fit: float = 1.0,
    seed: int = 0,
) -> DivergenceResult:
    """Finite-time divergence exponents of the leaders' dynamics (module docstring).

    Parameters
    ----------
    scenario : Scenario
    alpha : float, optional
        Order (default: each leader's own, 0.85 in the paper's (40)); 1 gives the integer-order
        system.
    t_end, step : float
        Horizon and step of the solver.
    delta0 : float
        Initial separation of each pair.
    extra : int
        Seeded starts per leader besides its own initial state (:func:`leader_starts`).
    t_fit : float
        Start of the fit window (skips the first transient of the separation).
    seed : int
    """
    n = scenario.n_state
    starts = leader_starts(scenario, extra=extra, seed=seed)
    funs = [_leader_function(scenario, k) for k in range(scenario.n_leaders)]
    p = len(starts)
    X = ca.SX.sym("X", 2 * p * n)
    parts = []
    for m, (k, _) in enumerate(starts):
        for c in range(2):
            lo = (2 * m + c) * n
            parts.append(funs[k](X[lo : lo + n])[0])
    F = ca.Function("pairs", [X], [ca.vertcat(*parts)])
    y0 = np.concatenate([np.concatenate([v0, v0 + delta0 / math.sqrt(n)]) for _, v0 in starts])
    orders = [scenario.leaders[k].order if alpha is None else alpha for k, _ in starts]
    al = np.repeat(np.asarray(orders, dtype=float), 2 * n)

    def f(t, y):
        return np.asarray(F(y)).ravel()

    sol = solve(f, y0, al, t_end, step, bound=1e12)
    Y = sol.y.reshape(len(sol.t), p, 2, n)
    sep = np.linalg.norm(Y[:, :, 1] - Y[:, :, 0], axis=-1)
    with np.errstate(divide="ignore"):
        logsep = np.log(np.where(sep > 0, sep, np.nan))
    results = [
        _start_result(scenario.leaders[k].name, v0, funs[k], orders[m], sol.t, Y[:, m, 0],
                      sep[:, m], logsep[:, m], t_fit=t_fit, delta0=delta0)
        for m, (k, v0) in enumerate(starts)
    ]  # fmt: skip
    return DivergenceResult(alpha=float(orders[0]) if alpha is None else float(alpha),
                            t_end=float(sol.t[-1]), step=step, delta0=delta0,
                            starts=tuple(results), t=sol.t, log_separation=logsep)  # fmt: skip
