"""``soe_tol: auto`` (issue 20): the kernel tolerance from the method's error at step h and
order alpha -- below that error in the trajectory, with fewer modes than the fixed 1e-10."""

from __future__ import annotations

import numpy as np
import pytest

from fodesign.fde import SOE_TOL_RULES, FdeInputError, solve
from fodesign.fde.soe_history import auto_soe_tol
from fodesign.solver_names import SOE_TOL_RULES as NAMES


def _f(t, y):
    # nonlinear and driven: no closed form, the method's error is what step halving shows
    return np.array([-y[0] + np.sin(3.0 * t) * y[1], -0.5 * y[1] + np.cos(t) - 0.2 * y[0] ** 2])


@pytest.mark.parametrize("alpha", [[0.85, 0.85], [0.6, 1.0]])
def test_auto_stays_below_the_methods_error_with_fewer_modes(alpha):
    y0, T, h = np.array([1.0, 0.5]), 10.0, 1e-2
    auto = solve(_f, y0, alpha, T, h, history="soe", soe_tol="auto", engine="python")
    fixed = solve(_f, y0, alpha, T, h, history="soe", engine="python")
    ref = solve(_f, y0, alpha, T, h, history="fft", engine="python")
    half = solve(_f, y0, alpha, T, h / 2, history="fft", engine="python")
    method_error = np.max(np.abs(ref.y - half.y[::2]))  # ~ the error of the h run
    assert np.max(np.abs(auto.y - ref.y)) < 0.1 * method_error
    assert auto.stats["soe_modes"] < fixed.stats["soe_modes"]
    # recorded: the rule and the tolerance it chose (1e-2 h^(1 + max alpha) for pece)
    assert auto.stats["soe_tol_rule"] == "auto" and fixed.stats["soe_tol_rule"] == "fixed"
    assert auto.stats["soe_tol"] == pytest.approx(1e-2 * h ** (1.0 + max(alpha)), rel=1e-12)
    assert fixed.stats["soe_tol"] == 1e-10


def test_auto_is_clipped_to_the_tolerance_range():
    assert auto_soe_tol("pece", 1e-9, [1.0]) == 1e-13  # 1e-2 h^2 = 1e-20 would be below
    assert auto_soe_tol("pece", 2.0, [0.1]) == 1e-2  # 1e-2 * 2^1.1 would be above


def test_rule_names_are_the_solver_names():
    assert list(SOE_TOL_RULES.names()) == list(NAMES)


def test_an_unknown_rule_names_soe_tol():
    with pytest.raises(FdeInputError) as err:
        solve(_f, np.ones(2), 0.8, 1.0, 0.1, history="soe", soe_tol="loose")
    assert err.value.field == "soe_tol" and "auto" in str(err.value)


def test_scenario_and_simulate_accept_the_rule(tmp_path):
    """``simulation.soe_tol: auto`` in a scenario reaches the solver; a bad name is refused
    naming the field."""
    import dataclasses

    import fodesign
    from fodesign.errors import ScenarioError
    from fodesign.scenario.load_control import simulation_section

    sim = simulation_section({"history": "soe", "soe_tol": "auto"})
    assert sim.soe_tol == "auto"
    with pytest.raises(ScenarioError) as err:
        simulation_section({"soe_tol": "loose"})
    assert err.value.field == "simulation.soe_tol"
    sc = fodesign.load_scenario("repaired")
    sc = dataclasses.replace(sc, simulation=sim)
    st = fodesign.simulate(sc, t_end=0.02, engine="python").options.solver_stats
    assert st.soe_tol_rule == "auto" and st.soe_tol == pytest.approx(1e-2 * 1e-3**1.85)
