"""Campaign jobs are frozen, picklable values; a case's row lists its columns in one order."""

from __future__ import annotations

import dataclasses
import math
import pickle

import pandas as pd
import pytest

from fodesign.sweep import CaseJob, RunOptions, jobs, load_campaign, run_case
from fodesign.sweep.job import case_row
from fodesign.sweep.runner import plan_engines
from fodesign.sweep.spec import METRICS
from fodesign.sweep.store import frame
from fodesign.sweep.worker import failed_row
from tests.sweep.conftest import TINY, write_campaign

#: One short case on the Python loop (no compile): 0.02 s at h = 2 ms.
SHORT = TINY.replace("t_end: 0.2", "t_end: 0.02").replace("cases: 2", "cases: 1") + (
    "engine: python\n"
)

#: The columns of a row after the parameters, in the order of the results tables written so far.
OUTCOME = ["status", "message", "success", "blowup_time", "blowup_agent", "blowup_variable",
           "t_last", "rmse", "rmse_after_transient", "settling_time", "overshoot_percent",
           "rejection_onset", "rejection_clearance", "observer_convergence", "control_effort",
           "final_error", "max_abs_u", "itae", "wall_s", "solver_s", "scenario_sha256",
           "engine", "engine_key", "engine_compiled", "model_built"]  # fmt: skip


@pytest.fixture
def camp(tiny):
    return load_campaign(tiny)


def test_a_job_is_frozen_and_survives_pickle(camp):
    js = jobs(camp, list(range(camp.n_cases)))
    assert all(isinstance(j, CaseJob) and isinstance(j.options, RunOptions) for j in js)
    assert len({j.options for j in js}) == 1  # the run options once per campaign
    for j in js:
        back = pickle.loads(pickle.dumps(j))
        assert back == j and back is not j
    with pytest.raises(dataclasses.FrozenInstanceError):
        js[0].engine = "c"  # type: ignore[misc]
    assert js[0] != js[1]  # equality sees the case, not only the options


def test_row_columns_in_the_table_order(camp):
    job = jobs(camp, [3])[0]
    params = list(job.columns)
    assert params[0] == "controller.gamma[3-8]"  # the grid path, then the draws
    assert len(params) > 10  # initial vectors per follower, onsets, biases, sign_k
    row = case_row(job)
    assert list(row) == ["case", "draw", "seed", *params, *OUTCOME]
    assert [k for k in OUTCOME if k in METRICS] == list(METRICS)
    assert (row["case"], row["draw"], row["seed"]) == (3, 1, camp.seed)
    assert row["status"] == "error" and math.isnan(row["rmse"])
    bad = failed_row(job, RuntimeError("worker died"))
    assert list(bad) == list(row) and "worker died" in bad["message"]


def test_case_row_takes_the_metrics_record(camp):
    job = jobs(camp, [0])[0]
    record = dict.fromkeys(METRICS, 1.5) | {"settling_time": None}
    row = case_row(job, status="ok", metrics=record)
    assert row["rmse"] == 1.5 and math.isnan(row["settling_time"])


def test_plan_engines_returns_new_jobs(camp):
    js = jobs(camp, [0, 1])
    assert {j.engine for j in js} == {"auto"}
    # two cases of one structure (the biases are picks of one_of): both may compile
    assert [j.engine for j in plan_engines(camp, js)] == ["auto", "auto"]
    # a case alone runs on the Python loop, unless a case already computed shares it
    assert [j.engine for j in plan_engines(camp, js[:1])] == ["python"]
    assert [j.engine for j in plan_engines(camp, js[:1], js[1:])] == ["auto"]
    assert {j.engine for j in js} == {"auto"}  # the inputs are untouched


def test_a_job_runs_on_an_in_process_client(tmp_path):
    distributed = pytest.importorskip("distributed")
    camp = load_campaign(write_campaign(tmp_path, SHORT))
    job = jobs(camp, [1])[0]
    here = run_case(job)
    with distributed.Client(processes=False, n_workers=1, threads_per_worker=1,
                            dashboard_address=":0") as client:  # fmt: skip
        there = client.submit(run_case, job, pure=False).result()
    assert here["status"] == "ok", here["message"]
    assert list(there) == list(here) == list(case_row(job))
    how = ("wall_s", "solver_s", "engine_compiled", "model_built")  # how the run went
    pd.testing.assert_frame_equal(frame([there]).drop(columns=list(how)),
                                  frame([here]).drop(columns=list(how)))  # fmt: skip
    assert here["engine"] == "python" and here["t_last"] == pytest.approx(0.02)


def test_row_columns_are_the_declared_ones_of_their_type(camp):
    from fodesign.sweep import columns

    job = jobs(camp, [1])[0]
    row = case_row(job, status="ok", metrics=dict.fromkeys(METRICS, 2.0))
    declared = {**columns.INDEX, **columns.OUTCOME, **columns.RUN}
    assert [k for k in row if k in declared] == list(declared)  # one order
    assert [k for k in row if k not in declared and k not in job.columns] == list(METRICS)
    for k, kind in declared.items():
        assert type(row[k]) is kind, k  # the store types its columns from these
    # every keyword of case_row but ``metrics`` fills the column of its name
    import inspect

    kw = [p for p in inspect.signature(case_row).parameters if p not in ("job", "metrics")]
    assert sorted(kw) == sorted([*columns.OUTCOME, *columns.RUN])


def test_the_campaign_holds_its_run_options_declared_once(camp):
    from fodesign.sweep.run_options import RUN_FIELDS

    own = {f.name for f in dataclasses.fields(camp)}
    declared = {f.name for f in dataclasses.fields(RunOptions)}
    assert set(RUN_FIELDS) <= declared and not own & declared  # each field in one class
    assert all(getattr(camp, k) == getattr(camp.run, k) for k in RUN_FIELDS)
    assert jobs(camp, [0])[0].options is camp.run
    other = camp.with_run(history="fft")
    assert other.history == "fft" and other.run.t_end == camp.t_end and camp.history != "fft"
    assert other.fingerprint != camp.fingerprint  # the history is in the resolved campaign
