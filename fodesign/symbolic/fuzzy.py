"""Interval type-2 fuzzy logic system of section 2.2: eqs. (1)-(3) with the Gaussian sets (10).

Set ``j`` of component ``k`` has the lower membership
``mu_lower[k, j](x) = exp(-(x - c_lower[k, j])**2 / (2 sigma_lower[k, j]**2))`` and likewise the
upper one (docs gap 6: the stored centre is the centre, i.e. ``-a`` of (10)).
A rule is a choice of one set per component (:func:`rule_table`): ``"paired"`` rule ``j`` uses
set ``j`` of every component (docs gap 5), ``"grid"`` uses every combination (``r**n`` rules,
component 1 varying slowest).

The normalised bases (2) as read in docs gap 3,
``L_j(s) = prod_k mu_lower_j^k(s_k) / sum_j' prod_k mu_lower_j'^k(s_k)`` and ``R_j`` with the upper
sets, are computed as a softmax of the log firing strengths with the largest one subtracted,
so they are finite and sum to 1 for any finite ``s`` (the plain quotient is 0/0 far from
every centre). The type-reduced output (1)/(3) is
``z = q * Theta_l^T L(s) + (1 - q) * Theta_r^T R(s)``.

**Type-1 ablation** (``fuzzy.basis: type1``, issue 13): both bases are replaced by the one
normalised basis ``Phi`` of the *principal* sets (:func:`principal_sets`), so law (9) reads
``-Xi_l^T Phi(s) - Xi_r^T Phi(s)`` and the laws (15) ``g5 Phi e^T``, ``g6 Phi e^T``: the same
rules, adaptive law and parameters, only the basis differs.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass

import casadi as ca
import numpy as np

from fodesign.scenario.model import FuzzySpec

#: Largest rule base built symbolically (a 5**n grid explodes quickly).
MAX_RULES = 100_000


def rule_table(fuzzy: FuzzySpec) -> np.ndarray:
    """Set index of every rule and component, shape ``(n_rules, n_state)``.

    Row ``j`` lists the set used by rule ``j`` for each component (docs gap 5). Grid rules are
    ordered lexicographically as ``itertools.product`` (the paper's ``i_1 i_2 ... i_n``).

    Raises
    ------
    ValueError
        For an unknown rule base or a grid of more than :data:`MAX_RULES` rules.
    """
    n, r = fuzzy.lower_centers.shape
    if fuzzy.rule_base == "paired":
        return np.tile(np.arange(r)[:, None], (1, n))
    if fuzzy.rule_base == "grid":
        if r**n > MAX_RULES:
            raise ValueError(
                f"fuzzy.rule_base: expected a grid of at most {MAX_RULES} rules, got {r}**{n}"
            )
        return np.array(list(itertools.product(range(r), repeat=n)), dtype=int).reshape(-1, n)
    raise ValueError(f"fuzzy.rule_base: expected 'paired' or 'grid', got {fuzzy.rule_base!r}")


def _log_memberships(s, centers: np.ndarray, spreads: np.ndarray) -> list[list]:
    """``log mu[k][j](s_k) = -(s_k - c_kj)**2 / (2 sigma_kj**2)`` as CasADi scalars."""
    n, r = centers.shape
    out = []
    for k in range(n):
        row = []
        for j in range(r):
            d = s[k] - float(centers[k, j])
            row.append(-(d * d) * (0.5 / float(spreads[k, j]) ** 2))
        out.append(row)
    return out


def _normalised(log_mu: list[list], table: np.ndarray):
    """Softmax of the rule log firing strengths (largest exponent subtracted)."""
    exps = []
    for rule in table:
        e = log_mu[0][int(rule[0])]
        for k in range(1, len(rule)):
            e = e + log_mu[k][int(rule[k])]
        exps.append(e)
    e = ca.vertcat(*exps)
    w = ca.exp(e - ca.mmax(e))
    return w / ca.sum1(w)


def principal_sets(fuzzy: FuzzySpec) -> tuple[np.ndarray, np.ndarray]:
    """Centres and spreads ``(n_state, n_sets)`` of the principal type-1 sets of (10).

    The principal set of an IT2 Gaussian set is taken as the Gaussian with the mean centre
    ``(c_lower + c_upper) / 2`` and the mean spread ``(sigma_lower + sigma_upper) / 2``. Why
    this one: with a common centre (every set of section 5.1 / Table 2) it lies between the
    lower and upper functions of (10) everywhere, so it is a type-1 set embedded in the
    footprint of uncertainty -- the set the IT2 set blurs symmetrically -- whereas the upper
    (or lower) function is the footprint's boundary, the widest (narrowest) reading. With
    ``lower == upper`` sets it is that set exactly (``(x + x) / 2 == x`` in floating point), so
    the type-1 basis then equals both bases ``L = R`` of (2) bit for bit.
    """
    centers = 0.5 * (np.asarray(fuzzy.lower_centers) + np.asarray(fuzzy.upper_centers))
    spreads = 0.5 * (np.asarray(fuzzy.lower_spreads) + np.asarray(fuzzy.upper_spreads))
    return centers, spreads


def fuzzy_basis(fuzzy: FuzzySpec, s):
    """The two normalised bases ``(L(s), R(s))`` that enter (1)-(3), (9) and (15).

    ``fuzzy.basis == "it2"``: the lower and upper bases of (2) (docs gap 3). ``"type1"``: the
    basis of the principal sets (:func:`principal_sets`) in both places, ``L = R = Phi``.

    Parameters
    ----------
    fuzzy : FuzzySpec
        Sets, rule base and basis.
    s : casadi.SX or casadi.MX
        Column of ``n_state`` components.

    Returns
    -------
    tuple
        ``(L, R)``, each of length ``n_rules`` (rows of :func:`rule_table`).
    """
    table = rule_table(fuzzy)
    basis = fuzzy.basis
    if basis == "type1":
        phi = _normalised(_log_memberships(s, *principal_sets(fuzzy)), table)
        return phi, phi
    if basis != "it2":
        raise ValueError(f"fuzzy.basis: expected 'it2' or 'type1', got {basis!r}")
    lower = _normalised(_log_memberships(s, fuzzy.lower_centers, fuzzy.lower_spreads), table)
    upper = _normalised(_log_memberships(s, fuzzy.upper_centers, fuzzy.upper_spreads), table)
    return lower, upper


def basis_function(fuzzy: FuzzySpec) -> ca.Function:
    """``casadi.Function`` ``fuzzy_basis: s -> (L, R)`` (eq. (2), docs gap 3)."""
    n = fuzzy.lower_centers.shape[0]
    s = ca.SX.sym("s", n)
    lower, upper = fuzzy_basis(fuzzy, s)
    return ca.Function("fuzzy_basis", [s], [lower, upper], ["s"], ["L", "R"])


def membership_function(fuzzy: FuzzySpec) -> ca.Function:
    """``casadi.Function`` ``s -> (mu_lower, mu_upper)``, each ``(n_state, n_sets)`` (eq. (10))."""
    n = fuzzy.lower_centers.shape[0]
    s = ca.SX.sym("s", n)
    mats = []
    for c, sig in ((fuzzy.lower_centers, fuzzy.lower_spreads),
                   (fuzzy.upper_centers, fuzzy.upper_spreads)):  # fmt: skip
        logs = _log_memberships(s, c, sig)
        mats.append(ca.exp(ca.vertcat(*[ca.horzcat(*row) for row in logs])))
    return ca.Function("fuzzy_memberships", [s], mats, ["s"], ["mu_lower", "mu_upper"])


def output_function(fuzzy: FuzzySpec, *, n_out: int) -> ca.Function:
    """Type-reduced IT2 output (1)/(3): ``(s, theta_l, theta_r) -> z``.

    ``theta_l`` and ``theta_r`` are ``(n_rules, n_out)`` matrices flattened row-major
    (``theta[j * n_out + m]`` is rule ``j``, output ``m``), and
    ``z = q * theta_l^T L(s) + (1 - q) * theta_r^T R(s)``.
    """
    if isinstance(n_out, bool) or not isinstance(n_out, int) or n_out < 1:
        raise ValueError(f"n_out: expected a positive integer, got {n_out!r}")
    n = fuzzy.lower_centers.shape[0]
    nr = fuzzy.n_rules
    s = ca.SX.sym("s", n)
    th_l = ca.SX.sym("theta_l", nr * n_out)
    th_r = ca.SX.sym("theta_r", nr * n_out)
    lower, upper = fuzzy_basis(fuzzy, s)
    # reshape (column-major) of a row-major (nr, n_out) matrix gives its transpose
    z = fuzzy.q * ca.mtimes(ca.reshape(th_l, n_out, nr), lower) + (1.0 - fuzzy.q) * ca.mtimes(
        ca.reshape(th_r, n_out, nr), upper
    )
    return ca.Function("fuzzy_output", [s, th_l, th_r], [z], ["s", "theta_l", "theta_r"], ["z"])


def footprint_violations(fuzzy: FuzzySpec) -> list[tuple[int, int, float]]:
    """Sets whose lower membership exceeds the upper one somewhere on the real line.

    For two Gaussians, ``log(mu_lower / mu_upper)`` is a quadratic in ``x``: its supremum is
    computed exactly. A valid footprint of uncertainty (docs gap 6) has supremum ``<= 0``.

    Returns
    -------
    list of (component, set, sup log ratio)
        0-based indices; ``inf`` where the ratio is unbounded. Empty when the footprint is valid.
    """
    out = []
    n, r = fuzzy.lower_centers.shape
    for k in range(n):
        for j in range(r):
            cl, cu = float(fuzzy.lower_centers[k, j]), float(fuzzy.upper_centers[k, j])
            a = 0.5 / float(fuzzy.lower_spreads[k, j]) ** 2
            b = 0.5 / float(fuzzy.upper_spreads[k, j]) ** 2
            # log ratio(x) = -a (x - cl)^2 + b (x - cu)^2 = -(a - b) x^2 + 2 (a cl - b cu) x + c0
            curv = a - b
            if curv > 0:
                lin = a * cl - b * cu
                c0 = -a * cl * cl + b * cu * cu
                sup = lin * lin / curv + c0
            elif curv == 0:
                sup = 0.0 if cl == cu else np.inf
            else:
                sup = np.inf
            if sup > 1e-14:
                out.append((k, j, float(sup)))
    return out


@dataclass(frozen=True, eq=False)
class BasisConditioning:
    """Numerical rank and condition of the sampled bases (how well-posed (2) is on the box).

    ``rank_*`` counts singular values above ``rtol * sigma_max`` of the ``samples x n_rules``
    matrix of basis values; ``cond_*`` is ``sigma_max / sigma_min`` (``inf`` if singular).
    """

    rule_base: str
    n_rules: int
    samples: int
    rtol: float
    rank_lower: int
    rank_upper: int
    cond_lower: float
    cond_upper: float
    singular_lower: np.ndarray
    singular_upper: np.ndarray


def basis_conditioning(
    fuzzy: FuzzySpec,
    box: np.ndarray,
    *,
    samples: int = 2000,
    seed: int = 0,
    rtol: float | None = None,
) -> BasisConditioning:
    """Sample the bases uniformly over ``box`` and measure their numerical rank and condition.

    Parameters
    ----------
    fuzzy : FuzzySpec
        Sets and rule base.
    box : array, shape (n_state, 2)
        Lower and upper bound of each component (e.g. ``scenario.state_box``).
    samples : int
        Number of uniform samples.
    seed : int
        Seed of the sampler.
    rtol : float, optional
        Relative singular-value threshold; default ``max(samples, n_rules) * eps`` (numpy's
        ``matrix_rank`` default), i.e. the rank resolvable in double precision.

    Returns
    -------
    BasisConditioning
    """
    box = np.asarray(box, dtype=float)
    n = fuzzy.lower_centers.shape[0]
    if box.shape != (n, 2) or np.any(box[:, 0] >= box[:, 1]):
        raise ValueError(f"box: expected shape ({n}, 2) with lower < upper, got {box.shape}")
    if isinstance(samples, bool) or not isinstance(samples, int) or samples < 1:
        raise ValueError(f"samples: expected a positive integer, got {samples!r}")
    rng = np.random.default_rng(seed)
    pts = box[:, 0][:, None] + (box[:, 1] - box[:, 0])[:, None] * rng.random((n, samples))
    lower, upper = basis_function(fuzzy).map(samples)(pts)
    nr = fuzzy.n_rules
    tol = float(max(samples, nr) * np.finfo(float).eps) if rtol is None else float(rtol)
    res = {}
    for name, mat in (("lower", lower), ("upper", upper)):
        sv = np.linalg.svd(np.asarray(mat).T, compute_uv=False)
        res[f"rank_{name}"] = int(np.sum(sv > tol * sv[0]))
        res[f"cond_{name}"] = float(sv[0] / sv[-1]) if sv[-1] > 0 else float("inf")
        res[f"singular_{name}"] = sv
    return BasisConditioning(
        rule_base=fuzzy.rule_base, n_rules=nr, samples=samples, rtol=tol, **res
    )
