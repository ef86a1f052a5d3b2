"""The report's pool (fodesign.report.pool): tasks on worker processes give what they give in
this process, in submission order, errors included."""

from __future__ import annotations

import json
import math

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
