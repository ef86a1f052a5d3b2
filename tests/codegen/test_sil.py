"""Software in the loop: the closed loop with the compiled C controller equals the symbolic one."""

from __future__ import annotations

import numpy as np
import pytest

import fodesign
import fodesign.simulation as simulate_mod
from codegen.compiled import compile_controllers
from fodesign.simulation import Callables
from fodesign.simulation.flat import flat_controllers
from fodesign.symbolic import build_network


@pytest.mark.parametrize(("name", "t_end"), [("paper", 0.3), ("repaired", 1.0)])
def test_closed_loop_with_c_controller_equals_symbolic(name, t_end, cache_dir):
    sc = fodesign.load_scenario(name)  # paper: before its escape at t = 0.326 s
    sym = simulate_mod.simulate(sc, controller="symbolic", t_end=t_end)
    # the composition root's wiring (the CLI does the same for --controller c)
    ctrls = Callables(compile_controllers(sc, cache_dir=cache_dir), name="c", proposed_law=True)
    c = simulate_mod.simulate(sc, controller=ctrls, t_end=t_end)
    assert sym.blowup is None and c.blowup is None
    assert c.options.controller == "c" and c.y.shape == sym.y.shape
    scale = np.maximum(np.max(np.abs(sym.y), axis=0), 1.0)
    assert np.max(np.abs(c.y - sym.y) / scale) <= 1e-9
    assert np.max(np.abs(c.controls - sym.controls)) <= 1e-9 * max(1.0, np.abs(sym.controls).max())


def test_flat_fast_path_equals_the_keyword_path(paper, compiled):
    # the compiled controllers take the flat path; keyword-only wrappers of the very same
    # controllers force the generic path: both must move exactly the same numbers
    model = build_network(paper)
    keyword = [lambda c=c, **kw: c(**kw) for c in compiled]
    assert flat_controllers(model, list(compiled)) is not None
    assert flat_controllers(model, keyword) is None
    flat = simulate_mod.simulate(paper, controller=list(compiled), t_end=0.3)
    slow = simulate_mod.simulate(paper, controller=keyword, t_end=0.3)
    assert flat.blowup is None and np.abs(flat.y[-1] - flat.y[0]).max() > 1.0
    assert np.array_equal(flat.y, slow.y)
    assert np.array_equal(flat.controls, slow.controls)
