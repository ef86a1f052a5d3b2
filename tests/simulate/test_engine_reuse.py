"""The compiled loop per formulation (issue 20): other numbers reuse the library, the compiled
path equals the Python loop with the full history, and concurrent builds of one key are safe."""

from __future__ import annotations

import dataclasses
import os
import subprocess
import sys
import textwrap

import numpy as np
import pytest

import fodesign
from fodesign.scenario.load import load_scenario
from tests.fde.fde_support import needs_compiler

T_END = 1.0


def _rel(a, b) -> float:
    return float(np.max(np.abs(a - b)) / np.max(np.abs(b)))


@needs_compiler
def test_other_gains_reuse_the_compiled_loop():
    sc = load_scenario("repaired")
    a = fodesign.simulate(sc, t_end=0.3, history="soe", engine="c")
    c = sc.controller
    other = dataclasses.replace(
        sc, controller=dataclasses.replace(c, gamma=c.gamma * 3.0, sign_k=c.sign_k / 2)
    )
    b = fodesign.simulate(other, t_end=0.3, history="soe", engine="c")
    sa, sb = a.options.solver_stats, b.options.solver_stats
    assert sa.engine == sb.engine == "c"
    assert sa.engine_key == sb.engine_key and sb.engine_compiled == 0
    # the same library with other numbers gives another trajectory: that of the Python loop
    ref = fodesign.simulate(other, t_end=0.3, history="soe", engine="python")
    assert _rel(b.y, a.y) > 1e-6
    assert _rel(b.y, ref.y) < 1e-12
    np.testing.assert_allclose(b.controls, ref.controls, rtol=1e-11, atol=1e-11)


@needs_compiler
@pytest.mark.parametrize(
    ("name", "controller", "faults"),
    [("repaired", "symbolic", True), ("repaired", "symbolic", False), ("moving", "symbolic", True),
     ("repaired", "pid", True), ("repaired", "type1", True), ("switching", "symbolic", True)],
)  # fmt: skip
def test_default_campaign_path_equals_python_fft(name, controller, faults):
    """soe + the compiled loop (the campaigns' default) against the Python loop with the full
    history: within 1e-9 of max |y| (the soe kernel tolerance is 1e-12 here)."""
    sc = load_scenario(name)
    fast = fodesign.simulate(sc, controller=controller, faults=faults, t_end=T_END,
                             history="soe", soe_tol=1e-12)  # fmt: skip
    ref = fodesign.simulate(sc, controller=controller, faults=faults, t_end=T_END,
                            history="fft", engine="python")  # fmt: skip
    if name != "switching":  # a switching graph runs its routed loop in Python
        assert fast.options.solver_stats.engine == "c"
    assert fast.y.shape == ref.y.shape
    assert _rel(fast.y, ref.y) < 1e-9
    assert _rel(fast.controls, ref.controls) < 1e-9


@needs_compiler
def test_two_processes_compiling_one_key_both_succeed(tmp_path):
    script = textwrap.dedent("""
        import fodesign
        from fodesign.scenario.load import load_scenario
        tr = fodesign.simulate(load_scenario("repaired"), t_end=0.05, history="soe", engine="c")
        s = tr.options.solver_stats
        print(s.engine, s.engine_key, s.engine_compiled)
    """)  # fmt: skip
    env = {**os.environ, "FODESIGN_CACHE_DIR": str(tmp_path / "cache")}
    procs = [subprocess.Popen([sys.executable, "-c", script], env=env, stdout=subprocess.PIPE,
                              stderr=subprocess.PIPE, text=True) for _ in range(2)]  # fmt: skip
    outs = [p.communicate(timeout=600) for p in procs]
    assert all(p.returncode == 0 for p in procs), [o[1][-500:] for o in outs]
    lines = [o[0].split() for o in outs]
    assert {ln[0] for ln in lines} == {"c"} and len({ln[1] for ln in lines}) == 1
    # compiled once: the second process waited for the first's build (a lock per key)
    assert sum(int(ln[2]) for ln in lines) == 1, lines
    libs = list((tmp_path / "cache" / "fde").glob("*/libfdeloop.so"))
    assert len(libs) == 1 and libs[0].stat().st_size > 0
    assert not list((tmp_path / "cache" / "fde").glob("*/.gen.*"))  # no temporary left
    # a third process loads it from the cache without compiling
    out = subprocess.run([sys.executable, "-c", script], env=env, capture_output=True,
                         text=True, timeout=600, check=True)  # fmt: skip
    assert out.stdout.split()[2] == "0"


def _generated_code_lines(q: int) -> int:
    """Lines of CasADi's C for the compiled loop of a q-follower network that are code (the
    constant tables -- sparsity patterns, index lists -- grow with the network as data)."""
    import re
    import tempfile
    from pathlib import Path

    from fodesign.fde import compiled_build
    from fodesign.scenario.synthetic import scaled_scenario
    from fodesign.simulation.loops import symbolic_loop
    from fodesign.symbolic.network import build_network

    sc = scaled_scenario(q, seed=1, base="repaired")
    model = build_network(sc, expand=q <= 200)
    loop = symbolic_loop(sc, model, "pece")
    fns = compiled_build.rhs_functions(loop.f, loop.g, model.layout.size, delayed=True)
    with tempfile.TemporaryDirectory() as tmp:
        src, _ = compiled_build._generate(fns, Path(tmp), "k" * 20)
        lines = src.read_text().splitlines()
    # constant tables, and the comments listing a constant's entries "(i, j) -> v"
    data = re.compile(r"^[\s\d,.eE+-]*$|^static const casadi_(int|real) |^\(\d+, \d+\) ->")
    return sum(1 for ln in lines if ln.strip() and not data.match(ln.strip()))


def test_compiled_network_code_does_not_grow_with_the_followers():
    """Per-agent Functions are generated once and looped over agents (issue 20): 20x the
    followers, the same code (a per-follower code path would be ~20x longer); 20 followers, so
    that every plant model is mapped over several followers in both."""
    small, large = _generated_code_lines(20), _generated_code_lines(400)
    assert large <= 1.2 * small, (small, large)
