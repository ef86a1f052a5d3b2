"""The compiled loop emits u (and ||Ytil||) at the stored steps (issue 20): the values of its
last evaluation of each step equal the post-hoc ones on the same rows to rounding."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

import fodesign
from fodesign.fde.output import Output
from fodesign.scenario.load import load_scenario
from fodesign.simulation.loops import Loop
from tests.fde.fde_support import needs_compiler

T_END = 0.3
BOUND = 163.0  # |y| of repaired passes it at step 3 (164.4): a blow-up after row 2


def _rel(a, b) -> float:
    return float(np.max(np.abs(a - b)) / np.max(np.abs(b)))


@needs_compiler
@pytest.mark.parametrize(
    ("controller", "every"), [("symbolic", 1), ("symbolic", 7), ("pid", 1), ("type1", 4)]
)
def test_emitted_controls_equal_the_post_hoc_ones(monkeypatch, controller, every):
    sc = load_scenario("repaired")

    def run():
        return fodesign.simulate(sc, controller=controller, t_end=T_END, history="soe",
                                 engine="c", save_every=every)  # fmt: skip

    def no_post_hoc(self, t, Y, *, compiled):
        raise AssertionError("the controls were recomputed: nothing was emitted")

    with monkeypatch.context() as mp:
        mp.setattr(Loop, "controls_fast", no_post_hoc)
        emitted = run()
    assert emitted.options.solver_stats.engine == "c"
    with monkeypatch.context() as mp:
        mp.setattr(Output, "emitting", lambda self, e0: None)  # the loop emits nothing
        post = run()
    # the same steps (emitting does not change f), controls and observer error recomputed
    np.testing.assert_array_equal(emitted.y, post.y)
    assert emitted.controls.shape == post.controls.shape == (len(post.t), sc.n_followers,
                                                             sc.n_state)  # fmt: skip
    assert _rel(emitted.controls, post.controls) <= 1e-12
    if controller == "symbolic":
        assert emitted.observer_error is not None
        np.testing.assert_allclose(emitted.observer_error, post.observer_error, rtol=1e-12)
    else:
        assert emitted.observer_error is None and post.observer_error is None


@needs_compiler
def test_a_blowup_in_a_thinned_run_recomputes_the_controls():
    """The last accepted step of a blow-up in a thinned run is no stored row (nothing emitted
    there): the controls are recomputed, one row per state row, equal to the Python loop's."""
    sc = load_scenario("repaired")
    sc = dataclasses.replace(sc, simulation=dataclasses.replace(sc.simulation, blowup_bound=BOUND))
    tr = fodesign.simulate(sc, t_end=T_END, history="soe", engine="c", save_every=7)
    ref = fodesign.simulate(sc, t_end=T_END, history="soe", engine="python", save_every=7)
    assert tr.blowup is not None and tr.options.solver_stats.engine == "c"
    assert round(tr.t[-1] / tr.options.step) % 7  # the last row is not a stored step
    assert tr.controls.shape[0] == len(tr.t)
    assert _rel(tr.controls, ref.controls) <= 1e-12
