"""The solver's registries: names agree with the foundation's leaf module, every method declares
its capabilities, and a name is registered once."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from fodesign import solver_names
from fodesign.fde import (
    HISTORIES,
    METHODS,
    compiled_loop_misfit,
    compiled_loop_requirement,
    register,
    register_history,
    solve,
)
from fodesign.registry import Registry


def test_registries_hold_exactly_the_leaf_names_and_docs():
    assert isinstance(METHODS, Registry) and isinstance(HISTORIES, Registry)
    assert METHODS.names() == list(solver_names.METHODS)
    assert sorted(HISTORIES.names()) == sorted(solver_names.HISTORIES)  # in import order
    # the CLI's --history help is printed from the leaf: the solver's docs must be the same
    assert {n: HISTORIES[n].doc for n in HISTORIES} == solver_names.HISTORIES


def test_second_registration_raises_and_keeps_the_first():
    pece, soe = METHODS["pece"], HISTORIES["soe"]
    with pytest.raises(ValueError, match="registered already"):
        register(dataclasses.replace(pece, compiled_loop=False))
    with pytest.raises(ValueError, match="registered already"):
        register_history(dataclasses.replace(soe, doc="other"))
    assert METHODS["pece"] is pece and HISTORIES["soe"] is soe


def test_capabilities_are_what_the_solver_does():
    """The declared counts and flags match a run: evaluations per step of pece, the Jacobian
    the trapezoid asks for, and which pairs the compiled loop takes."""
    for correctors in (1, 3):
        s = solve(lambda t, y: -y, [1.0], 0.5, 1.0, 0.1, correctors=correctors)
        per_step = (s.stats["f_evals"] - 1) / s.stats["steps"]
        assert per_step == METHODS["pece"].evals_per_step(correctors)
    calls = []

    def jac(t, y, *rest):
        calls.append(t)
        return -np.eye(1)

    for name in METHODS:
        calls.clear()
        solve(lambda t, y: -y, [1.0], 0.5, 0.5, 0.1, method=name, jac=jac)
        assert bool(calls) is METHODS[name].needs_jacobian, name
    assert compiled_loop_requirement() == "method 'pece' and history 'soe'"
    assert compiled_loop_misfit("pece", "soe") is None
    assert compiled_loop_misfit("trapezoid", "soe") == "method 'trapezoid'"
    assert compiled_loop_misfit("pece", "fft") == "history 'fft'"
    assert compiled_loop_misfit("pece", "auto") == "history 'auto'"
    assert compiled_loop_misfit("pece", "auto", auto=True) is None
