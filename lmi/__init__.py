"""Certificates for the containment design of Hu & Niazi (Theorem 1 and its assumptions).

Pure: works on numpy arrays and sympy expressions and imports nothing from ``fodesign``.

- :func:`lyapunov_certificate` — P with PΩ₁ + Ω₁ᵀP = I, certified (Theorem 1);
- :func:`sdp_cross_check` — the same P from an SDP (cvxpy + Clarabel / SCS);
- :func:`check_conditions`, :func:`ideal_gains`, :func:`minimal_gains` — (18), (19);
- :func:`lipschitz_bound` — rigorous ρ₁, ρ₂ on a box (Assumption 2);
- :func:`check_delays`, :func:`signal_range` — d̄, τ̄ and the delay assumptions of (5);
- :func:`check_gaussian_fou` — lower ≤ upper membership functions (10);
- :func:`matignon` — |arg λ(A)| > απ/2 (informational).
"""

from lmi.bounds import LipschitzBound, interval_matrix_norm_bound, lipschitz_bound
from lmi.conditions import (
    Condition,
    FollowerConditions,
    GainSynthesis,
    check_conditions,
    ideal_gains,
    minimal_gains,
)
from lmi.delays import DelayCheck, DelayViolation, Range, check_delays, signal_range
from lmi.errors import LmiError, NotPositiveStableError, UnsupportedExpressionError
from lmi.fou import FouReport, FouViolation, check_gaussian_fou
from lmi.lyapunov import LyapunovCertificate, diagnose_not_positive_stable, lyapunov_certificate
from lmi.matignon import MatignonReport, matignon
from lmi.sdp import SdpCrossCheck, lyapunov_operator_upper, sdp_cross_check

__all__ = [
    "Condition",
    "DelayCheck",
    "DelayViolation",
    "FollowerConditions",
    "FouReport",
    "FouViolation",
    "GainSynthesis",
    "LipschitzBound",
    "LmiError",
    "LyapunovCertificate",
    "MatignonReport",
    "NotPositiveStableError",
    "Range",
    "SdpCrossCheck",
    "UnsupportedExpressionError",
    "check_conditions",
    "check_delays",
    "check_gaussian_fou",
    "diagnose_not_positive_stable",
    "ideal_gains",
    "interval_matrix_norm_bound",
    "lipschitz_bound",
    "lyapunov_certificate",
    "lyapunov_operator_upper",
    "matignon",
    "minimal_gains",
    "sdp_cross_check",
    "signal_range",
]
