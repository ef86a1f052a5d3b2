"""Per-follower observer (6)-(7), control law (9) and adaptive laws (15) with projection (16)-(17).

For follower ``i`` with tracking error ``e = s_i - Upsilon_i`` and observer error (7)
``Ytil = sum_j a_ij (Upsilon_i - Upsilon_j) + sum_k a_ik (Upsilon_i - v_k)``:

- (9)  ``u = -beta e - Xi_l^T L(s) - Xi_r^T R(s) - sgn(e) N - sgn(Ytil) M - mu Ytil``
  (docs gap 2: the paper's Q-hat is N-hat; docs gap 4: Xi are ``n_rules x n``);
- (6)  ``D^alpha Upsilon = -sgn(Ytil) M - mu Ytil``;
- (15) ``D beta = g7 e^T e``, ``D mu = g8 Ytil^T Ytil``, ``D Xi_l = Proj(Xi_l, g5 L e^T)``,
  ``D Xi_r = Proj(Xi_r, g6 R e^T)``, ``D N = g3 sgn(e)^T e``, ``D M = g4 sgn(Ytil)^T Ytil``;
- (16)-(17) ``Proj`` acts on the whole matrix with the Frobenius inner product.

``sgn`` is ``tanh(k x)`` (section 5.2) or the boundary-layer saturation ``clip(k x, -1, 1)``.
Not in the paper: the sigma-modification ``leakage`` (default 0) subtracts ``leakage * p`` from
the laws of ``p = beta, mu, N, M``. A rate gamma3..gamma8 of 0 freezes its law entirely (the
leakage of a frozen law is off too), so the parameter keeps its initial value exactly.
``fuzzy.basis: type1`` replaces both bases by the principal sets' one
(:func:`~fodesign.symbolic.fuzzy.fuzzy_basis`).

**Flat parameter layout.** ``xi_lower`` and ``xi_upper`` are passed as flat vectors of length
``n_rules * n_state`` holding the ``(n_rules, n_state)`` matrix row-major:
``xi[j * n_state + k] = Xi[j, k]`` (rule ``j``, component ``k``), the natural C layout
``double xi[n_rules][n_state]``. Their derivatives use the same layout.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from fodesign.scenario.model import Scenario
from fodesign.symbolic.agents import _index
from fodesign.symbolic.fuzzy import fuzzy_basis
from fodesign.symbolic.parameters import CONTROLLER_CONSTANTS

#: Named inputs of :func:`follower_controller`, in order.
CONTROLLER_INPUTS = (
    "s", "obs", "beta", "mu", "n_hat", "m_hat", "xi_lower", "xi_upper", "obs_neighbors",
    "leaders", "t",
)  # fmt: skip
#: Named outputs of :func:`follower_controller`, in order.
CONTROLLER_OUTPUTS = (
    "u", "d_obs", "d_beta", "d_mu", "d_n_hat", "d_m_hat", "d_xi_lower", "d_xi_upper",
)  # fmt: skip
#: Inputs of the shared law :func:`controller_law` (the observer error is precomputed).
LAW_INPUTS = (
    "s", "obs", "beta", "mu", "n_hat", "m_hat", "xi_lower", "xi_upper", "obs_err", "gamma",
)  # fmt: skip


@dataclass(frozen=True)
class Neighbors:
    """In-neighbours of one follower: ``a_ij`` is the weight of edge ``j -> i``.

    Indices are 0-based (followers into ``scenario.followers``, leaders into
    ``scenario.leaders``), sorted ascending. The loader rejects duplicate edges and self-loops;
    should a hand-built Scenario contain them, duplicates add their weights and self-loops are
    dropped (``a_ii (Upsilon_i - Upsilon_i) = 0`` in (7)).
    """

    followers: tuple[int, ...]
    follower_weights: tuple[float, ...]
    leaders: tuple[int, ...]
    leader_weights: tuple[float, ...]


def in_neighbors(scenario: Scenario, i: int) -> Neighbors:
    """In-neighbours of follower ``i`` (0-based) from ``scenario.edges``."""
    i = _index(scenario, i, "follower")
    fidx = {f.name: k for k, f in enumerate(scenario.followers)}
    lidx = {ld.name: k for k, ld in enumerate(scenario.leaders)}
    me = scenario.followers[i].name
    fw: dict[int, float] = {}
    lw: dict[int, float] = {}
    for src, dst, w in scenario.edges:
        if dst != me or src == me:
            continue
        if src in fidx:
            fw[fidx[src]] = fw.get(fidx[src], 0.0) + float(w)
        else:
            lw[lidx[src]] = lw.get(lidx[src], 0.0) + float(w)
    fk, lk = sorted(fw), sorted(lw)
    return Neighbors(tuple(fk), tuple(fw[k] for k in fk), tuple(lk), tuple(lw[k] for k in lk))


def sign_expression(x, *, kind: str, k: float):
    """Smooth stand-in for ``sgn`` (docs gap 8): ``tanh(k x)`` or ``clip(k x, -1, 1)``."""
    if kind == "tanh":
        return ca.tanh(k * x)
    if kind == "sat":
        return ca.fmin(ca.fmax(k * x, -1.0), 1.0)
    raise ValueError(f"controller.sign: expected 'tanh' or 'sat', got {kind!r}")


def projection_expression(xi, update, *, bound: float, tolerance: float):
    """Projection operator (16)-(17) on a flattened matrix (Frobenius norm).

    ``g(xi) = (|xi|^2 - xi_M^2) / (eps_xi xi_M^2)``, ``grad g = 2 xi / (eps_xi xi_M^2)``;
    ``Proj(xi, y) = y - grad g grad g^T / |grad g|^2 y g(xi)`` if ``g(xi) > 0`` and
    ``y^T grad g > 0``, else ``y``. Because ``grad g`` is parallel to ``xi`` the correction is
    ``xi (xi^T y) / |xi|^2 * g(xi)``. It removes all of the outward part of ``y`` at
    ``|xi| = xi_M sqrt(1 + eps_xi)`` (``g = 1``), so ``|xi|`` cannot leave that ball.
    """
    if not isinstance(bound, ca.SX):
        bound, tolerance = float(bound), float(tolerance)
    sq = ca.sumsqr(xi)
    g = (sq - bound * bound) / (tolerance * bound * bound)
    inner = ca.dot(xi, update)
    # sq > bound^2 whenever the correction is used; fmax keeps the unused branch finite
    corrected = update - xi * (inner / ca.fmax(sq, bound * bound)) * g
    return ca.if_else(ca.logic_and(g > 0, inner > 0), corrected, update)


def controller_law(scenario: Scenario) -> ca.Function:
    """The law (6), (9), (15)-(17) shared by all followers, with the observer error as input.

    Inputs ``s, obs, beta, mu, n_hat, m_hat, xi_lower, xi_upper, obs_err, gamma`` (``gamma``:
    the 8 values gamma1..gamma8 of one follower), outputs as :data:`CONTROLLER_OUTPUTS`.
    Scenario-wide constants (fuzzy sets, sign, projection, leakage) are built in. The network
    maps :func:`parametric_law` instead; :func:`follower_controller` wraps this one per follower
    (the generated C controller keeps its numbers as constants).
    """
    c = scenario.controller
    return _law(scenario, [float(getattr(c, k)) for k in CONTROLLER_CONSTANTS])


def parametric_law(scenario: Scenario) -> ca.Function:
    """:func:`controller_law` with the scenario-wide constants as a last input ``constants``
    (:data:`~fodesign.symbolic.parameters.CONTROLLER_CONSTANTS`: ``sign_k``, ``leakage``,
    ``projection_bound``, ``projection_tolerance``), so the network's Functions take them as
    numbers (:mod:`fodesign.symbolic.parameters`)."""
    return _law(scenario, ca.SX.sym("constants", len(CONTROLLER_CONSTANTS)))


def _law(scenario: Scenario, constants) -> ca.Function:
    """The law of :func:`controller_law`; ``constants`` floats (built in) or an SX vector (an
    input)."""
    n = scenario.n_state
    fz, c = scenario.fuzzy, scenario.controller
    nr = fz.n_rules
    s, obs, obs_err = ca.SX.sym("s", n), ca.SX.sym("obs", n), ca.SX.sym("obs_err", n)
    beta, mu, n_hat, m_hat = (ca.SX.sym(nm) for nm in ("beta", "mu", "n_hat", "m_hat"))
    xi_l, xi_u = ca.SX.sym("xi_lower", nr * n), ca.SX.sym("xi_upper", nr * n)
    gamma = ca.SX.sym("gamma", 8)
    symbolic = isinstance(constants, ca.SX)
    sign_k, leak, bound, tol = (constants[k] for k in range(len(CONTROLLER_CONSTANTS)))

    e = s - obs  # tracking error, eps-tilde of (9)
    lower, upper = fuzzy_basis(fz, s)
    sg_e = sign_expression(e, kind=c.sign, k=sign_k)
    sg_y = sign_expression(obs_err, kind=c.sign, k=sign_k)
    # column-major reshape of the row-major (nr, n) matrix is its transpose Xi^T (n, nr)
    xl_t, xu_t = ca.reshape(xi_l, n, nr), ca.reshape(xi_u, n, nr)
    d_obs = -sg_y * m_hat - mu * obs_err
    u = -beta * e - ca.mtimes(xl_t, lower) - ca.mtimes(xu_t, upper) - sg_e * n_hat + d_obs

    def leakage(rate, p):
        # a frozen law (rate 0) has no leakage either; a built-in 0 keeps the paper's expression
        if not symbolic and float(leak) == 0:
            return 0.0 * p
        return leak * p * (rate != 0)

    proj = {"bound": bound, "tolerance": tol}
    # row-major flat of L e^T (nr, n) = column-major flat of e L^T (n, nr)
    upd_l = gamma[4] * ca.vec(ca.mtimes(e, lower.T))
    upd_u = gamma[5] * ca.vec(ca.mtimes(e, upper.T))
    outs = [
        u,
        d_obs,
        gamma[6] * ca.dot(e, e) - leakage(gamma[6], beta),
        gamma[7] * ca.dot(obs_err, obs_err) - leakage(gamma[7], mu),
        gamma[2] * ca.dot(sg_e, e) - leakage(gamma[2], n_hat),
        gamma[3] * ca.dot(sg_y, obs_err) - leakage(gamma[3], m_hat),
        projection_expression(xi_l, upd_l, **proj),
        projection_expression(xi_u, upd_u, **proj),
    ]
    ins = [s, obs, beta, mu, n_hat, m_hat, xi_l, xi_u, obs_err, gamma]
    names = list(LAW_INPUTS)
    if symbolic:
        ins, names = [*ins, constants], [*names, "constants"]
    return ca.Function("controller_law", ins, outs, names, list(CONTROLLER_OUTPUTS))


def observer_error_expression(obs, obs_neighbors, leaders, nb: Neighbors):
    """Eq. (7) for stacked neighbour observers and leader states (columns of ``n``)."""
    n = obs.shape[0]
    total = sum(nb.follower_weights) + sum(nb.leader_weights)
    err = total * obs
    for m, w in enumerate(nb.follower_weights):
        err = err - w * obs_neighbors[m * n : (m + 1) * n]
    for m, w in enumerate(nb.leader_weights):
        err = err - w * leaders[m * n : (m + 1) * n]
    return err


def follower_controller(
    scenario: Scenario, i: int, *, law: ca.Function | None = None
) -> ca.Function:
    """Observer, control and adaptive laws of follower ``i`` (0-based) as one SX Function.

    Parameters
    ----------
    scenario : Scenario
    i : int
        0-based follower index.
    law : casadi.Function, optional
        A prebuilt :func:`controller_law` of the same scenario (saves rebuilding it per
        follower).

    Returns
    -------
    casadi.Function
        ``controller_<name>`` with named inputs :data:`CONTROLLER_INPUTS` --
        ``s, obs`` (n), ``beta, mu, n_hat, m_hat`` (1), ``xi_lower, xi_upper``
        (``n_rules * n``, row-major, see the module docstring), ``obs_neighbors``
        (``n * len(in_neighbors(...).followers)``: the observers of its follower in-neighbours
        stacked in ascending follower order), ``leaders`` (``n * len(...leaders)``: the leaders
        it hears, ascending), ``t`` (unused by the paper's law, kept for a uniform signature)
        -- and named outputs :data:`CONTROLLER_OUTPUTS`: ``u`` (9), ``d_obs`` (6), ``d_beta``,
        ``d_mu``, ``d_n_hat``, ``d_m_hat``, ``d_xi_lower``, ``d_xi_upper`` (15)-(17).
        Edge weights and gamma1..gamma8 of follower ``i`` are built in.
    """
    i = _index(scenario, i, "follower")
    n, nr = scenario.n_state, scenario.fuzzy.n_rules
    nb = in_neighbors(scenario, i)
    law = controller_law(scenario) if law is None else law
    s, obs = ca.SX.sym("s", n), ca.SX.sym("obs", n)
    beta, mu, n_hat, m_hat = (ca.SX.sym(nm) for nm in ("beta", "mu", "n_hat", "m_hat"))
    xi_l, xi_u = ca.SX.sym("xi_lower", nr * n), ca.SX.sym("xi_upper", nr * n)
    obs_nb = ca.SX.sym("obs_neighbors", n * len(nb.followers))
    lead = ca.SX.sym("leaders", n * len(nb.leaders))
    tt = ca.SX.sym("t")
    obs_err = observer_error_expression(obs, obs_nb, lead, nb)
    gamma = ca.DM(np.asarray(scenario.controller.gamma[i], dtype=float))
    outs = law(s, obs, beta, mu, n_hat, m_hat, xi_l, xi_u, obs_err, gamma)
    return ca.Function(
        f"controller_{scenario.followers[i].name}",
        [s, obs, beta, mu, n_hat, m_hat, xi_l, xi_u, obs_nb, lead, tt],
        list(outs),
        list(CONTROLLER_INPUTS),
        list(CONTROLLER_OUTPUTS),
    )
