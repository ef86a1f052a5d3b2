"""Directed communication topology: Laplacian, the Lemma 6 split, reachability, hull weights.

An edge ``source → target`` with weight w > 0 means the target receives from the source:
a_{target, source} = w. The Laplacian Ω = D − A (D the in-degrees) is ordered followers first
(in the given node order), then leaders (in the given leader order). Leaders receive nothing
(Assumption 1), so their rows are zero and Lemma 6 gives

    Ω = [[Ω₁, Ω₂], [0, 0]],   Ω₁ ∈ R^{Q×Q},   Ω₂ ∈ R^{Q×R}.

When every follower is reached by a directed path from some leader (Assumption 1), Ω₁ is a
nonsingular M-matrix, the containment weights ξ = −Ω₁⁻¹Ω₂ are ≥ 0 with unit row sums (Lemma 6),
and Ω_M = λ_max(Ω₁⁻ᵀΩ₁⁻¹) = 1/σ_min(Ω₁)² is the constant of eq. (29). A follower that no leader
reaches makes Ω₁ singular; :func:`analyse_topology` then names the unreachable followers and
leaves the derived quantities at ``None``.
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from fodesign.errors import ScenarioError, choices, echo

__all__ = [
    "Topology",
    "TopologyAnalysis",
    "analyse_topology",
    "build_topology",
    "laplacian",
    "mode_laplacian_blocks",
    "mode_topologies",
    "paper_topology",
    "split_laplacian",
    "unreachable_followers",
]

NEAR_SINGULAR_COND = 1e10


@dataclass(frozen=True)
class Topology:
    """Validated directed topology (build it with :func:`build_topology`).

    Attributes
    ----------
    nodes : tuple of str
        All node names, as given.
    leaders : tuple of str
        Leader names, as given (Laplacian order of the leader block).
    followers : tuple of str
        The non-leader nodes in node order (Laplacian order of the follower block).
    edges : tuple of (source, target, weight)
        ``target`` receives from ``source`` with weight a_{target,source} > 0.
    """

    nodes: tuple[str, ...]
    leaders: tuple[str, ...]
    followers: tuple[str, ...]
    edges: tuple[tuple[str, str, float], ...]

    @property
    def n_followers(self) -> int:
        return len(self.followers)

    @property
    def n_leaders(self) -> int:
        return len(self.leaders)

    @property
    def order(self) -> tuple[str, ...]:
        """Row/column order of the Laplacian: followers, then leaders."""
        return self.followers + self.leaders


@dataclass(frozen=True)
class TopologyAnalysis:
    """Lemma 6 quantities of a topology.

    ``hull_weights`` … ``warning`` are ``None`` unless every follower is reachable.

    Attributes
    ----------
    laplacian : ndarray (Q+R, Q+R)
    omega1 : ndarray (Q, Q)
    omega2 : ndarray (Q, R)
    unreachable : tuple of str
        Followers without a directed path from any leader (Assumption 1).
    hull_weights : ndarray (Q, R) or None
        ξ = −Ω₁⁻¹Ω₂.
    hull_deviation : float or None
        max over ξ of (|row sum − 1|, −min(ξ, 0)): how far ξ is from Lemma 6's claim.
    hull_ok : bool or None
        ``hull_deviation ≤ tol``.
    omega_max : float or None
        Ω_M = λ_max(Ω₁⁻ᵀΩ₁⁻¹) = 1/σ_min(Ω₁)².
    min_real_eig : float or None
        min Re λ(Ω₁).
    condition_number : float or None
        cond₂(Ω₁).
    warning : str or None
        Set when cond₂(Ω₁) > 1e10 (Ω₁ numerically near-singular).
    """

    laplacian: np.ndarray
    omega1: np.ndarray
    omega2: np.ndarray
    unreachable: tuple[str, ...]
    hull_weights: np.ndarray | None
    hull_deviation: float | None
    hull_ok: bool | None
    omega_max: float | None
    min_real_eig: float | None
    condition_number: float | None
    warning: str | None

    @property
    def reachable(self) -> bool:
        return not self.unreachable


def _frozen(a: np.ndarray) -> np.ndarray:
    a.setflags(write=False)
    return a


#: Edge weights accepted (issue 25): the Laplacian, its Lyapunov certificate and the gains
#: mix every weight, and weights 1e30 apart leave nothing of the smaller in double precision
#: (1e15 and 1e-15 crashed the certificate); 1e-12 and 1e12 are the extremes checked to give
#: a verdict (tests/hostile), the near-singular warning included.
WEIGHT_MIN, WEIGHT_MAX = 1e-12, 1e12


def build_topology(
    nodes: Sequence[str],
    leaders: Sequence[str],
    edges: Sequence[tuple[str, str, float]],
    *,
    field_prefix: str = "",
) -> Topology:
    """Validate node names, leaders and weighted directed edges into a :class:`Topology`.

    Parameters
    ----------
    nodes : sequence of str
        Every agent's name, unique.
    leaders : sequence of str
        The leaders (a subset of ``nodes``); the others are the followers, in node order.
    edges : sequence of (source, target, weight)
        ``target`` receives from ``source``; weight finite and > 0; no self-loops, no edge into
        a leader (Assumption 1), no duplicate (source, target).
    field_prefix : str
        Prepended to the field names of errors (e.g. ``"topology."``).

    Raises
    ------
    fodesign.errors.ScenarioError
        With ``field`` such as ``nodes[2]``, ``leaders[0]``, ``edges[3].target``,
        ``edges[1].weight`` or ``edges[4]``.
    """
    pre = field_prefix
    if isinstance(nodes, str) or not isinstance(nodes, Sequence):
        raise ScenarioError(f"{pre}nodes", f"expected a list of names, got {type(nodes).__name__}")
    names: list[str] = []
    for k, n in enumerate(nodes):
        if not isinstance(n, str) or not n:
            raise ScenarioError(f"{pre}nodes[{k}]", f"expected a non-empty name, got {n!r}")
        if n in names:
            raise ScenarioError(f"{pre}nodes[{k}]", f"expected unique names, got {n!r} twice")
        names.append(n)
    known = set(names)
    if isinstance(leaders, str) or not isinstance(leaders, Sequence):
        raise ScenarioError(
            f"{pre}leaders", f"expected a list of names, got {type(leaders).__name__}"
        )
    lead: list[str] = []
    for k, n in enumerate(leaders):
        if n not in known:
            raise ScenarioError(
                f"{pre}leaders[{k}]",
                f"expected one of the nodes {choices(names)}, got unknown node {echo(n)}",
            )
        if n in lead:
            raise ScenarioError(f"{pre}leaders[{k}]", f"expected unique leaders, got {n!r} twice")
        lead.append(n)
    lead_set = set(lead)
    followers = tuple(n for n in names if n not in lead_set)
    if not followers:
        raise ScenarioError(
            f"{pre}leaders", "expected at least one follower, got every node listed as a leader"
        )
    if isinstance(edges, str) or not isinstance(edges, Sequence):
        raise ScenarioError(
            f"{pre}edges",
            f"expected a list of (source, target, weight), got {type(edges).__name__}",
        )
    out: list[tuple[str, str, float]] = []
    seen: dict[tuple[str, str], int] = {}
    for k, e in enumerate(edges):
        f = f"{pre}edges[{k}]"
        if isinstance(e, str) or not isinstance(e, Sequence) or len(e) != 3:
            raise ScenarioError(f, f"expected (source, target, weight), got {e!r}")
        src, tgt, w = e
        for end, v in (("source", src), ("target", tgt)):
            if v not in known:
                raise ScenarioError(
                    f"{f}.{end}",
                    f"expected one of the nodes {choices(names)}, got unknown node {echo(v)}",
                )
        if src == tgt:
            raise ScenarioError(
                f"{f}.target", f"expected an edge between two agents, got a self-loop on {src!r}"
            )
        if tgt in lead_set:
            raise ScenarioError(
                f"{f}.target",
                f"expected a follower, got leader {tgt!r} (leaders receive nothing, Assumption 1)",
            )
        if isinstance(w, bool) or not isinstance(w, int | float | np.integer | np.floating):
            raise ScenarioError(f"{f}.weight", f"expected a number, got {w!r}")
        wf = float(w)
        if not (math.isfinite(wf) and wf > 0):
            raise ScenarioError(f"{f}.weight", f"expected a finite weight > 0, got {wf}")
        if not WEIGHT_MIN <= wf <= WEIGHT_MAX:
            raise ScenarioError(f"{f}.weight", f"expected a weight in [{WEIGHT_MIN:g}, "
                                               f"{WEIGHT_MAX:g}], got {wf:g}")  # fmt: skip
        if (src, tgt) in seen:
            raise ScenarioError(
                f,
                f"expected each edge once, got duplicate {src} -> {tgt} "
                f"(first at {pre}edges[{seen[(src, tgt)]}])",
            )
        seen[(src, tgt)] = k
        out.append((src, tgt, wf))
    return Topology(nodes=tuple(names), leaders=tuple(lead), followers=followers, edges=tuple(out))


def laplacian(topology: Topology) -> np.ndarray:
    """Ω = D − A, rows and columns in :attr:`Topology.order` (followers, then leaders)."""
    idx = {n: i for i, n in enumerate(topology.order)}
    n = len(idx)
    om = np.zeros((n, n))
    for src, tgt, w in topology.edges:
        i, j = idx[tgt], idx[src]
        om[i, j] -= w
        om[i, i] += w
    return _frozen(om)


def split_laplacian(topology: Topology) -> tuple[np.ndarray, np.ndarray]:
    """(Ω₁, Ω₂) of Lemma 6: the follower–follower and follower–leader blocks."""
    om = laplacian(topology)
    q = topology.n_followers
    return _frozen(om[:q, :q].copy()), _frozen(om[:q, q:].copy())


def unreachable_followers(topology: Topology) -> tuple[str, ...]:
    """Followers with no directed path from any leader (violating Assumption 1), in order."""
    out_edges: dict[str, list[str]] = {}
    for src, tgt, _ in topology.edges:
        out_edges.setdefault(src, []).append(tgt)
    seen = set(topology.leaders)
    queue = deque(topology.leaders)
    while queue:
        for nxt in out_edges.get(queue.popleft(), ()):
            if nxt not in seen:
                seen.add(nxt)
                queue.append(nxt)
    return tuple(f for f in topology.followers if f not in seen)


def analyse_topology(topology: Topology, *, tol: float = 1e-8) -> TopologyAnalysis:
    """Laplacian, Lemma 6 split, reachability and (when reachable) ξ, Ω_M, min Re λ, cond.

    Parameters
    ----------
    topology : Topology
    tol : float
        Largest accepted deviation of ξ from non-negative entries with unit row sums.
    """
    lap = laplacian(topology)
    o1, o2 = split_laplacian(topology)
    unreachable = unreachable_followers(topology)
    if unreachable:
        return TopologyAnalysis(lap, o1, o2, unreachable, None, None, None, None, None, None, None)
    xi = -np.linalg.solve(o1, o2) if topology.n_leaders else np.zeros((o1.shape[0], 0))
    dev_sum = float(np.max(np.abs(xi.sum(axis=1) - 1.0)))
    dev_neg = float(max(0.0, -xi.min())) if xi.size else 0.0
    dev = max(dev_sum, dev_neg)
    sv = np.linalg.svd(o1, compute_uv=False)
    smin, smax = float(sv[-1]), float(sv[0])
    omega_max = 1.0 / smin**2 if smin > 0 else math.inf
    cond = smax / smin if smin > 0 else math.inf
    min_re = float(np.linalg.eigvals(o1).real.min())
    warning = None
    if cond > NEAR_SINGULAR_COND:
        warning = (
            f"Omega_1 is near-singular: cond = {cond:.3g} > {NEAR_SINGULAR_COND:.0e}; "
            "xi, Omega_M and P lose about log10(cond) digits"
        )
    return TopologyAnalysis(
        lap, o1, o2, (), _frozen(xi), dev, dev <= tol, omega_max, min_re, cond, warning
    )


def paper_topology() -> Topology:
    """The section 5 topology (Fig. 4; the 7×7 Laplacian of NOTATION item 1).

    Followers F1..F5, leaders L6, L7; all weights 1:
    F3→F1, L6→F1, F1→F2, F5→F3, F2→F4, F4→F5, L7→F5.
    """
    return build_topology(
        ["F1", "F2", "F3", "F4", "F5", "L6", "L7"],
        ["L6", "L7"],
        [
            ("F3", "F1", 1.0),
            ("L6", "F1", 1.0),
            ("F1", "F2", 1.0),
            ("F5", "F3", 1.0),
            ("F2", "F4", 1.0),
            ("F4", "F5", 1.0),
            ("L7", "F5", 1.0),
        ],
    )


# ----------------------------------------------------------------------------- from a scenario
# A Scenario is read duck-typed (``followers``, ``leaders``: objects with ``name``; ``edges``),
# so graph stays below scenario in the import graph.
def scenario_topology(scenario) -> Topology:
    """The :class:`Topology` of a :class:`~fodesign.scenario.Scenario`: its followers in
    scenario order, then its leaders, and its edges (``topology.edges`` of the file)."""
    leaders = [ld.name for ld in scenario.leaders]
    nodes = [f.name for f in scenario.followers] + leaders
    return build_topology(nodes, leaders, list(scenario.edges), field_prefix="topology.")


def mode_topologies(scenario) -> tuple[tuple[str, Topology], ...]:
    """``(name, Topology)`` of every mode of a scenario's switching topology, in file order.

    A fixed-graph scenario has one mode (``"fixed"``); each mode's Laplacian has the Lemma 6
    split of its own, Ω₁⁽ᵏ⁾ and Ω₂⁽ᵏ⁾, in the same follower/leader order.
    """
    leaders = [ld.name for ld in scenario.leaders]
    nodes = [f.name for f in scenario.followers] + leaders
    modes = getattr(scenario, "modes", None) or (("fixed", scenario.edges),)
    out = []
    for k, mode in enumerate(modes):
        name, edges = (mode.name, mode.edges) if hasattr(mode, "edges") else mode
        pre = f"topology.modes[{k}]." if len(modes) > 1 else "topology."
        out.append((name, build_topology(nodes, leaders, list(edges), field_prefix=pre)))
    return tuple(out)


def mode_laplacian_blocks(scenario) -> tuple[tuple[np.ndarray, np.ndarray], ...]:
    """(Ω₁⁽ᵏ⁾, Ω₂⁽ᵏ⁾) of Lemma 6 for every mode k of a scenario (one pair when fixed)."""
    return tuple(split_laplacian(topo) for _, topo in mode_topologies(scenario))


def laplacian_blocks(scenario) -> tuple[np.ndarray, np.ndarray]:
    """Dense (Ω₁, Ω₂) of Lemma 6 (Q×Q, Q×R) of a scenario, rows in follower order (eq. (13))."""
    return split_laplacian(scenario_topology(scenario))


def hull_weights(scenario) -> np.ndarray:
    """Containment weights ξ = −Ω₁⁻¹Ω₂ of a scenario (Q×R; rows ≥ 0 summing to 1, Lemma 6).

    Follower i's containment reference is Σ_k ξ_ik v_k (eq. (24)).

    Raises
    ------
    fodesign.errors.ScenarioError
        ``topology.edges``, naming the followers no leader reaches (Assumption 1).
    """
    topo = scenario_topology(scenario)
    lost = unreachable_followers(topo)
    if lost:
        raise ScenarioError(
            "topology.edges",
            f"expected every follower to be reachable from a leader (Assumption 1), got "
            f"{', '.join(lost)} unreachable",
        )
    om1, om2 = split_laplacian(topo)
    return -np.linalg.solve(om1, om2)
