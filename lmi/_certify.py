"""Small helpers shared by the SDP certificates of :mod:`lmi.sdp`, :mod:`lmi.switching`,
:mod:`lmi.fo_lmi` and :mod:`lmi.fo_feedback`, with the one table of SDP solver settings.

The solvers' answers are never trusted as such: a primal point or a dual multiplier is checked
here by eigenvalues in numpy, with a rounding allowance computed from the matrices involved.
"""

from __future__ import annotations

import warnings

import numpy as np

from lmi.errors import LmiError

_U = np.finfo(float).eps / 2
SOLVERS = ("auto", "clarabel", "scs")


def check_solver(solver: str) -> str:
    """Validate the ``solver`` option (one of :data:`SOLVERS`)."""
    if solver not in SOLVERS:
        raise LmiError("solver", f"expected 'auto', 'clarabel' or 'scs', got {solver!r}")
    return solver


def rounding(*mats: np.ndarray) -> float:
    """An allowance for the rounding of ``eigvalsh`` on matrices built from ``mats``.

    Backward-stable symmetric eigensolvers give eigenvalues within about n·u·‖M‖₂ of the exact
    ones; 64·n·u·Σ‖M‖_F over-covers that and the rounding of forming M.
    """
    n = max(m.shape[0] for m in mats)
    return 64.0 * n * _U * float(sum(np.linalg.norm(m) for m in mats))


def psd_part(z: np.ndarray) -> np.ndarray:
    """The nearest positive semidefinite matrix (negative eigenvalues set to 0) of sym(z)."""
    s = 0.5 * (z + z.T)
    w, v = np.linalg.eigh(s)
    return (v * np.clip(w, 0.0, None)) @ v.T


#: The one table of SDP solver settings (cvxpy's names) for every certificate of lmi.
#: Clarabel: one thread (the machines we run on have 2 cores shared with other jobs) and static
#: regularisation 1e-7 (the default 1e-8 failed at the first iteration of the Lyapunov SDP for
#: Q >= 60). SCS: its direct (sparse LDL) linear solver, at the caller's tolerance ``eps``
#: (``eps_abs = eps_rel``), from a cold start; the indirect one was slower on these problems
#: in our runs (6.2 s against 4.7 s for 10 modes at Q = 50).
SOLVER_SETTINGS: dict[str, dict[str, object]] = {
    "CLARABEL": {"max_threads": 1, "static_regularization_constant": 1e-7},
    "SCS": {"max_iters": 50000, "warm_start": False},
}


def solve_problem(prob: object, name: str, *, eps: float = 1e-8) -> str:
    """Solve a cvxpy problem with ``name`` (``"CLARABEL"`` or ``"SCS"``, first-order, for large
    problems) and the settings of :data:`SOLVER_SETTINGS`; returns the status."""
    opts = dict(SOLVER_SETTINGS[name])
    if name == "SCS":
        opts.update(eps_abs=eps, eps_rel=eps)
    with warnings.catch_warnings():
        # "Solution may be inaccurate": the answer is checked by the caller in any case
        warnings.simplefilter("ignore", UserWarning)
        prob.solve(solver=name, **opts)
    return str(prob.status)
