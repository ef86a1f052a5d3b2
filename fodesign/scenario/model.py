"""Typed, immutable scenario values (a whole design problem of the paper's section 3).

Arrays are stored read-only; expressions are sympy expressions in the canonical symbols of
:mod:`fodesign.scenario.expr` (``t``, ``s1..sn`` for followers, ``v1..vn`` for leaders), with
the scenario's named parameters already substituted.
"""

from __future__ import annotations

import hashlib
from dataclasses import dataclass, field

import numpy as np
import sympy as sp


def frozen_array(x, dtype=float) -> np.ndarray:
    """A read-only copy of ``x``."""
    a = np.array(x, dtype=dtype)
    a.flags.writeable = False
    return a


@dataclass(frozen=True, eq=False)
class FaultWindow:
    """Actuator fault active on ``start <= t <= end``: ``u^F = effectiveness*u + bias(t)``.

    Several active windows compose: effectiveness factors multiply, biases add.
    """

    start: float
    end: float
    effectiveness: float
    bias: tuple[sp.Expr, ...]


@dataclass(frozen=True, eq=False)
class Leader:
    """Leader ``D^alpha v = Phi(v)`` (eq. (4), second line)."""

    name: str
    order: float
    dynamics: tuple[sp.Expr, ...]
    initial: np.ndarray


@dataclass(frozen=True, eq=False)
class Follower:
    """Follower plant of eqs. (4)-(5).

    ``D^alpha s = A s + g_delayed(s(t-d(t))) + int_{t-tau(t)}^t g_distributed(s(r)) dr
    + g_unknown(s) + u^F + uncertainty(t, s)``.
    ``g_delayed`` is written in ``s1..sn`` standing for the delayed state (and may use ``t``).
    """

    name: str
    order: float
    A: np.ndarray
    g_delayed: tuple[sp.Expr, ...]
    g_distributed: tuple[sp.Expr, ...]
    g_unknown: tuple[sp.Expr, ...]
    uncertainty: tuple[sp.Expr, ...]
    delay: sp.Expr
    window: sp.Expr
    initial: np.ndarray
    observer_initial: np.ndarray
    faults: tuple[FaultWindow, ...]


@dataclass(frozen=True, eq=False)
class FuzzySpec:
    """Gaussian IT2 antecedent sets (eq. (10)) and the rule base (NOTATION items 3-6).

    Arrays have shape ``(n_state, n_sets)``: set ``j`` of component ``k``.
    ``rule_base`` is ``"paired"`` (rule j uses set j of every component) or ``"grid"``.
    """

    rule_base: str
    q: float
    lower_centers: np.ndarray
    lower_spreads: np.ndarray
    upper_centers: np.ndarray
    upper_spreads: np.ndarray

    @property
    def n_sets(self) -> int:
        return int(self.lower_centers.shape[1])

    @property
    def n_rules(self) -> int:
        n, r = self.lower_centers.shape
        return r if self.rule_base == "paired" else r**n


@dataclass(frozen=True, eq=False)
class ControllerSpec:
    """Controller (9), observer (6) and adaptive-law (15)-(17) constants, one value per follower.

    ``gamma`` has shape ``(Q, 8)`` (gamma1..gamma8), ``kappa`` ``(Q, 5)``; ``eps1``, ``eps2``
    shape ``(Q,)``. ``sign`` is ``"tanh"`` (tanh(k x)) or ``"sat"`` (boundary layer of width
    1/k). ``leakage`` is the sigma-modification rate (0 = off, as in the paper).
    """

    gamma: np.ndarray
    kappa: np.ndarray
    eps1: np.ndarray
    eps2: np.ndarray
    sign: str
    sign_k: float
    projection_bound: float
    projection_tolerance: float
    leakage: float
    initial_beta: float
    initial_mu: float
    initial_n_hat: float
    initial_m_hat: float
    initial_xi: float


@dataclass(frozen=True, eq=False)
class SimulationSpec:
    """Horizon, step and solver options for the fractional simulator."""

    t_end: float
    step: float
    method: str
    correctors: int
    window_policy: str
    blowup_bound: float


@dataclass(frozen=True, eq=False)
class Scenario:
    """A complete design problem: agents, topology, fuzzy system, constants, bounds."""

    name: str
    description: str
    n_state: int
    leaders: tuple[Leader, ...]
    followers: tuple[Follower, ...]
    edges: tuple[tuple[str, str, float], ...]
    fuzzy: FuzzySpec
    controller: ControllerSpec
    state_box: np.ndarray
    simulation: SimulationSpec
    source: str = field(repr=False, default="")

    @property
    def n_followers(self) -> int:
        return len(self.followers)

    @property
    def n_leaders(self) -> int:
        return len(self.leaders)

    @property
    def node_names(self) -> list[str]:
        return [a.name for a in self.followers] + [a.name for a in self.leaders]

    @property
    def hash(self) -> str:
        """SHA-256 of the scenario's source text (identifies a formulation)."""
        return hashlib.sha256(self.source.encode()).hexdigest()
