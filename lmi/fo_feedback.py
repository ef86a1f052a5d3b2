"""State feedback u = Kx that puts A + BK in the stable sector of order α (Sabatier's LMI).

Synthesis (:func:`fo_state_feedback`): with N = K M the closed-loop condition
(A + BK)M + Mᵀ(A + BK)ᵀ ≺ 0 becomes A M + MᵀAᵀ + B N + NᵀBᵀ ≺ 0, linear in (X_R, X_I, N);
H ≻ 0 makes the symmetric part a·X_R of M positive definite, so M is invertible and
K = N M⁻¹. A decay d ≥ 0 replaces A by A + dI: the eigenvalues of A + BK then satisfy
|arg(λ + d)| > απ/2, a region inside the stable one, at distance ≥ d·sin(απ/2) from its
boundary. No K exists exactly when an uncontrollable mode of (A + dI, B) lies in the closed
unstable sector (PBH test); that mode is then returned as the witness.

The LMI, its real form and why it certifies stability are in :mod:`lmi.fo_lmi`; K is confirmed
independently, by Matignon's test on A + BK + dI and the closed-loop LMI recomputed in numpy.

Ill-conditioned pairs. A controllable pair whose controllability matrix is badly conditioned
(cond ~ 1e4: A = diag(1, 1.1, 1.2, 1.3), B = 1) needs a large K (‖K‖ ~ 1e4), and the synthesis
SDP is then beyond what Clarabel and SCS resolve. When PBH excludes no K but the SDP gives
none, :func:`scipy.signal.place_poles` places the poles of A + dI + BK at the eigenvalues of
A + dI mirrored into the left half-plane (−|Re μ| − 0.01 max(1, |μ|) + j Im μ: |arg| > π/2,
inside every sector, and the smallest move: ‖K‖ = 2.1e4 on that example); that K is confirmed
the same way -- Matignon's test, and the LMI of (A + BK + dI) with the certificate X_I = 0 and
X_R a Lyapunov solution of (A + BK + dI) X_R + X_R (·)ᵀ = −I, of the balanced matrix mapped
back or plain (at X_I = 0 the sector LMI is a times Lyapunov's) -- and reported with
``method = "place_poles"``. If that fails too, the
result says "ill-conditioned" with the norm of the placed K.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np

from lmi._certify import check_solver, solve_problem
from lmi.errors import LmiError
from lmi.fo_lmi import _ab, _check_alpha, _order, _sector_problem, _shifted_certificate
from lmi.lyapunov import as_square_matrix
from lmi.matignon import matignon

__all__ = ["FoStateFeedback", "UncontrollableMode", "fo_state_feedback"]


@dataclass(frozen=True)
class UncontrollableMode:
    """PBH witness: wᵀ(A + dI) ≈ λwᵀ and wᵀB ≈ 0 with |arg λ| ≤ απ/2, ‖w‖ = 1.

    Every K leaves λ an eigenvalue of A + BK + dI (wᵀ(A + BK + dI) = λwᵀ), so no K works.
    ``residual`` is σ_min([A + dI − λI, B]).
    """

    eigenvalue: complex
    w: np.ndarray
    residual: float


@dataclass(frozen=True)
class FoStateFeedback:
    """Outcome of :func:`fo_state_feedback`.

    Attributes
    ----------
    ok : bool
        K found and confirmed: Matignon's test on A + BK + dI passes and the LMI certificate
        passes its numpy check.
    feasible : bool or None
        True: K confirmed; False: an uncontrollable mode in the unstable sector (``witness``);
        None: the solver found no confirmed K although PBH shows none is excluded.
    K : ndarray (m, n) or None
    closed_loop_eigenvalues : tuple of complex
        Eigenvalues of A + BK (empty without K).
    margin : float
        min |arg(λ + d)| − απ/2 over those eigenvalues (radians; nan without K).
    lmi_max_eig : float
        λ_max of the closed-loop LMI (A + BK + dI)M + Mᵀ(·)ᵀ, computed here (nan without K).
    gain_norm : float
        ‖K‖₂.
    witness : UncontrollableMode or None
    alpha, decay : float
    solver, status : str or None
    reasons : tuple of str
    seconds : float
    method : str
        ``"lmi"`` (the synthesis SDP) or ``"place_poles"`` (the fallback for an ill-conditioned
        pair, module docstring); ``"none"`` without K.
    """

    ok: bool
    feasible: bool | None
    K: np.ndarray | None
    closed_loop_eigenvalues: tuple[complex, ...]
    margin: float
    lmi_max_eig: float
    gain_norm: float
    witness: UncontrollableMode | None
    alpha: float
    decay: float
    solver: str | None
    status: str | None
    reasons: tuple[str, ...]
    seconds: float
    method: str = "lmi"


def _pbh_witness(ad: np.ndarray, b_mat: np.ndarray, alpha: float) -> UncontrollableMode | None:
    n = ad.shape[0]
    # A and B scaled apart: one scale for [A, B] called B = I uncontrollable when |A| ~ 1e12
    sa = max(1.0, float(np.linalg.norm(ad, 2)))
    sb = max(float(np.linalg.norm(b_mat, 2)), np.finfo(float).tiny)
    thr = alpha * math.pi / 2
    for lam in np.linalg.eigvals(ad):
        if lam != 0 and abs(math.atan2(lam.imag, lam.real)) > thr:
            continue  # in the stable region: harmless even if uncontrollable
        u, s, _ = np.linalg.svd(np.hstack([(ad - lam * np.eye(n)) / sa,
                                           b_mat.astype(complex) / sb]))  # fmt: skip
        if s[-1] <= 1e-9:
            return UncontrollableMode(complex(lam), u[:, -1].conj(), float(s[-1]))
    return None


def fo_state_feedback(
    a: object, b: object, alpha: float, *, decay: float = 0.0, solver: str = "auto"
) -> FoStateFeedback:
    """State feedback u = Kx with A + BK in the stable sector of order α, with a decay margin.

    Solves (module docstring for the change of variables N = K M)

        minimise ν + μ  subject to  I ⪯ H ⪯ νI,  (A + dI)M + Mᵀ(A + dI)ᵀ + BN + NᵀBᵀ ⪯ −εI,
                                    ‖N‖₂ ≤ μ,      (ε = 0.01)

    (H ⪰ I fixes the scale of the cone; the objective keeps H well conditioned and the gain
    moderate; if no confirmed K comes out, the same without μ), then K = N M⁻¹, confirmed by
    Matignon's test on A + BK + dI and by the closed-loop LMI recomputed in numpy.

    Parameters
    ----------
    a : array_like (n, n)
    b : array_like (n, m)
    alpha : float
        0 < α ≤ 1.
    decay : float
        d ≥ 0: require |arg(λ + d)| > απ/2 for every eigenvalue λ of A + BK.
    solver : {"auto", "clarabel", "scs"}

    Returns
    -------
    FoStateFeedback
    """
    start = time.perf_counter()
    am = as_square_matrix(a, "a")
    n = am.shape[0]
    bm = _input_matrix(b, n)
    al = _check_alpha(alpha)
    if not (isinstance(decay, (int, float)) and math.isfinite(decay) and decay >= 0):
        raise LmiError("decay", f"expected a finite number >= 0, got {decay!r}")
    check_solver(solver)
    ad = am + decay * np.eye(n)
    witness = _pbh_witness(ad, bm, al)
    notes: list[str] = []
    k_gain = None
    res: tuple = ((), math.nan, math.nan, math.nan)
    name = status = None
    if witness is not None:
        notes.append(
            f"uncontrollable mode lambda = {witness.eigenvalue:.4g} of A + {decay:g} I "
            f"in the unstable sector |arg| <= {al:g} pi/2 (PBH residual "
            f"{witness.residual:.2g}): no K exists"
        )
    else:
        k_gain, res, name, status = _synthesise(am, ad, bm, al, decay, solver, notes)
    method = "lmi" if k_gain is not None else "none"
    if k_gain is None and witness is None:  # controllable, but the SDP resolved no K
        k_gain, placed = _placed(am, bm, al, decay, notes)
        if k_gain is not None:
            res, method, name, status = placed, "place_poles", "place_poles", "confirmed"
    ok = k_gain is not None
    feasible = True if ok else (False if witness is not None else None)
    if k_gain is not None:
        k_gain.setflags(write=False)
    eigs, margin, top, gnorm = res if ok else ((), math.nan, math.nan, math.nan)
    return FoStateFeedback(
        ok=ok,
        feasible=feasible,
        K=k_gain,
        closed_loop_eigenvalues=eigs,
        margin=margin,
        lmi_max_eig=top,
        gain_norm=gnorm,
        witness=witness,
        alpha=al,
        decay=float(decay),
        solver=name,
        status=status,
        reasons=tuple(notes),
        seconds=time.perf_counter() - start,
        method=method,
    )


def _placed(am, bm, alpha, decay, notes: list[str]) -> tuple:
    """``(K, checks)`` by pole placement (module docstring), confirmed by Matignon and the
    Lyapunov form of the sector LMI; ``(None, None)`` with a note saying why not."""
    from scipy.linalg import matrix_balance, solve_continuous_lyapunov
    from scipy.signal import place_poles

    n = am.shape[0]
    ad = am + decay * np.eye(n)
    size = max(1.0, float(np.linalg.norm(ad, 2)))
    # the open-loop poles mirrored into the left half-plane (|arg| > pi/2 > alpha pi/2): the
    # smallest move, so the smallest K; nudged apart where one input cannot place a repeat
    mu = np.linalg.eigvals(ad)
    poles = -np.abs(mu.real) - 0.01 * np.maximum(1.0, np.abs(mu)) + 1j * mu.imag
    if len(np.unique(np.round(poles, 9))) < n:
        poles = poles - 1e-3 * size * np.arange(n)
    poles = np.real_if_close(poles)
    try:
        with np.errstate(all="ignore"):
            k_gain = -np.asarray(place_poles(ad, bm, poles).gain_matrix, dtype=float)
    except (ValueError, np.linalg.LinAlgError) as exc:
        notes.append(f"place_poles failed: {exc}")
        return None, None
    if not np.all(np.isfinite(k_gain)):
        notes.append("place_poles returned a non-finite K")
        return None, None
    gnorm = float(np.linalg.norm(k_gain, 2))
    acl = am + bm @ k_gain
    shifted = acl + decay * np.eye(n)
    rep = matignon(shifted, alpha=alpha)
    top = math.nan
    try:  # Lyapunov certificates (X_I = 0): of the balanced matrix mapped back, and plain
        bal, tr = matrix_balance(shifted)
        for xr in (tr @ solve_continuous_lyapunov(bal, -np.eye(n)) @ tr.T,
                   solve_continuous_lyapunov(shifted, -np.eye(n))):  # fmt: skip
            top = _shifted_certificate(shifted, alpha, xr, np.zeros((n, n)))[3]
            if top < 0:
                break
    except (ValueError, np.linalg.LinAlgError):
        pass
    if not (rep.stable and top < 0):
        notes.append(f"ill-conditioned: K exists (PBH) with |K| ~ {gnorm:.3g} by pole placement, "
                     f"but it is not confirmed (Matignon {'passes' if rep.stable else 'fails'}, "
                     f"LMI lambda_max {top:.3g})")  # fmt: skip
        return None, None
    notes.append(f"ill-conditioned pair: the synthesis SDP gave no K; pole placement gives "
                 f"|K| = {gnorm:.3g}, confirmed by Matignon and the LMI")  # fmt: skip
    eigs = tuple(complex(z) for z in np.linalg.eigvals(acl))
    return k_gain, (eigs, rep.min_margin, top, gnorm)


def _input_matrix(b: object, n: int) -> np.ndarray:
    """B as a finite (n, m) float matrix (a vector of length n is one column)."""
    try:
        bm = np.array(b, dtype=float)
    except (TypeError, ValueError) as exc:
        raise LmiError("b", f"expected a real matrix, got {type(b).__name__}") from exc
    if bm.ndim == 1:
        bm = bm.reshape(n, 1) if bm.size == n else bm
    if bm.ndim != 2 or bm.shape[0] != n or bm.shape[1] == 0 or not np.all(np.isfinite(bm)):
        raise LmiError("b", f"expected a finite ({n}, m) matrix, got shape {bm.shape}")
    return bm


def _synthesise(
    am: np.ndarray,
    ad: np.ndarray,
    bm: np.ndarray,
    al: float,
    decay: float,
    solver: str,
    notes: list[str],
) -> tuple:
    """Solve the synthesis SDP of :func:`fo_state_feedback` with each solver and objective in
    turn until :func:`_confirm` accepts K; return (K or None, the checks of the last K tried,
    the last solver tried, its last status). Failures are appended to ``notes``."""
    n = am.shape[0]
    cp, xr, xi, h, m, lmi = _sector_problem(ad, al)  # ad = A + dI
    nvar = cp.Variable((bm.shape[1], n))
    nu, mu = cp.Variable(), cp.Variable()
    cl = lmi + bm @ nvar + nvar.T @ bm.T
    e2 = np.eye(2 * n)
    cons = [
        h >> e2,
        nu * e2 - h >> 0,
        -cl - 1e-2 * np.eye(n) >> 0,
        cp.bmat([[mu * np.eye(bm.shape[1]), nvar], [nvar.T, mu * np.eye(n)]]) >> 0,
    ]
    res: tuple = ((), math.nan, math.nan, math.nan)
    name = status = None
    # the gain bound μ first; without it if that fails (badly conditioned H: cond ~ 1e5
    # for some random n = 4, m = 1 pairs at α = 0.99, d = 0.5, where Clarabel stopped)
    attempts = [(name, obj) for obj in ("nu+mu", "nu") for name in _order(solver)]
    for name, obj in attempts:
        prob = cp.Problem(
            cp.Minimize(nu + mu if obj == "nu+mu" else nu), cons if obj == "nu+mu" else cons[:3]
        )
        try:
            status = solve_problem(prob, name)
        except Exception as exc:  # cvxpy.SolverError and solver crashes alike
            notes.append(f"{name} ({obj}) failed: {type(exc).__name__}: {exc}")
            continue
        if xr.value is None or nvar.value is None:
            notes.append(f"{name} ({obj}) returned no point (status {status})")
            continue
        k_try, res, fails = _confirm(am, bm, al, decay, xr.value, xi.value, nvar.value)
        if not fails:
            return k_try, res, name, status
        notes.extend(f"{name} ({obj}): {f}" for f in fails)
    return None, res, name, status


def _confirm(am, bm, alpha, decay, xr_val, xi_val, n_val):
    """K = N M⁻¹ and its independent checks: Matignon on A + BK + dI, and the LMI in numpy."""
    n = am.shape[0]
    a, b = _ab(alpha)
    xr = 0.5 * (xr_val + xr_val.T)
    xi = 0.5 * (xi_val - xi_val.T)
    m = a * xr - b * xi
    k_gain = np.linalg.solve(m.T, np.asarray(n_val, dtype=float).T).T  # K M = N
    acl = am + bm @ k_gain
    shifted = acl + decay * np.eye(n)
    rep = matignon(shifted, alpha=alpha)
    eigs = tuple(complex(z) for z in np.linalg.eigvals(acl))
    _, _, _, top = _shifted_certificate(shifted, alpha, xr, xi)
    fails = []
    if not rep.stable:
        fails.append(f"Matignon rejects A + BK + dI (min margin {rep.min_margin:.3g} rad)")
    if not top < 0:
        fails.append(f"closed-loop LMI lambda_max = {top:.3g} is not < 0")
    return k_gain, (eigs, rep.min_margin, top, float(np.linalg.norm(k_gain, 2))), fails
