"""``simulate(engine=...)``: the closed loop in the compiled time loop against the Python loop.

The symbolic controller's and the baselines' loops are CasADi Functions, so ``history="soe"``
runs them in C under ``engine="auto"``; the two loops are independent implementations of the
same step and must agree to rounding over the whole run.
"""

from __future__ import annotations

import numpy as np
import pytest

import fodesign
from fodesign.cli import main
from fodesign.errors import ScenarioError
from fodesign.simulation import estimate_run, simulate
from tests.fde.fde_support import needs_compiler

pytestmark = needs_compiler


@pytest.fixture(scope="module")
def repaired():
    return fodesign.load_scenario("repaired")


@pytest.mark.parametrize("controller", ["symbolic", "pid"])
def test_compiled_loop_equals_the_python_loop_on_the_closed_loop(repaired, controller):
    kw = dict(t_end=1.5, history="soe", controller=controller)
    c = simulate(repaired, **kw)
    p = simulate(repaired, engine="python", **kw)
    assert c.options.solver_stats.engine == "c"
    assert p.options.solver_stats.engine == "python"
    scale = np.abs(p.y).max()
    assert np.array_equal(c.t, p.t)
    assert np.abs(c.y - p.y).max() <= 1e-12 * scale
    np.testing.assert_allclose(c.controls, p.controls, rtol=0, atol=1e-10 * scale)
    assert c.options.solver_stats.f_evals == p.options.solver_stats.f_evals


def test_fft_and_callables_stay_in_python_and_c_refuses_them(repaired):
    tr = simulate(repaired, t_end=0.05)  # fft: the compiled loop is soe only
    assert tr.options.solver_stats.engine == "python"
    assert "fft" in tr.options.solver_stats.engine_reason
    with pytest.raises(ScenarioError) as e:
        simulate(repaired, t_end=0.05, engine="c")
    assert e.value.field == "engine" and "history" in str(e.value)
    with pytest.raises(ScenarioError) as e:
        simulate(repaired, t_end=0.05, engine="cc")
    assert e.value.field == "engine"


def test_the_estimate_follows_the_loop():
    py = estimate_run(50.0, 1e-3, 206, history="soe", save_every=50)
    c = estimate_run(50.0, 1e-3, 206, history="soe", save_every=50, compiled=True)
    assert c.seconds < py.seconds / 2 and c.bytes == py.bytes


def _cli(argv, capsys):
    try:
        rc = main(argv)
    except SystemExit as exc:  # argparse's own errors (an invalid choice)
        rc = exc.code
    out, err = capsys.readouterr()
    return rc, out, err


def test_cli_prints_the_loop_and_rejects_an_unknown_engine(tmp_path, capsys):
    base = ["simulate", "repaired", "--t-end", "0.05", "--history", "soe", "--no-plots",
            "--out", str(tmp_path / "o")]  # fmt: skip
    rc, out, err = _cli([*base, "--engine", "python"], capsys)
    assert rc == 0 and "(python loop)" in out, err
    rc, out, err = _cli([*base], capsys)
    assert rc == 0 and "(c loop)" in out, err
    rc, out, err = _cli([*base, "--engine", "fast"], capsys)
    assert rc == 2 and "--engine" in err and "Traceback" not in err
