"""The paper's printed numbers (sections 5-6), transcribed once, for the claims and tables.

Hu & Niazi, section 5.1 (P, rho1, rho2, Table 2), section 5.2 (Table 3, the fault-free and
faulty metrics, the observer's convergence time) and section 6 (time per update). These are
the paper's values, not results of this toolkit.
"""

from __future__ import annotations

from fodesign.controller_names import PID, PROPOSED, TYPE1

#: P solving P Omega1 + Omega1^T P = I, section 5.1 (4 decimals printed).
P = (
    (0.4367, 0.3734, 0.2465, 0.1811, 0.1042),
    (0.3734, 0.9392, 0.3029, 0.4392, 0.1703),
    (0.2465, 0.3029, 0.7465, 0.2324, 0.2836),
    (0.1811, 0.4392, 0.2324, 0.7081, 0.2081),
    (0.1042, 0.1703, 0.2836, 0.2081, 0.3918),
)
P_DECIMALS = 4

#: Lipschitz constants of g_1i and g_2i "over [-65, 65]" (section 5.1, printed to 1 decimal).
RHO1 = 122.4
RHO2 = 148.7
RHO_DECIMALS = 1
STATE_BOX = (-65.0, 65.0)

#: The paper's row label of each compared controller (Table 3), by canonical controller id
#: (``simulate(controller=...)``). Claims quote the paper's rows by these labels.
ROW_LABELS = {PROPOSED: "proposed", PID: "PID", TYPE1: "type-1 fuzzy"}

#: Table 3 by canonical controller id: RMSE, settling time (s), overshoot (%),
#: disturbance-rejection time (s).
TABLE3 = {
    PID: {"rmse": 0.082, "settling_time": 2.3, "overshoot_percent": 10.5,
          "rejection_onset": 2.0},
    TYPE1: {"rmse": 0.065, "settling_time": 1.9, "overshoot_percent": 7.8,
            "rejection_onset": 1.7},
    PROPOSED: {"rmse": 0.028, "settling_time": 1.2, "overshoot_percent": 2.1,
               "rejection_onset": 0.8},
}  # fmt: skip

#: Section 5.2, last paragraph: fault-free vs faults + delays + nonlinearities (Fig. 15).
FAULT_FREE = {"rmse": 0.028, "settling_time": 1.2, "overshoot_percent": 2.1}
FAULTY = {"rmse": 0.065, "settling_time": 2.1, "overshoot_percent": 7.5}

#: Section 5.2: the observer error ||Y~(t)|| converges "within approximately 1.9 s" (Fig. 14).
OBSERVER_CONVERGENCE = 1.9
#: Section 6: "average computation time per update was < 1 ms in MATLAB".
PER_UPDATE = 1e-3
#: Section 5.1, eq. (40): fractional order of the (claimed chaotic) Lorenz leaders.
LEADER_ORDER = 0.85

#: Table 2 (sets 1-3 of each component): (component, set, a, sigma_l, lo_l, hi_l, sigma_r,
#: lo_r, hi_r); the printed range is [a - 3 sigma, a + 3 sigma].
TABLE2 = (
    (1, 1, -0.3, 10, -30.3, 29.7, 15, -45.3, 44.7),
    (1, 2, -0.4, 10, -30.4, 29.6, 16, -48.4, 47.6),
    (1, 3, -0.2, 11, -33.2, 32.8, 14, -42.2, 41.8),
    (2, 1, -0.5, 12, -36.5, 35.5, 18, -54.5, 53.5),
    (2, 2, -0.6, 12, -36.6, 35.4, 17, -51.6, 50.4),
    (2, 3, -0.3, 13, -39.3, 38.7, 15, -45.3, 44.7),
    (3, 1, -0.7, 14, -42.7, 41.3, 20, -60.7, 59.3),
    (3, 2, -0.8, 14, -42.8, 41.2, 21, -63.8, 62.2),
    (3, 3, -0.5, 12, -36.5, 35.5, 18, -54.5, 53.5),
)
