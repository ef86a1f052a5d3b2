"""Campaigns on the compiled engine (issue 20): one formulation compiled for cases that vary
numbers, the same metrics as the Python loop with the full history, and bad engine options."""

from __future__ import annotations

import dataclasses
import json
import subprocess
import sys

import numpy as np
import pytest

from fodesign.sweep import run
from fodesign.sweep.spec import METRICS
from tests.fde.fde_support import needs_compiler
from tests.sweep.conftest import write_campaign

#: Gains and sign slopes in a range where the explicit solver is not on the edge of its
#: stability at h = 1 ms (at h = 2 ms and sign_k ~ 30, any 1e-10 perturbation -- soe against
#: fft, or one rounding -- grows to 1e-2 within 0.3 s, in the original code too).
NUMBERS = """
name: numbers
base: repaired
t_end: 0.3
step: 0.001
seed: 11
cases: 4
vary:
  followers.*.initial: {uniform: [[-2, -2, 0], [2, 2, 10]]}
  followers.*.faults.0.start: {uniform: [0.05, 0.1]}
  followers.*.faults.0.effectiveness: {uniform: [0.3, 1.0]}
  followers.*.faults.0.bias: {uniform: [-0.5, 0.5]}
  controller.gamma[3-8]: {uniform: [10, 40], shared: true}
  controller.sign_k: {uniform: [10, 20], shared: true}
"""


@needs_compiler
def test_numbers_compile_one_formulation_and_match_python_fft(tmp_path, monkeypatch):
    monkeypatch.setenv("FODESIGN_CACHE_DIR", str(tmp_path / "cache"))  # a cold cache
    camp = write_campaign(tmp_path, NUMBERS)
    fast = run(camp, out=tmp_path / "fast", workers=1, progress=False, summary=False)
    info = json.loads((tmp_path / "fast" / "run.json").read_text())["engine"]
    assert info["loop"] == ["c"] and info["history"] == "soe"
    assert info["compiled_formulations"] == 1 and info["cache_hits"] == 3
    assert info["models_built"] == 1  # one worker: the network is built for the first case only
    assert fast["engine_key"].nunique() == 1
    slow_file = write_campaign(tmp_path, NUMBERS + "history: fft\nengine: python\n", "slow.yaml")
    slow = run(slow_file, out=tmp_path / "slow", workers=1, progress=False, summary=False)
    assert (slow["engine"] == "python").all() and (fast["status"] == "ok").all()
    for key in METRICS:
        a, b = fast[key].to_numpy(float), slow[key].to_numpy(float)
        np.testing.assert_allclose(a, b, rtol=1e-6, atol=1e-12, err_msg=key)
    assert fast["rmse"].nunique() == 4  # the cases differ


def _sweep(args, env=None):
    return subprocess.run([sys.executable, "-m", "fodesign.cli", "sweep", *args],
                          capture_output=True, text=True, timeout=300, env=env)  # fmt: skip


@pytest.mark.parametrize(
    ("extra", "field"),
    [
        ("engine: fast\n", "engine"),
        ("history: short\n", "history"),
        ("engine: c\nhistory: fft\n", "engine"),
    ],
)
def test_bad_engine_options_exit_2(tmp_path, extra, field):
    camp = write_campaign(tmp_path, NUMBERS + extra)
    out = tmp_path / "out"
    res = _sweep([str(camp), "--out", str(out)])
    assert res.returncode == 2, res.stderr
    assert f"error: {field}:" in res.stderr and "Traceback" not in res.stderr
    assert len(res.stderr.strip().splitlines()) == 1 and not out.exists()


def test_engine_c_without_a_compiler_exits_2(tmp_path):
    import os

    camp = write_campaign(tmp_path, NUMBERS + "engine: c\n")
    out = tmp_path / "out"
    res = _sweep([str(camp), "--out", str(out)], env={**os.environ, "CC": "/nonexistent/cc"})
    assert res.returncode == 2, res.stderr
    assert "error: engine:" in res.stderr and "compiler" in res.stderr
    assert not out.exists()


def test_campaign_soe_tol_auto_reaches_the_solver(tmp_path, monkeypatch):
    """``soe_tol: auto`` in a campaign: the case's solver derives its tolerance from the step
    and the orders (recorded in its solver_stats)."""
    import fodesign
    from fodesign.sweep.runner import jobs
    from fodesign.sweep.spec import load_campaign
    from fodesign.sweep.worker import run_case

    camp = load_campaign(write_campaign(tmp_path, NUMBERS + "soe_tol: auto\n"))
    assert camp.soe_tol == "auto" and camp.resolved()["soe_tol"] == "auto"
    seen = []
    simulate = fodesign.simulate

    def spy(*args, **kwargs):
        traj = simulate(*args, **kwargs)
        seen.append(traj.options.solver_stats)
        return traj

    monkeypatch.setattr(fodesign, "simulate", spy)
    row = run_case(jobs(camp, [0])[0])
    assert row["status"] == "ok", row["message"]
    assert seen[0].soe_tol_rule == "auto" and 1e-10 < seen[0].soe_tol < 1e-6


def test_bad_soe_tol_exits_2(tmp_path):
    camp = write_campaign(tmp_path, NUMBERS + "soe_tol: loose\n")
    out = tmp_path / "out"
    res = _sweep([str(camp), "--out", str(out)])
    assert res.returncode == 2, res.stderr
    assert "error: soe_tol:" in res.stderr and "auto" in res.stderr and not out.exists()


def test_submitted_variants_compile_ahead_once_per_structure(tmp_path):
    """submit_variants first sends, at a higher priority, a two-step run of the first case of
    each structure that runs compiled (the loop built by the next free worker), never of a
    case on the Python loop; the table is the same as run_variants'."""
    from fodesign.sweep.runner import _prepare, run_variants, structures
    from fodesign.sweep.spec import load_campaign

    camp = load_campaign(write_campaign(tmp_path, NUMBERS))
    variants = [
        {"controller.sign_k": 12.0},
        {"followers.0.delay": "0.3*sin(t)**2"},
        {"controller.sign_k": 14.0},
    ]
    calls = []

    class Client:
        def map(self, fn, jobs, **kw):
            calls.append((jobs, kw))
            return []

    import fodesign.sweep.runner as runner

    payloads = runner._variant_payloads(camp, variants, [0, 1], None, None)[1]
    assert len(set(structures(payloads))) == 2  # sign_k is a number, an expression of t structure
    _prepare(Client(), payloads)
    ((jobs, kw),) = calls
    assert kw["priority"] == 1 and len(jobs) == 2
    assert all(j.options.t_end == 2 * j.options.step for j in jobs)
    assert set(structures(jobs)) == set(structures(payloads))
    calls.clear()
    _prepare(Client(), [dataclasses.replace(j, engine="python") for j in payloads])
    assert calls == []  # nothing to compile
    # on a real (one-worker) cluster the pending result is run_variants' table
    from fodesign.sweep import close_client, dask_client
    from fodesign.sweep.runner import submit_variants

    client, _ = dask_client(None, 1)
    try:
        got = submit_variants(camp, variants[:1], cases=[0, 1], client=client).result()
        want = run_variants(camp, variants[:1], cases=[0, 1], client=client)
    finally:
        close_client(client)
    assert list(got["case"]) == list(want["case"]) == [0, 1]
    np.testing.assert_array_equal(got["rmse"].to_numpy(float), want["rmse"].to_numpy(float))
