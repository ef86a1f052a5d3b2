"""SDP cross-check of the Lyapunov certificate of Theorem 1 (cvxpy; Clarabel or SCS).

Feasibility problem: find symmetric P ⪰ εI with PΩ₁ + Ω₁ᵀP = I. Its only solution is the P of
:mod:`lmi.lyapunov`, so solving it by a conic solver is an independent path to the same matrix.

Formulation. The equality is symmetric, so only its upper triangle (with the diagonal) is imposed:
Q(Q+1)/2 rows of a sparse operator ``L_ut`` acting on vec(P), built directly from the nonzeros of
Ω₁ (each row touches about 2·(in-degree + 1) entries). Imposing all Q² rows makes the equality
rank-deficient: in our runs Clarabel then stopped with a solver error at Q = 100 (after 8.5 s),
where the upper-triangle form solves (45 s, agreement 1e-13).

Solvers (measured on 2 cores, random sparse digraphs, see ``benchmarks/bench_lmi.py``):

- Clarabel (interior point) is accurate but each iteration factors a KKT system whose PSD block
  is a dense (Q(Q+1)/2)² matrix, i.e. O(Q⁶) flops: ≈0.5 s at Q = 40, ≈12 s at Q = 80, 39–45 s
  at Q = 100. It is used up to ``clarabel_max_size`` (default 40).
- SCS (first-order ADMM) with its indirect (conjugate gradient) linear solver only needs one
  Q×Q eigendecomposition and a few sparse products per iteration: ≈0.4 s at Q = 100, ≈5 s at
  Q = 300. It is used above ``clarabel_max_size`` and as the fallback of Clarabel, at tolerance
  1e-10.

The solver's status is reported but not trusted: the residual, λ_min and the agreement
``‖P_sdp − P_direct‖_F / ‖P_direct‖_F`` are computed here. Above ``max_size`` (default 300) the
cross-check is skipped with a reason; the direct certificate is then the only check.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

from lmi._certify import check_solver, solve_problem
from lmi.errors import LmiError
from lmi.lyapunov import as_square_matrix, lyapunov_certificate

__all__ = ["SdpCrossCheck", "sdp_cross_check", "lyapunov_operator_upper"]


@dataclass(frozen=True)
class SdpCrossCheck:
    """Outcome of :func:`sdp_cross_check`.

    Attributes
    ----------
    P : ndarray or None
        The solver's P (symmetrised), or None when skipped or every solver failed.
    solver : str or None
        Solver whose answer is reported.
    status : str or None
        That solver's own status string (informational).
    residual : float
        ``‖PΩ₁ + Ω₁ᵀP − I‖_F / ‖I‖_F`` computed here (nan if no P).
    lambda_min : float
        λ_min of the solver's P (nan if no P).
    agreement : float
        ``‖P_sdp − P_direct‖_F / ‖P_direct‖_F`` (nan if no P).
    ok : bool
        Residual ≤ rtol, λ_min ≥ ε (to rounding) and agreement ≤ agree_tol.
    skipped : bool
        True when Q > max_size.
    reasons : tuple of str
        Why not ok / skipped, and solver failures met on the way.
    seconds : float
        Wall time of formulation and solves.
    size : int
        Q.
    """

    P: np.ndarray | None
    solver: str | None
    status: str | None
    residual: float
    lambda_min: float
    agreement: float
    ok: bool
    skipped: bool
    reasons: tuple[str, ...]
    seconds: float
    size: int


def lyapunov_operator_upper(omega1: np.ndarray) -> tuple[sp.csr_matrix, np.ndarray]:
    """Sparse rows of vec(P) ↦ upper triangle of PΩ₁ + Ω₁ᵀP, and the matching rows of vec(I).

    Row (i, j), i ≤ j (``np.triu_indices`` order) is Σ_k P_ik Ω_kj + Σ_k Ω_ki P_kj; vec is
    column-major (P_ab at a + Q·b).
    """
    om = np.asarray(omega1, dtype=float)
    q = om.shape[0]
    iu, ju = np.triu_indices(q)
    m = iu.size
    oc = sp.csc_matrix(om)
    rows, cols, vals = [], [], []
    # first pass: Σ_k P[i, k] Ω[k, j] (nonzeros of column j); second: Σ_k Ω[k, i] P[k, j]
    for column, fixed, first in ((ju, iu, True), (iu, ju, False)):
        cnt = np.diff(oc.indptr)[column]
        r = np.repeat(np.arange(m), cnt)
        offsets = np.arange(cnt.sum()) - np.repeat(np.cumsum(cnt) - cnt, cnt)
        pos = np.repeat(oc.indptr[column], cnt) + offsets
        k = oc.indices[pos]
        f = np.repeat(fixed, cnt)
        rows.append(r)
        vals.append(oc.data[pos])
        cols.append(f + q * k if first else k + q * f)
    lop = sp.csr_matrix(
        (np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))), shape=(m, q * q)
    )
    return lop, (iu == ju).astype(float)


#: SCS tolerance of the cross-check (its answer must agree with the direct P to ``agree_tol``).
SCS_EPS = 1e-10


def _solve(solver: str, om: np.ndarray, eps: float) -> tuple[np.ndarray | None, str]:
    import cvxpy as cp  # heavy import, only when a cross-check runs

    q = om.shape[0]
    lop, rhs = lyapunov_operator_upper(om)
    p = cp.Variable((q, q), symmetric=True)
    prob = cp.Problem(cp.Minimize(0), [lop @ cp.vec(p, order="F") == rhs, p >> eps * np.eye(q)])
    status = solve_problem(prob, solver, eps=SCS_EPS)
    val = None if p.value is None else np.array(p.value, dtype=float)
    return val, status


def sdp_cross_check(
    omega1: object,
    *,
    p_direct: object | None = None,
    eps: float = 1e-8,
    solver: str = "auto",
    max_size: int = 300,
    clarabel_max_size: int = 40,
    rtol: float = 1e-7,
    agree_tol: float = 1e-6,
) -> SdpCrossCheck:
    """Solve the SDP "P ⪰ εI, PΩ₁ + Ω₁ᵀP = I" and compare it with the direct solution.

    Parameters
    ----------
    omega1 : array_like (Q, Q)
        Follower block Ω₁ (Lemma 6).
    p_direct : array_like (Q, Q), optional
        The direct solution; computed with :func:`lmi.lyapunov.lyapunov_certificate` if omitted
        (which raises NotPositiveStableError when Ω₁ is not positive stable).
    eps : float
        The ε of P ⪰ εI.
    solver : {"auto", "clarabel", "scs"}
        "auto": Clarabel for Q ≤ clarabel_max_size, else SCS. Each falls back to the other
        (Clarabel only up to clarabel_max_size) when it fails or its answer fails our checks.
    max_size : int
        Skip (with a reason) above this Q.
    clarabel_max_size : int
        Largest Q given to Clarabel (its cost grows as Q⁶).
    rtol, agree_tol : float
        Largest accepted residual and relative disagreement with ``p_direct``.

    Returns
    -------
    SdpCrossCheck
    """
    om = as_square_matrix(omega1, "omega1")
    q = om.shape[0]
    check_solver(solver)
    if not eps > 0:
        raise LmiError("eps", f"expected eps > 0, got {eps}")
    if q > max_size:
        return _skipped(q, max_size)
    start = time.perf_counter()
    pd = _direct(om, p_direct)
    if solver == "scs" or (solver == "auto" and q > clarabel_max_size):
        order = ["SCS"] + (["CLARABEL"] if q <= clarabel_max_size else [])
    else:
        order = ["CLARABEL", "SCS"]
    notes: list[str] = []
    best: tuple | None = None
    for name in order:
        try:
            val, status = _solve(name, om, eps)
        except Exception as exc:  # cvxpy.SolverError and solver crashes alike
            notes.append(f"{name} failed: {type(exc).__name__}: {exc}")
            continue
        if val is None:
            notes.append(f"{name} returned no solution (status {status})")
            continue
        p, resid, lam, agree, fails = _judge(
            name, val, om, pd, eps=eps, rtol=rtol, agree_tol=agree_tol
        )
        best = (p, name, status, resid, lam, agree, fails)
        if not fails:
            break
        notes.extend(fails)
    seconds = time.perf_counter() - start
    if best is None:
        nan = float("nan")
        return SdpCrossCheck(
            None, None, None, nan, nan, nan, False, False, tuple(notes), seconds, q
        )
    p, name, status, resid, lam, agree, fails = best
    p.setflags(write=False)
    return SdpCrossCheck(
        p, name, status, resid, lam, agree, not fails, False, tuple(notes), seconds, q
    )


def _skipped(q: int, max_size: int) -> SdpCrossCheck:
    """The answer above ``max_size``: no SDP, with the reason."""
    nan = float("nan")
    return SdpCrossCheck(
        None,
        None,
        None,
        nan,
        nan,
        nan,
        False,
        True,
        (
            f"Q = {q} > max_size = {max_size}. The SDP has Q(Q+1)/2 = "
            f"{q * (q + 1) // 2} unknowns; Clarabel factors a dense block of that size per "
            "iteration (O(Q^6)) and SCS needs a QxQ eigendecomposition per iteration (about "
            "5 s at Q = 300); the direct certificate stands alone above this size",
        ),
        0.0,
        q,
    )


def _direct(om: np.ndarray, p_direct: object | None) -> np.ndarray:
    """The direct P to compare with: given (checked), or from :func:`lyapunov_certificate`."""
    if p_direct is None:
        return np.array(lyapunov_certificate(om).P)
    pd = as_square_matrix(p_direct, "p_direct")
    if pd.shape != om.shape:
        raise LmiError("p_direct", f"expected shape {om.shape}, got {pd.shape}")
    return pd


def _judge(
    name: str,
    val: np.ndarray,
    om: np.ndarray,
    pd: np.ndarray,
    *,
    eps: float,
    rtol: float,
    agree_tol: float,
) -> tuple[np.ndarray, float, float, float, list[str]]:
    """A solver's P checked here, not by its status: (P symmetrised, residual, λ_min,
    agreement with the direct P, the failed checks)."""
    q = om.shape[0]
    p = 0.5 * (val + val.T)
    resid = float(np.linalg.norm(p @ om + om.T @ p - np.eye(q))) / np.sqrt(q)
    lam = float(np.linalg.eigvalsh(p)[0])
    agree = float(np.linalg.norm(p - pd) / np.linalg.norm(pd))
    fails = []
    if not resid <= rtol:
        fails.append(f"{name}: residual {resid:.3g} > {rtol:.3g}")
    if not lam >= eps * (1 - 1e-6) - 1e-12:
        fails.append(f"{name}: lambda_min {lam:.3g} < eps {eps:.3g}")
    if not agree <= agree_tol:
        fails.append(f"{name}: agreement {agree:.3g} > {agree_tol:.3g}")
    return p, resid, lam, agree, fails
