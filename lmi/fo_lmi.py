"""Stability of D^α x = A x (0 < α ≤ 1) by LMI, and state feedback that achieves it.

Matignon's theorem (:mod:`lmi.matignon`): D^α x = A x is asymptotically stable iff every
eigenvalue satisfies |arg λ| > απ/2. For 0 < α < 1 that region is not convex, so no LMI in a
real symmetric X describes it; Sabatier, Moze & Farges (2010, "LMI stability conditions for
fractional order systems", Comput. Math. Appl. 59) state it with a complex Hermitian X:

    stable  ⇔  ∃ X = X* ≻ 0 (complex n×n):  A(rX + r̄X̄) + (rX + r̄X̄)ᵀAᵀ ≺ 0,  r = e^{jθ},
    θ = (1 − α)π/2.

Real form used here. Write X = X_R + jX_I (X_R symmetric, X_I skew-symmetric) and
a = cos θ = sin(απ/2), b = sin θ = cos(απ/2). Then rX + r̄X̄ = 2 Re(rX) = 2M with

    M = a·X_R − b·X_I,    X ≻ 0  ⇔  H = [[X_R, −X_I], [X_I, X_R]] ≻ 0 (2n×2n, real),

and the condition reads A M + MᵀAᵀ ≺ 0. At α = 1, b = 0 and M = X_R: Lyapunov's inequality.

Why it certifies stability (checked by the tests, used by the numerical checks below): for a
left eigenvector v*A = λv*, v*(AM + MᵀAᵀ)v = 2 Re(λ m) with m = v*Mv = a p − j b s, where
p = v*X_R v and v*X_I v = js; H ⪰ 0 gives p ≥ |s| (from v and v̄), so |arg m| ≤ θ. Re(λm) < 0
then forces |arg λ| > π/2 − θ = απ/2. So H ⪰ 0 (not only ≻ 0) with AM + MᵀAᵀ ≺ 0 suffices.
The converse (a certificate exists for every sector-stable A) is the cited theorem; its text
could not be consulted while writing this, so it rests on the citation and on the agreement
with Matignon's test on 2000 random matrices (tests/lmi/test_lmi_fo.py).

Decision. The solutions form a cone, so they are normalised (tr H = 2n) and kept away from
singular H (H ⪰ I/κ): without that bound, an unstable A with one stable eigenvalue has the
degenerate H supported on the stable direction, γ* = 0 and no decision. The SDP

    maximise γ  subject to  −(AM + MᵀAᵀ) ⪰ γI,  H ⪰ I/κ,  tr X_R = n

is solved (Clarabel; SCS if undecided). The primal point is checked in numpy (H shifted to
H ⪰ 0 if the solver left it slightly indefinite, then λ_max(AM + MᵀAᵀ) < 0 proves stability).
The multiplier Z ⪰ 0 (tr Z = 1) of the first constraint gives, for every admissible H,
γ ≤ ⟨Z, −(AM + MᵀAᵀ)⟩ = ⟨C, H⟩ ≤ tr C/κ + 2n(1 − 1/κ)·λ_max(C) =: γ_up, with
C = ½[[a·G_s, b·G_k], [−b·G_k, a·G_s]], G = −2AᵀZ and G_s, G_k its symmetric and skew parts
(:func:`sector_lmi_dual_matrix`). γ_up < 0 proves that no certificate with λ_min(H) ≥ 1/κ
(tr H = 2n) exists. So ``stable = False`` is exact about the LMI only within that class: a stable
A whose certificates all have cond(H) ≳ 2nκ (eigenvalues within about 1/κ of the boundary, or
badly conditioned eigenvectors) is reported False, and ``agrees`` with Matignon's test flags it.

Synthesis of a state feedback K by the same LMI: :mod:`lmi.fo_feedback` (its names are
re-exported here).
"""

from __future__ import annotations

import contextlib
import math
import threading
import time
from dataclasses import dataclass

import numpy as np

from lmi._certify import check_solver, psd_part, rounding, solve_problem
from lmi.errors import LmiError
from lmi.lyapunov import as_square_matrix
from lmi.matignon import MatignonReport, matignon

# The state feedback built on this LMI is in :mod:`lmi.fo_feedback` (which imports this
# module; it is not re-exported here, so the two do not import each other).
__all__ = ["FoStability", "fo_stable", "sector_lmi_dual_matrix"]


@dataclass(frozen=True)
class FoStability:
    """Outcome of :func:`fo_stable`.

    Attributes
    ----------
    stable : bool or None
        True: the LMI certificate (X_R, X_I) passed the numpy check; False: the dual multiplier
        proved the LMI infeasible; None: neither (|γ*| below what the solver resolves).
    alpha : float
    gamma : float
        −λ_max(AM + MᵀAᵀ) of the checked certificate scaled to tr X_R = n (its sign is the
        verdict of the primal check; nan if the solver returned no point).
    gamma_upper : float
        The bound γ_up from the multiplier: negative proves that no certificate with
        H ⪰ I/κ, tr H = 2n exists (nan if not computed).
    X_re, X_im, M : ndarray or None
        The certificate: X_R (symmetric), X_I (skew), M = a·X_R − b·X_I (read-only).
    lmi_max_eig : float
        λ_max(AM + MᵀAᵀ) of the (shifted) certificate, computed here.
    multiplier : ndarray or None
        Z ⪰ 0, tr Z = 1, when the LMI is infeasible.
    matignon : MatignonReport
        The independent eigenvalue test.
    agrees : bool
        ``stable`` equals Matignon's verdict (False when undecided).
    solver, status : str or None
    reasons : tuple of str
    seconds : float
    """

    stable: bool | None
    alpha: float
    gamma: float
    gamma_upper: float
    X_re: np.ndarray | None
    X_im: np.ndarray | None
    M: np.ndarray | None
    lmi_max_eig: float
    multiplier: np.ndarray | None
    matignon: MatignonReport
    agrees: bool
    solver: str | None
    status: str | None
    reasons: tuple[str, ...]
    seconds: float


def _check_alpha(alpha: object) -> float:
    try:
        al = float(alpha)  # type: ignore[arg-type]
    except (TypeError, ValueError) as exc:
        raise LmiError("alpha", f"expected a number in (0, 1], got {alpha!r}") from exc
    if not 0 < al <= 1:
        raise LmiError(
            "alpha",
            f"expected 0 < alpha <= 1 (the sector LMI of Sabatier et al. "
            f"covers this range), got {alpha!r}",
        )
    return al


def _ab(alpha: float) -> tuple[float, float]:
    theta = (1.0 - alpha) * math.pi / 2
    return math.cos(theta), math.sin(theta)


def _h_real(xr: np.ndarray, xi: np.ndarray) -> np.ndarray:
    return np.block([[xr, -xi], [xi, xr]])


def sector_lmi_dual_matrix(a_mat: np.ndarray, z: np.ndarray, alpha: float) -> np.ndarray:
    """C with ⟨Z, −(AM + MᵀAᵀ)⟩ = ⟨C, H⟩ for every X_R = X_Rᵀ, X_I = −X_Iᵀ (module doc)."""
    a, b = _ab(alpha)
    g = -2.0 * a_mat.T @ z
    gs, gk = 0.5 * (g + g.T), 0.5 * (g - g.T)
    return 0.5 * np.block([[a * gs, b * gk], [-b * gk, a * gs]])


def _sector_problem(a_mat: np.ndarray, alpha: float) -> tuple:
    import cvxpy as cp  # heavy import, only when an SDP runs

    n = a_mat.shape[0]
    a, b = _ab(alpha)
    xr = cp.Variable((n, n), symmetric=True)
    u = cp.Variable((n, n))
    xi = u - u.T  # skew by construction
    h = cp.bmat([[xr, -xi], [xi, xr]])
    m = a * xr - b * xi
    lmi = a_mat @ m + m.T @ a_mat.T
    return cp, xr, xi, h, m, lmi


def _shifted_certificate(a_mat, alpha, xr, xi):
    """Shift X_R so that H ⪰ 0 exactly (to rounding); return M and λ_max(AM + MᵀAᵀ)."""
    a, b = _ab(alpha)
    xi = 0.5 * (xi - xi.T)
    xr = 0.5 * (xr + xr.T)
    h = _h_real(xr, xi)
    lam_h = float(np.linalg.eigvalsh(h)[0])
    shift = max(0.0, -lam_h) + rounding(h)
    xr = xr + shift * np.eye(xr.shape[0])
    m = a * xr - b * xi
    lm = a_mat @ m + m.T @ a_mat.T
    return xr, xi, m, float(np.linalg.eigvalsh(lm)[-1]) + rounding(a_mat @ m)


def _order(solver: str) -> list[str]:
    return {"auto": ["CLARABEL", "SCS"], "clarabel": ["CLARABEL"], "scs": ["SCS"]}[solver]


_CACHE: dict[tuple[int, float, float], tuple] = {}
_CACHE_SIZE = 32
_LOCK = threading.Lock()


def _stability_problem(n: int, alpha: float, kappa: float) -> tuple:
    """The SDP of :func:`fo_stable` with A as a cvxpy Parameter, compiled once per (n, α, κ).

    Re-solving a compiled (DPP) problem took 2 ms against 15–25 ms with a fresh compile
    (n = 4, Clarabel), which is what makes the 2000-matrix cross-check with Matignon fast.
    """
    key = (n, alpha, kappa)
    entry = _CACHE.get(key)
    if entry is None:
        import cvxpy as cp  # heavy import, only when an SDP runs

        a_par = cp.Parameter((n, n))
        _, xr, xi, h, _, lmi = _sector_problem(a_par, alpha)
        g = cp.Variable()
        con = -lmi - g * np.eye(n) >> 0
        prob = cp.Problem(cp.Maximize(g), [con, h >> np.eye(2 * n) / kappa, cp.trace(xr) == n])
        entry = (prob, a_par, xr, xi, con)
        if len(_CACHE) >= _CACHE_SIZE:
            _CACHE.pop(next(iter(_CACHE)))
        _CACHE[key] = entry
    return entry


def _attempts(am: np.ndarray, alpha: float, kappa: float, solver: str, notes: list[str]):
    """Solve with each solver in turn; yield (name, status, X_R, X_I, Z) copies.

    The caller stops iterating once a verdict is decided, so later solvers are not run. The
    lock is held while a cached problem is in use (it stores parameter and variable values).
    """
    with _LOCK:
        prob, a_par, xr, xi, con = _stability_problem(am.shape[0], alpha, kappa)
        a_par.value = am
        for name in _order(solver):
            xr.value = None
            try:
                status = solve_problem(prob, name)
            except Exception as exc:  # cvxpy.SolverError and solver crashes alike
                notes.append(f"{name} failed: {type(exc).__name__}: {exc}")
                continue
            if xr.value is None:
                notes.append(f"{name} returned no point (status {status})")
                continue
            z = None if con.dual_value is None else np.array(con.dual_value, dtype=float)
            yield name, status, np.array(xr.value), np.array(xi.value), z


def _judge(
    am: np.ndarray,
    alpha: float,
    kappa: float,
    xr_val: np.ndarray,
    xi_val: np.ndarray,
    z_val: np.ndarray | None,
) -> tuple:
    """Check a solver's answer (module docstring): (verdict, (γ_low, γ_up, X_R, X_I, M, λ, Z))."""
    n = am.shape[0]
    r, i, mm, top = _shifted_certificate(am, alpha, xr_val, xi_val)
    g_low = -top * n / float(np.trace(r))
    z, g_up = None, math.nan
    if not top < 0 and z_val is not None:
        zz = psd_part(z_val)
        if np.trace(zz) > 0:
            z = zz / np.trace(zz)
            c = sector_lmi_dual_matrix(am, z, alpha)
            top_c = float(np.linalg.eigvalsh(c)[-1]) + rounding(c)
            g_up = float(np.trace(c)) / kappa + 2 * n * (1 - 1 / kappa) * top_c + rounding(c)
    verdict = True if top < 0 else (False if g_up < 0 else None)
    return verdict, (g_low, g_up, r, i, mm, top, z)


def fo_stable(a: object, alpha: float, *, kappa: float = 1e4, solver: str = "auto") -> FoStability:
    """Stability of D^α x = A x (0 < α ≤ 1) by the sector LMI (module docstring).

    Parameters
    ----------
    a : array_like (n, n)
        Real state matrix (e.g. the followers' linear part A_i of section 5).
    alpha : float
        Commensurate order, 0 < α ≤ 1 (α = 1: Lyapunov's AX + XAᵀ ≺ 0).
    kappa : float
        κ > 1 of the normalisation H ⪰ I/κ, tr H = 2n (module docstring).
    solver : {"auto", "clarabel", "scs"}
        "auto": Clarabel, then SCS if Clarabel's answer is undecided.

    Returns
    -------
    FoStability
        With Matignon's test beside it (``matignon``, ``agrees``).
    """
    start = time.perf_counter()
    am = as_square_matrix(a, "a")
    al = _check_alpha(alpha)
    check_solver(solver)
    if not (isinstance(kappa, (int, float)) and math.isfinite(kappa) and kappa > 1):
        raise LmiError("kappa", f"expected a finite number > 1, got {kappa!r}")
    mat = matignon(am, alpha=al)
    notes: list[str] = []
    best: tuple = (None, math.nan, math.nan, None, None, None, math.nan, None, None, None)
    attempts = contextlib.closing(_attempts(am, al, float(kappa), solver, notes))
    with attempts as tries:  # closing releases the lock when the loop stops early
        for name, status, xr_val, xi_val, z_val in tries:
            verdict, payload = _judge(am, al, float(kappa), xr_val, xi_val, z_val)
            best = (verdict, *payload, name, status)
            if verdict is not None:
                break
            notes.append(
                f"{name}: undecided, verified gamma in [{payload[0]:.3g}, {payload[1]:.3g}]"
            )
    verdict, g_low, g_up, r, i, mm, top, z, name, status = best
    for arr in (r, i, mm, z):
        if arr is not None:
            arr.setflags(write=False)
    agrees = verdict is not None and verdict == mat.stable
    if verdict is not None and not agrees:
        notes.append(
            f"LMI verdict {verdict} differs from Matignon's {mat.stable} (min margin "
            f"{mat.min_margin:.3g} rad): eigenvalues on or very near the boundary"
        )
    return FoStability(
        stable=verdict,
        alpha=al,
        gamma=g_low,
        gamma_upper=g_up,
        X_re=r,
        X_im=i,
        M=mm,
        lmi_max_eig=top,
        multiplier=z if verdict is False else None,
        matignon=mat,
        agrees=agrees,
        solver=name,
        status=status,
        reasons=tuple(notes),
        seconds=time.perf_counter() - start,
    )
