"""The tuner (issue 13): its objective, its seed discipline and that the optimiser is wired in."""

from __future__ import annotations

import json
import math

import distributed
import numpy as np
import pytest
import yaml

from fodesign.cli import main
from fodesign.errors import ScenarioError
from fodesign.scenario.load import scenario_text
from fodesign.tune import (
    BLOWUP_PENALTY,
    EFFORT_WEIGHT,
    EVALUATION_OFFSET,
    Parameter,
    TuneResult,
    case_objective,
    draws_campaign,
    json_ready,
    tune,
)

#: The keys of a tune file, in the order it has always been written.
TUNE_FILE_KEYS = [
    "scenario", "controller", "gains", "objective", "objective_initial", "objective_final",
    "budget", "rule", "simulations", "candidates", "converged", "stop_reason", "best_so_far",
    "blowups_on_tuning_seeds", "tuning_seeds", "draws_seed", "horizon", "step", "optimiser",
    "parameters", "history", "provenance", "wall_time_s",
]  # fmt: skip


@pytest.fixture(scope="module")
def client():
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  dashboard_address=":0", silence_logs=40) as cluster:  # fmt: skip
        with distributed.Client(cluster) as c:
            yield c


@pytest.mark.parametrize("log", [True, False])
def test_parameter_maps_the_unit_interval_onto_its_range(log):
    p = Parameter("k", ("controller.sign_k",), 0.5, 200.0, log=log)
    assert p.from_unit(0.0) == pytest.approx(0.5) and p.from_unit(1.0) == pytest.approx(200.0)
    for v in (0.5, 3.0, 77.0, 200.0):
        assert p.from_unit(p.to_unit(v)) == pytest.approx(v, rel=1e-12)
    mid = p.from_unit(0.5)
    assert mid == pytest.approx(10.0 if log else 100.25)


def test_objective_ranks_every_blowup_below_every_completed_run():
    ok = {"status": "ok", "itae": 3.0, "control_effort": 2e5}
    assert case_objective(ok, 10.0) == pytest.approx(3.0 + EFFORT_WEIGHT * 2e5)
    early = case_objective({"status": "blowup", "blowup_time": 0.5}, 10.0)
    late = case_objective({"status": "blowup", "blowup_time": 9.5}, 10.0)
    huge = case_objective({"status": "ok", "itae": 1e300, "control_effort": 1e300}, 10.0)
    assert huge <= BLOWUP_PENALTY < late < early <= 2 * BLOWUP_PENALTY
    assert case_objective({"status": "ok", "itae": math.nan, "control_effort": 1.0}, 10.0) == (
        BLOWUP_PENALTY
    )


def test_tuning_seeds_never_reach_the_evaluation_draws():
    with pytest.raises(ScenarioError, match="tuning_seeds"):
        tune("repaired", controller="proposed", budget=4, tuning_seeds=[0, EVALUATION_OFFSET])
    with pytest.raises(ScenarioError, match="--controller"):
        tune("repaired", controller="lqr", budget=4)


def test_draws_vary_starts_and_faults_and_keep_every_step():
    camp = draws_campaign("repaired", t_end=4.0, step=1e-3)
    paths = dict(camp.vary)
    assert "followers.*.initial" in paths and "followers.*.faults.0.start" in paths
    assert camp.samples >= 4001 and camp.n_cases >= 2 * EVALUATION_OFFSET
    lo, hi = paths["followers.*.faults.0.start"].args
    assert (lo, hi) == pytest.approx((1.2, 2.0))


def test_the_optimiser_improves_a_poor_start(client, tmp_path):
    # repaired with the adaptation rates at 1: slow adaptation, a clearly improvable start
    data = yaml.safe_load(scenario_text("repaired")[0])
    for k in range(3, 9):
        data["controller"][f"gamma{k}"] = 1.0
    path = tmp_path / "slow.yaml"
    path.write_text(yaml.safe_dump(data))
    res = tune(str(path), controller="proposed", budget=8, tuning_seeds=2, t_end=2.0,
               client=client)  # fmt: skip
    assert res.simulations <= 8 and res.budget == 8 and res.tuning_seeds == (0, 1)
    assert res.objective_final < 0.95 * res.objective_initial
    assert res.objective_initial == res.history[0]
    assert min(res.history) == res.objective_final
    first = {p.name: p.initial for p in res.parameters}
    assert first["gamma_sign"] == 1.0 and first["sign_k"] == data["controller"]["sign_k"]
    assert res.variant != {f"controller.gamma{k}": 1.0 for k in range(3, 9)}
    # the file is the result's JSON, and reads back as the same result
    doc = json.loads(json.dumps(json_ready(res.as_dict())))
    assert list(doc) == TUNE_FILE_KEYS and TuneResult.from_dict(doc) == res


@pytest.mark.parametrize(
    "argv, field",
    [
        (["--controller", "lqr", "--budget", "4"], "--controller"),
        (["--controller", "pid", "--budget", "0"], "--budget"),
        (["--controller", "pid", "--budget", "1", "--tuning-seeds", "2"], "--budget"),
        (["--controller", "pid", "--budget", "4", "--horizon", "-1"], "--horizon"),
    ],
)
def test_cli_rejects_bad_options_in_one_line_and_writes_nothing(argv, field, tmp_path, capsys):
    out = tmp_path / "t.json"
    code = main(["tune", "repaired", "--out", str(out), *argv])
    err = capsys.readouterr().err
    assert code == 2 and field in err and len(err.strip().splitlines()) == 1
    assert "Traceback" not in err and not out.exists()


def test_cli_refuses_a_directory_as_out_before_any_work(tmp_path, capsys):
    code = main(["tune", "repaired", "--controller", "pid", "--budget", "2", "--out",
                 str(tmp_path)])  # fmt: skip
    assert code == 2 and "--out" in capsys.readouterr().err


def test_cli_writes_the_tune_file_with_the_issue_keys(tmp_path, capsys):
    out = tmp_path / "proposed.json"
    code = main(["tune", "repaired", "--controller", "proposed", "--budget", "2",
                 "--tuning-seeds", "1", "--horizon", "0.5", "--workers", "1", "-q",
                 "--out", str(out)])  # fmt: skip
    assert code == 0, capsys.readouterr().err
    doc = json.loads(out.read_text())
    for key in ("gains", "objective", "objective_initial", "objective_final", "budget",
                "tuning_seeds"):  # fmt: skip
        assert key in doc
    assert doc["budget"] == 2 and doc["tuning_seeds"] == [0]
    assert (
        np.isfinite(doc["objective_final"]) and doc["objective_final"] <= doc["objective_initial"]
    )


def test_cli_says_when_the_best_candidate_still_blows_up_and_exits_1(tmp_path, capsys):
    # the paper's PID gains blow up on repaired within 0.5 s; a budget of one candidate keeps them
    out = tmp_path / "pid.json"
    code = main(["tune", "repaired", "--controller", "pid", "--budget", "1", "--tuning-seeds",
                 "1", "--horizon", "0.5", "--workers", "1", "-q", "--out", str(out)])  # fmt: skip
    err = capsys.readouterr().err
    doc = json.loads(out.read_text())
    assert code == 1 and doc["blowups_on_tuning_seeds"] == [0]
    assert "still blows up on tuning seeds 0" in err
    assert f"{doc['objective_final']:.6g}" in err and doc["objective_final"] > BLOWUP_PENALTY
    assert doc["converged"] is False and doc["stop_reason"] == "max_budget"
    assert doc["candidates"] == 1 and doc["simulations"] == 1 and len(doc["best_so_far"]) == 1
    prov = doc["provenance"]
    assert prov["command"].startswith("fodesign tune repaired --controller pid --budget 1")
    assert set(prov["versions"]) >= {"fodesign", "casadi"} and len(prov["formulation_sha256"]) == 64
