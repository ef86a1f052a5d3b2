"""The names a user types for the fractional solver, defined once at the foundation level.

Scenario validation, the CLI's choices and help, and campaign specs read these without importing
the solver (:mod:`fodesign.fde` loads the compiled loop, ctypes and scipy.optimize), so
``import fodesign.scenario`` and ``fodesign --version`` stay light. The solver registers its
implementations under exactly these names (``tests/fde/test_api.py`` checks the two agree).
"""

from __future__ import annotations

#: Time-stepping methods of :func:`fodesign.fde.solve` (``fde.METHODS``); the first is the
#: default: the explicit ABM predictor-corrector and the implicit product trapezoid.
METHODS: tuple[str, ...] = ("pece", "trapezoid")

#: Caputo histories (``fde.HISTORIES``) with the line the CLI's help prints for each.
HISTORIES: dict[str, str] = {
    "fft": "blocked FFT of the full history (Hairer-Lubich-Schlichte), O(N log^2 N)",
    "naive": "direct O(N^2) sums over the full history (the reference)",
    "soe": "short memory: sum-of-exponentials recurrences + exact local part, "
    "O(K) per state and step, certified error bound in stats",
}

#: Besides a history's name: pick one by the memory budget.
AUTO = "auto"

#: ``history`` values accepted by the solver, the scenario and the CLI.
HISTORY_CHOICES: tuple[str, ...] = (*HISTORIES, AUTO)

#: ``engine`` of :func:`fodesign.fde.solve`: where the time loop runs.
ENGINES: tuple[str, ...] = ("auto", "python", "c")

#: What the solver does with a negative distributed-delay window tau(t): raise
#: :class:`~fodesign.fde.WindowError`, use |tau|, or use max(tau, 0).
WINDOW_POLICIES: tuple[str, ...] = ("error", "abs", "clip")

#: Range of the relative kernel tolerance ``soe_tol`` of the short-memory history.
SOE_TOL_MIN, SOE_TOL_MAX = 1e-13, 1e-2

#: Names ``soe_tol`` accepts instead of a number (``fde.SOE_TOL_RULES``), with their line of
#: help: a tolerance derived from the run's step and orders.
SOE_TOL_RULES: dict[str, str] = {
    "auto": "1e-2 h^p, p the method's order at the largest alpha: well below the method's own "
    "error at the step",
}
