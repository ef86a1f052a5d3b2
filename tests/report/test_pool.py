"""The report's pool (fodesign.report.pool): tasks on worker processes give what they give in
this process, in submission order, errors included."""

from __future__ import annotations

import json
import math
import os
import signal
import subprocess
import sys
import time

import pytest

from fodesign.errors import ScenarioError
from fodesign.report.pool import Task, run_tasks
from fodesign.scenario.load import load_scenario


def _tasks() -> list[Task]:
    return [
        Task("big", math.factorial, (3000,)),
        Task("bad", load_scenario, ("no-such-scenario",)),
        Task("small", math.comb, (40, 20)),
        Task("scenario", load_scenario, ("repaired",)),
    ]


@pytest.mark.parametrize("workers", [1, 2])
def test_outcomes_in_submission_order_with_errors(workers):
    seen = []
    out = run_tasks(_tasks(), workers=workers, done=lambda o, n: seen.append((o.task.label, n)))
    assert [o.task.label for o in out] == ["big", "bad", "small", "scenario"]
    assert out[0].value == math.factorial(3000) and out[2].value == math.comb(40, 20)
    err = out[1].error
    assert isinstance(err, ScenarioError) and out[1].value is None
    assert err.field == "scenario" and "no-such-scenario" in str(err)
    assert out[3].value.name == "repaired" and out[3].value.n_followers == 5
    assert sorted(n for _, n in seen) == [1, 2, 3, 4] and {lbl for lbl, _ in seen} == {
        "big", "bad", "small", "scenario"}  # fmt: skip


def test_report_runs_on_two_processes_equal_the_serial_ones():
    from fodesign.report.build import QUICK, _certificates, _runs_and_leaders

    scenarios = (load_scenario("repaired"),)
    checks = _certificates(scenarios, lambda m: None)[0]
    cfg = dict(QUICK) | {"chaos_t_end": 1.0, "integer_t_end": 1.0}
    kw = dict(progress=False, stage=lambda m: None)
    a, chaos_a = _runs_and_leaders(scenarios[0], scenarios, 0.3, checks, cfg, workers=1, **kw)
    b, chaos_b = _runs_and_leaders(scenarios[0], scenarios, 0.3, checks, cfg, workers=2, **kw)
    assert [r.spec.key for r in a] == [r.spec.key for r in b] and len(a) == 7
    for ra, rb in zip(a, b, strict=True):
        # the same arithmetic in another process: bit-equal (NaN where undefined, in both)
        ma, mb = (r.record["metrics"] for r in (ra, rb))
        assert json.dumps(ma, sort_keys=True) == json.dumps(mb, sort_keys=True)
        assert (ra.traj.y == rb.traj.y).all()
    for order in ("fractional", "integer"):
        assert (
            chaos_a["repaired"][order].largest_exponent
            == chaos_b["repaired"][order].largest_exponent
        )


#: A task that, like a long run in C, does not stop at a KeyboardInterrupt of its own.
STUBBORN = """
import time


def nap(seconds):
    end = time.monotonic() + seconds
    while time.monotonic() < end:
        try:
            time.sleep(0.05)
        except KeyboardInterrupt:
            pass
"""


@pytest.mark.skipif(sys.platform == "win32", reason="POSIX process groups")
def test_ctrl_c_stops_the_pool_at_once_without_worker_tracebacks(tmp_path):
    # a terminal's Ctrl-C signals the whole group: the workers ignore it, this process stops
    # them at once (not when their 60 s tasks end) and raises KeyboardInterrupt
    (tmp_path / "stubborn.py").write_text(STUBBORN)
    script = (
        f"import sys; sys.path.insert(0, {str(tmp_path)!r})\n"
        "from stubborn import nap\n"
        "from fodesign.report.pool import Task, run_tasks\n"
        "try:\n"
        "    run_tasks([Task('a', nap, (60,)), Task('b', nap, (60,))], workers=2)\n"
        "except KeyboardInterrupt:\n"
        "    print('interrupted', flush=True)\n"
    )
    proc = subprocess.Popen(
        [sys.executable, "-c", script], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
        text=True, start_new_session=True,
        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL),
    )  # fmt: skip
    try:
        time.sleep(5)  # the workers are spawned and napping
        t0 = time.monotonic()
        os.killpg(proc.pid, signal.SIGINT)
        out, err = proc.communicate(timeout=50)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
    assert out.strip() == "interrupted" and "Traceback" not in err, err
    assert time.monotonic() - t0 < 20  # far less than the tasks' 60 s
