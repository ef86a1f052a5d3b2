"""Typed, immutable scenario values (a whole design problem of the paper's section 3).

Arrays are stored read-only; expressions are sympy expressions in the canonical symbols of
:mod:`fodesign.scenario.expr` (``t``, ``s1..sn`` for followers, ``v1..vn`` for leaders), with
the scenario's named parameters already substituted.
"""

from __future__ import annotations

import hashlib
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np
import sympy as sp

from fodesign.scenario.baselines import BaselinesSpec

if TYPE_CHECKING:  # plants import this module; the type is for readers only
    from fodesign.scenario.plants import Plant


@dataclass(frozen=True, eq=False)
class FaultWindow:
    """Actuator fault active on ``start <= t <= end``: ``u^F = effectiveness*u + bias(t)``.

    Several active windows compose: effectiveness factors multiply, biases add.

    ``options`` (empty unless the file wrote ``bias: {one_of: [...], pick: k}``): biases of
    possibly different forms of which ``bias`` is the ``pick``-th. The options are structure
    and ``pick`` a number, so cases that pick different forms share one formulation
    (:mod:`fodesign.symbolic.parameters`).
    """

    start: float
    end: float
    effectiveness: float
    bias: tuple[sp.Expr, ...]
    options: tuple[tuple[sp.Expr, ...], ...] = ()
    pick: int = 0

    def __post_init__(self) -> None:
        if self.options and not (
            0 <= self.pick < len(self.options) and self.options[self.pick] == self.bias
        ):
            raise ValueError(f"pick: expected the index of bias among the {len(self.options)} "
                             f"options, got {self.pick}")  # fmt: skip


@dataclass(frozen=True, eq=False)
class Leader:
    """Leader ``D^alpha v = Phi(v)`` (eq. (4), second line)."""

    name: str
    order: float
    dynamics: tuple[sp.Expr, ...]
    initial: np.ndarray


@dataclass(frozen=True, eq=False)
class Follower:
    """A follower agent: its plant (a tagged type of :mod:`fodesign.scenario.plants`; the
    paper's five-term plant (4)-(5) by default), fractional order, initial states and the
    actuator faults ``u^F`` of (4), which act on whatever plant it has.

    ``A``, ``g_delayed``, ``g_distributed``, ``g_unknown``, ``uncertainty``, ``delay`` and
    ``window`` read through to the plant (the paper plant's fields; 0 for a term another plant
    type does not have, ``A`` ``None``), for code written before plants were a type; new code
    asks :attr:`plant`.
    """

    name: str
    order: float
    plant: Plant
    initial: np.ndarray
    observer_initial: np.ndarray
    faults: tuple[FaultWindow, ...]

    @property
    def n_state(self) -> int:
        return int(self.initial.shape[0])

    @property
    def A(self) -> np.ndarray | None:
        """The plant's linear part (``None`` if it has none)."""
        return self.plant.linear_part()

    @property
    def delay(self) -> sp.Expr:
        """d_i(t) of (5) (0 for a plant without a delayed term)."""
        return self.plant.delay_expression()

    @property
    def window(self) -> sp.Expr:
        """tau_i(t) of (5) (0 for a plant without a distributed delay)."""
        return self.plant.window_expression()

    @property
    def g_distributed(self) -> tuple[sp.Expr, ...]:
        """The distributed-delay integrand g_i2 of (4)."""
        return self.plant.integrand(self.n_state)

    @property
    def g_delayed(self) -> tuple[sp.Expr, ...]:
        """g_i1 of (4): the plant's delayed nonlinearity (rho1 of Assumption 2), 0 if none."""
        for part in self.plant.lipschitz_parts():
            if part.constant == "rho1":
                return part.expressions
        return self._zeros()

    @property
    def g_unknown(self) -> tuple[sp.Expr, ...]:
        """g_i3 of (4) (0 for a plant without the term)."""
        return getattr(self.plant, "g_unknown", None) or self._zeros()

    @property
    def uncertainty(self) -> tuple[sp.Expr, ...]:
        """Delta_i(t, s) of (4) (0 for a plant without the term)."""
        return getattr(self.plant, "uncertainty", None) or self._zeros()

    def _zeros(self) -> tuple[sp.Expr, ...]:
        return (sp.Integer(0),) * self.n_state


@dataclass(frozen=True, eq=False)
class FuzzySpec:
    """Gaussian IT2 antecedent sets (eq. (10)) and the rule base (docs gaps 3-6).

    Arrays have shape ``(n_state, n_sets)``: set ``j`` of component ``k``.
    ``rule_base`` is ``"paired"`` (rule j uses set j of every component) or ``"grid"``.
    ``basis`` is the basis the controller (9), (15) uses: ``"it2"`` (the lower and upper
    bases ``L``, ``R`` of (2)) or ``"type1"`` (the type-1 basis of the principal sets, in both
    places; an ablation, :func:`fodesign.symbolic.fuzzy.principal_sets`).
    """

    rule_base: str
    q: float
    lower_centers: np.ndarray
    lower_spreads: np.ndarray
    upper_centers: np.ndarray
    upper_spreads: np.ndarray
    basis: str = "it2"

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
    1/k). ``leakage`` is the sigma-modification rate (0 = off, as in the paper). A gamma3..gamma8
    of 0 freezes that law (15) (its leakage too): the parameter keeps its initial value.

    Initial adaptive states: ``initial_beta``, ``initial_mu``, ``initial_n_hat``,
    ``initial_m_hat`` a number (every follower's, as the file wrote it) or one value per
    follower, shape ``(Q,)``; ``initial_xi_lower`` / ``initial_xi_upper`` a number (every
    entry), shape ``(Q, n_rules, n_state)``, or None: every entry ``initial_xi``.
    :func:`fodesign.symbolic.network.initial_adaptive` resolves them.

    ``leader_info`` is ``"observer"`` (the distributed observer (6)-(7), the paper) or
    ``"ideal"`` (the true containment reference ``r_i = sum_k xi_ik v_k`` in place of
    ``Upsilon_i`` and ``Ytil := 0``: an ablation).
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
    initial_beta: float | np.ndarray
    initial_mu: float | np.ndarray
    initial_n_hat: float | np.ndarray
    initial_m_hat: float | np.ndarray
    initial_xi: float
    initial_xi_lower: float | np.ndarray | None = None
    initial_xi_upper: float | np.ndarray | None = None
    leader_info: str = "observer"


@dataclass(frozen=True, eq=False)
class SimulationSpec:
    """Horizon, step and solver options for the fractional simulator."""

    t_end: float
    step: float
    method: str
    correctors: int
    window_policy: str
    blowup_bound: float
    #: Caputo history of the solver (a name in ``fodesign.fde.HISTORIES`` or ``"auto"``) and
    #: the relative kernel tolerance of ``"soe"`` (None: the solver's default; a rule's name,
    #: ``"auto"``: derived from the step and the orders, ``fodesign.fde.SOE_TOL_RULES``).
    history: str = "fft"
    soe_tol: float | str | None = None


#: How the active mode is chosen at each switching instant (``topology.switching.sequence``).
SWITCHING_SEQUENCES = ("periodic", "random")


@dataclass(frozen=True)
class TopologyMode:
    """One communication graph of a switching topology: a name and its edges
    ``(source, target, weight)`` (``target`` receives from ``source``, Lemma 6)."""

    name: str
    edges: tuple[tuple[str, str, float], ...]


@dataclass(frozen=True)
class SwitchingSpec:
    """When the graph switches: every ``dwell`` seconds, to the next mode in file order
    (``"periodic"``) or to a mode other than the current one drawn with ``seed``
    (``"random"``). The simulator puts the instants on its step grid
    (:mod:`fodesign.simulation.switching`)."""

    dwell: float
    sequence: str = "periodic"
    seed: int = 0


@dataclass(frozen=True)
class TopologySpec:
    """The file's ``topology``: one mode (plain ``edges``) or several with a switching rule.

    ``modes[0]`` is the graph at t = 0 and the one :attr:`Scenario.edges` holds, so code that
    reads one fixed graph sees the initial one. ``switching`` is None for a single mode.
    """

    modes: tuple[TopologyMode, ...]
    switching: SwitchingSpec | None = None

    @property
    def switches(self) -> bool:
        """More than one mode (the Laplacian is piecewise constant in time)."""
        return len(self.modes) > 1


@dataclass(frozen=True)
class ReportSpec:
    """How a report presents this scenario (the file's optional ``report`` mapping).

    ``companions``: scenarios (built-in names or paths) checked, simulated and measured beside
    this one; ``derived_from``: the scenario this one modifies (its ``# repaired:`` change
    markers are listed against it, and its report opens with the modified-problem banner);
    ``fair``: the scenarios (built-in names or paths) of the report's fair comparison (issue 13;
    None: this scenario and its companions).
    """

    companions: tuple[str, ...] = ()
    derived_from: str | None = None
    fair: tuple[str, ...] | None = None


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
    report: ReportSpec = field(default_factory=ReportSpec)
    #: The modes and switching rule (None: the single graph of ``edges``; see :attr:`modes`).
    topology: TopologySpec | None = None
    #: Parameters of the comparison controllers (the optional ``baselines`` section; default:
    #: section 5.2, :mod:`fodesign.scenario.baselines`).
    baselines: BaselinesSpec = field(default_factory=BaselinesSpec)

    def __repr__(self) -> str:
        # a notebook cell shows this: name and sizes, not every array and expression
        return (f"Scenario({self.name!r}: {self.n_followers} followers, {self.n_leaders} "
                f"leaders, n = {self.n_state}, {len(self.edges)} edges, {self.fuzzy.n_rules} "
                f"rules, sha256 {self.hash[:12]})")  # fmt: skip

    def _repr_html_(self) -> str:
        """A small table for a notebook: name, agents, orders, topology, faults, run options."""
        from fodesign.document.html import html_table

        orders = sorted({a.order for a in self.leaders} | {f.order for f in self.followers})
        faults = sorted({(w.start, w.end, w.effectiveness) for f in self.followers
                         for w in f.faults})  # fmt: skip
        sim = self.simulation
        return html_table(f"Scenario {self.name}", [
            ("description", self.description),
            ("agents", f"{self.n_followers} followers, {self.n_leaders} leaders, "
                       f"{self.n_state} states each"),
            ("fractional orders", ", ".join(f"{a:g}" for a in orders)),
            ("topology", f"{len(self.edges)} edges" + ("" if self.topology is None else
                                                       f", {len(self.modes)} modes")),
            ("fuzzy rules", self.fuzzy.n_rules),
            ("actuator faults", "; ".join(f"[{a:g}, {b:g}] s, effectiveness {e:g}"
                                          for a, b, e in faults) or "none"),
            ("simulation", f"T = {sim.t_end:g} s, h = {sim.step:g} s, {sim.method}"),
            ("sha256", self.hash[:16] + "…"),
        ])  # fmt: skip

    @property
    def modes(self) -> tuple[TopologyMode, ...]:
        """The topology's modes; a fixed-graph scenario has one, ``"fixed"``, with ``edges``."""
        if self.topology is None:
            return (TopologyMode("fixed", self.edges),)
        return self.topology.modes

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
