"""lmi.fo_lmi: the sector LMI of Sabatier, Moze & Farges for D^α x = A x, and K by LMI.

Every verdict is compared with Matignon's eigenvalue test (lmi.matignon, itself checked in
test_lmi_fou_matignon.py), and the certificates are re-checked here from their matrices.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from lmi import LmiError, matignon
from lmi.fo_feedback import fo_state_feedback
from lmi.fo_lmi import fo_stable, sector_lmi_dual_matrix

ALPHAS = (0.3, 0.5, 0.85, 0.99)
DELTA = 0.02  # rad: matrices with an eigenvalue within DELTA of the sector boundary are excluded
A_PAPER = np.array([[0.0, -1.0, 0.0], [1.0, 1.0, 0.0], [0.0, 0.0, -5.0]])  # section 5, A_i


def _ab(alpha):
    th = (1 - alpha) * math.pi / 2
    return math.cos(th), math.sin(th)


def _certificate_holds(a_mat, alpha, res) -> bool:
    """Recompute M = a X_R − b X_I and check H ⪰ 0 and AM + MᵀAᵀ ≺ 0 (module docstring)."""
    a, b = _ab(alpha)
    xr, xi = res.X_re, res.X_im
    h = np.block([[xr, -xi], [xi, xr]])
    m = a * xr - b * xi
    lm = a_mat @ m + m.T @ a_mat.T
    return (
        np.linalg.eigvalsh(h)[0] > -1e-9 * np.linalg.norm(h)
        and np.linalg.eigvalsh(lm)[-1] < 0
        and np.allclose(xi, -xi.T)
    )


def _near_boundary(rng, n, alpha):
    """V D V⁻¹ with eigenvalue angles απ/2 ± δ, δ in [DELTA, 0.15], cond(V) <= 10."""
    blocks, size = [], 0
    thr = alpha * math.pi / 2
    while size < n:
        rho = rng.uniform(0.5, 2.0)
        if n - size >= 2 and rng.uniform() < 0.7:
            ang = thr + rng.choice([-1, 1]) * rng.uniform(DELTA, 0.15)
            ang = min(ang, math.pi - 0.05)
            c, s = rho * math.cos(ang), rho * math.sin(ang)
            blocks.append(np.array([[c, -s], [s, c]]))
            size += 2
        else:
            blocks.append(np.array([[rng.choice([-1.0, 1.0]) * rho]]))
            size += 1
    d = np.zeros((n, n))
    i = 0
    for blk in blocks:
        k = blk.shape[0]
        d[i : i + k, i : i + k] = blk
        i += k
    q, _ = np.linalg.qr(rng.standard_normal((n, n)))
    v = q @ np.diag(rng.uniform(1.0, 10.0**0.5, n)) @ np.linalg.qr(rng.standard_normal((n, n)))[0]
    return v @ d @ np.linalg.inv(v)


def _usable(a_mat, alpha) -> bool:
    rep = matignon(a_mat, alpha=alpha)
    _, v = np.linalg.eig(a_mat)
    return min(abs(x) for x in rep.margins) >= DELTA and np.linalg.cond(v) <= 100


def test_sector_lmi_agrees_with_matignon_on_2000_random_matrices():
    """2000 matrices (sizes 2–6, 500 per α in {0.3, 0.5, 0.85, 0.99}); half built with an
    eigenvalue pair at angle απ/2 ± δ, δ ∈ [0.02, 0.15] rad. Tolerance: matrices with an
    eigenvalue within δ = 0.02 rad of the boundary, or eigenvector condition > 100, are
    excluded (redrawn); every remaining verdict must be decided and equal Matignon's."""
    rng = np.random.default_rng(20101)
    counts = {True: 0, False: 0}
    for idx in range(2000):
        alpha = ALPHAS[idx % 4]
        n = 2 + idx % 5
        while True:
            if idx % 2:
                a_mat = _near_boundary(rng, n, alpha)
            else:
                a_mat = rng.standard_normal((n, n)) + rng.uniform(-1.5, 0.5) * np.eye(n)
            if _usable(a_mat, alpha):
                break
        res = fo_stable(a_mat, alpha)
        expected = matignon(a_mat, alpha=alpha).stable
        assert res.stable is expected, (idx, alpha, a_mat, res.reasons)
        assert res.agrees
        counts[expected] += 1
        if expected:
            assert _certificate_holds(a_mat, alpha, res)
        else:
            assert res.gamma_upper < 0 and res.multiplier is not None
    assert min(counts.values()) >= 500  # both verdicts well represented


@pytest.mark.parametrize(
    "a_mat",
    [
        A_PAPER,  # eigenvalues 0.5 ± 0.866i: |arg| = 60°
        np.array([[math.cos(1.2), -math.sin(1.2)], [math.sin(1.2), math.cos(1.2)]]) * 3.0,  # 68.8°
        np.array([[0.5, 2.0, 0.0], [-1.0, 0.0, 0.0], [0.0, 1.0, -2.0]]),  # 79.8° and 180°
    ],
)
def test_stable_at_half_unstable_at_095(a_mat):
    """Hand-made: every |arg λ| lies strictly between 0.5·90° = 45° and 0.95·90° = 85.5°."""
    args = np.abs(np.angle(np.linalg.eigvals(a_mat)))
    assert np.all(args > math.radians(45) + DELTA)
    assert np.any(args < math.radians(85.5) - DELTA)
    low, high = fo_stable(a_mat, 0.5), fo_stable(a_mat, 0.95)
    assert low.stable is True and _certificate_holds(a_mat, 0.5, low)
    assert high.stable is False and high.gamma_upper < 0
    assert low.agrees and high.agrees


def test_scs_path_gives_the_same_verdicts():
    for alpha, expected in ((0.5, True), (0.85, False)):
        res = fo_stable(A_PAPER, alpha, solver="scs")
        assert res.stable is expected and res.solver == "SCS" and res.agrees
        if expected:
            assert _certificate_holds(A_PAPER, alpha, res)


def test_alpha_one_is_lyapunov():
    a_mat = np.array([[-1.0, 3.0], [0.0, -2.0]])
    res = fo_stable(a_mat, 1.0)
    assert res.stable is True
    # at α = 1, M = X_R and AX_R + X_RAᵀ ≺ 0 with X_R ≻ 0 is Lyapunov's inequality
    np.testing.assert_allclose(res.M, res.X_re, atol=1e-12)
    assert np.linalg.eigvalsh(res.X_re)[0] > 0
    assert fo_stable(-a_mat, 1.0).stable is False


def test_dual_matrix_identity():
    """⟨Z, −(AM + MᵀAᵀ)⟩ = ⟨C, H⟩ for random A, Z ⪰ 0, X_R symmetric, X_I skew."""
    rng = np.random.default_rng(3)
    for alpha in (0.2, 0.7, 1.0):
        n = 4
        a_mat = rng.standard_normal((n, n))
        g = rng.standard_normal((n, n))
        z = g @ g.T
        xr = rng.standard_normal((n, n))
        xr = xr + xr.T
        xi = rng.standard_normal((n, n))
        xi = xi - xi.T
        a, b = _ab(alpha)
        m = a * xr - b * xi
        lhs = np.sum(z * -(a_mat @ m + m.T @ a_mat.T))
        c = sector_lmi_dual_matrix(a_mat, z, alpha)
        rhs = np.sum(c * np.block([[xr, -xi], [xi, xr]]))
        assert lhs == pytest.approx(rhs, rel=1e-12, abs=1e-12)
        np.testing.assert_allclose(c, c.T)


def _controllable(a_mat, b_mat) -> bool:
    n = a_mat.shape[0]
    ctrb = np.hstack([np.linalg.matrix_power(a_mat, k) @ b_mat for k in range(n)])
    return np.linalg.matrix_rank(ctrb) == n


@pytest.mark.parametrize("alpha,decay", [(0.5, 0.0), (0.85, 0.0), (0.85, 0.3), (0.99, 0.5)])
def test_state_feedback_confirmed_by_matignon(alpha, decay):
    rng = np.random.default_rng(int(alpha * 100) + int(decay * 10))
    for trial in range(6):
        n, m = 2 + trial % 3, 1 + trial % 2
        while True:
            a_mat = rng.standard_normal((n, n)) + 0.5 * np.eye(n)  # mostly open-loop unstable
            b_mat = rng.standard_normal((n, m))
            if _controllable(a_mat, b_mat):
                break
        res = fo_state_feedback(a_mat, b_mat, alpha, decay=decay)
        assert res.ok and res.feasible is True, res.reasons
        acl = a_mat + b_mat @ res.K
        shifted_args = np.abs(np.angle(np.linalg.eigvals(acl) + decay))
        assert np.all(shifted_args > alpha * math.pi / 2)  # independent of lmi.matignon
        assert matignon(acl + decay * np.eye(n), alpha=alpha).stable
        assert res.margin == pytest.approx(
            float(np.min(shifted_args)) - alpha * math.pi / 2, abs=1e-9
        )


def test_state_feedback_infeasible_for_uncontrollable_unstable_mode():
    c, s = math.cos(0.5), math.sin(0.5)  # |arg| = 28.6° < 0.85·90°: unstable at α = 0.85
    a_mat = np.array([[c, -s, 0.0], [s, c, 1.0], [0.0, 0.0, 2.0]]).T  # block (0,1) unreachable
    b_mat = np.array([[0.0], [0.0], [1.0]])
    # left eigenvectors of the rotation block satisfy wᵀB = 0: the pair is not stabilisable
    res = fo_state_feedback(a_mat, b_mat, 0.85)
    assert not res.ok and res.feasible is False and res.K is None
    w, lam = res.witness.w, res.witness.eigenvalue
    assert abs(abs(np.angle(lam)) - 0.5) < 1e-9
    assert np.linalg.norm(w @ a_mat - lam * w) < 1e-9 and np.linalg.norm(w @ b_mat) < 1e-9
    # the same uncontrollable block is harmless when it is stable: K exists
    stable_block = a_mat.copy()
    stable_block[:2, :2] = -stable_block[:2, :2]
    ok = fo_state_feedback(stable_block, b_mat, 0.85)
    assert ok.ok and ok.witness is None


def test_bad_inputs_and_unknown_keywords():
    with pytest.raises(LmiError, match="alpha"):
        fo_stable(A_PAPER, 1.5)
    with pytest.raises(LmiError, match="kappa"):
        fo_stable(A_PAPER, 0.5, kappa=1.0)
    with pytest.raises(LmiError, match="^b:"):
        fo_state_feedback(A_PAPER, np.ones((2, 1)), 0.5)
    with pytest.raises(LmiError, match="decay"):
        fo_state_feedback(A_PAPER, np.ones((3, 1)), 0.5, decay=-1.0)
    with pytest.raises(LmiError, match="solver"):
        fo_stable(A_PAPER, 0.5, solver="mosek")
    with pytest.raises(TypeError):
        fo_stable(A_PAPER, 0.5, margin=1.0)  # type: ignore[call-arg]
    with pytest.raises(TypeError):
        fo_state_feedback(A_PAPER, np.ones((3, 1)), 0.5, rate=1.0)  # type: ignore[call-arg]
