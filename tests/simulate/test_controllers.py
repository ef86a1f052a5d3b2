"""The controller registry: canonical ids with display names, and extension by one call."""

from __future__ import annotations

import numpy as np
import pytest

import fodesign
from fodesign.errors import ScenarioError
from fodesign.graph import hull_weights
from fodesign.simulation import CONTROLLERS, simulate
from tests.simulate.conftest import GAIN, proportional


@pytest.fixture(scope="module")
def paper():
    return fodesign.load_scenario("paper")


def test_registry_has_the_canonical_ids_and_display_names():
    assert CONTROLLERS.names()[:3] == ["symbolic", "pid", "type1"]
    assert [CONTROLLERS.display(c) for c in ("symbolic", "pid", "type1")] == [
        "proposed",
        "PID",
        "type-1 fuzzy",
    ]


def test_unknown_controller_is_rejected_with_the_list_of_ids(paper):
    with pytest.raises(ScenarioError) as exc:
        simulate(paper, t_end=0.01, controller="lqr")
    assert exc.value.field == "controller"
    msg = str(exc.value)
    assert "'lqr'" in msg and all(repr(c) in msg for c in CONTROLLERS.names())


def test_registering_an_id_twice_is_refused(registered_baseline):
    with pytest.raises(ValueError, match="registered already"):
        CONTROLLERS.register(registered_baseline, CONTROLLERS.get("pid"))


def test_a_registered_baseline_runs_by_its_id(paper, registered_baseline):
    tr = simulate(paper, t_end=0.05, controller=registered_baseline)
    assert tr.controller == "prop" and tr.options.baseline_parameters == {"gain": GAIN}
    assert tr.observer_error is None and tr.state_names == ()
    # its commanded u is the law on the containment reference, computed here independently
    ref = np.einsum("ik,tkn->tin", hull_weights(paper), tr.leaders)
    np.testing.assert_allclose(tr.controls, GAIN * (ref - tr.followers), rtol=1e-12, atol=1e-12)
    # and the same run as passing the Baseline object itself
    same = simulate(paper, t_end=0.05, controller=proportional(paper))
    np.testing.assert_array_equal(same.y, tr.y)
    assert CONTROLLERS.display("prop") == "P only"


def test_the_registry_forgets_the_fixture_entry(paper):
    assert "prop" not in CONTROLLERS
    with pytest.raises(ScenarioError):
        simulate(paper, t_end=0.01, controller="prop")


def test_baselines_never_import_the_simulator():
    import ast
    from pathlib import Path

    root = Path(fodesign.__file__).parent / "baselines"
    for path in root.glob("*.py"):
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.ImportFrom):
                assert not (node.module or "").startswith("fodesign.simulation"), path
            elif isinstance(node, ast.Import):
                assert not any(a.name.startswith("fodesign.simulation") for a in node.names)
