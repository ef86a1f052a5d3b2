"""Campaigns on Dask LocalClusters: worker-count independence, resume, blow-ups and errors."""

from __future__ import annotations

import json
import math

import numpy as np
import pandas as pd
import pytest

from fodesign.sweep import load_campaign, run
from fodesign.sweep.spec import METRICS
from tests.sweep.conftest import write_campaign

distributed = pytest.importorskip("distributed")


@pytest.fixture(scope="module")
def client2():
    """One two-worker LocalCluster shared by the tests of this module."""
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  dashboard_address=":0", silence_logs=40) as cluster, \
            distributed.Client(cluster) as client:  # fmt: skip
        yield client


def _params_and_metrics(df: pd.DataFrame) -> pd.DataFrame:
    drop = ["wall_s", "solver_s", "engine_compiled", "model_built"]  # how the run went
    return df.drop(columns=drop)


def test_one_and_two_workers_give_the_same_table(tiny, tmp_path, client2):
    one = run(tiny, out=tmp_path / "one", workers=1, progress=False, summary=False)
    two = run(tiny, out=tmp_path / "two", client=client2, progress=False)
    assert len(one) == 4 and list(one["case"]) == [0, 1, 2, 3]
    assert (one["status"] == "ok").all(), one["message"].tolist()
    a, b = _params_and_metrics(one), _params_and_metrics(two)
    assert list(a.columns) == list(b.columns)
    num = [c for c in a.columns if a[c].dtype == float]
    assert {"rmse", "final_error", "followers.0.initial.0"} <= set(num)
    np.testing.assert_allclose(a[num].to_numpy(), b[num].to_numpy(), rtol=0, atol=1e-12)
    other = [c for c in a.columns if c not in num]
    pd.testing.assert_frame_equal(a[other], b[other])
    # the metrics differ between cases (a table of copies would pass the equality above)
    assert a["rmse"].nunique() == 4
    run_json = json.loads((tmp_path / "one" / "run.json").read_text())
    assert run_json["workers"] == 1 and run_json["cases_computed"] == 4
    assert set(run_json["scenario_hashes"]["cases"]) == {"0", "1", "2", "3"}
    # the summary is self-contained and the parquet table is what run() returned
    html = (tmp_path / "two" / "summary.html").read_text()
    assert "Wilson 95 % interval" in html and 'src="http' not in html
    assert "data:image/png;base64," in html
    assert (tmp_path / "two" / "summary.md").is_file()
    assert len(list((tmp_path / "two" / "cases").glob("case-*.yaml"))) == 4
    back = pd.read_parquet(tmp_path / "two" / "results.parquet")
    pd.testing.assert_frame_equal(back, two)


def test_a_case_file_reproduces_its_row(tiny, tmp_path, client2):
    """The worst-case file, simulated alone through the public API, gives the row's metrics."""
    import fodesign
    from fodesign.metrics import trajectory_metrics

    df = run(tiny, out=tmp_path / "w", client=client2, progress=False)
    for case in (0, 3):
        sc = fodesign.load_scenario(tmp_path / "w" / "cases" / f"case-{case:06d}.yaml")
        traj = fodesign.simulate(sc, t_end=0.2, step=0.002, method="pece", history="soe")
        m = trajectory_metrics(traj, faults=True).as_dict()  # the row's JSON
        row = df.iloc[case]
        for key in METRICS:
            want = math.nan if m[key] is None else m[key]
            assert row[key] == pytest.approx(want, rel=1e-12, abs=1e-14, nan_ok=True), key


def test_resume_computes_only_missing_cases(tiny, tmp_path, client2):
    out = tmp_path / "r"
    first = run(tiny, out=out, client=client2, progress=False, summary=False)
    info = json.loads((out / "run.json").read_text())
    assert (info["cases_computed"], info["cases_reused"]) == (4, 0)
    again = run(tiny, out=out, client=client2, progress=False, summary=False)
    info = json.loads((out / "run.json").read_text())
    assert (info["cases_computed"], info["cases_reused"]) == (0, 4)
    pd.testing.assert_frame_equal(first, again)
    for i in (0, 2, 3):
        (out / "results" / f"case-{i:06d}.json").unlink()
    third = run(tiny, out=out, client=client2, progress=False, summary=False)
    info = json.loads((out / "run.json").read_text())
    assert (info["cases_computed"], info["cases_reused"]) == (3, 1)
    pd.testing.assert_frame_equal(_params_and_metrics(first), _params_and_metrics(third))


def test_a_folder_of_another_campaign_is_refused(tiny, tmp_path, client2):
    out = tmp_path / "r"
    run(tiny, out=out, client=client2, progress=False, summary=False, max_cases=1)
    tiny.write_text(tiny.read_text().replace("seed: 5", "seed: 6"))
    with pytest.raises(OSError, match="--out: expected a new folder or one of the same campaign"):
        run(tiny, out=out, client=client2, progress=False)


def test_invalid_draws_are_error_cases_and_blowups_are_results(tmp_path, client2):
    # effectiveness ~ N(0.95, 0.05): a draw above 1 makes that case's scenario invalid
    path = write_campaign(
        tmp_path,
        """
        name: mixed
        base: repaired
        t_end: 0.1
        step: 0.002
        seed: 3
        cases: 4
        vary:
          followers.*.faults.0.effectiveness: {normal: [0.95, 0.05]}
    """,
    )
    df = run(path, client=client2, progress=False)
    eff = df[[f"followers.{i}.faults.0.effectiveness" for i in range(5)]].to_numpy()
    invalid = ((eff > 1) | (eff <= 0)).any(axis=1)
    assert invalid.any() and not invalid.all(), "seed 3 should give both kinds"
    assert list(df["status"] == "error") == list(invalid)
    assert all("effectiveness" in m for m in df.loc[invalid, "message"])
    assert df.loc[invalid, METRICS].isna().all().all()
    # the paper's own example escapes before 0.4 s: a blow-up row, not an error
    paper = write_campaign(
        tmp_path,
        """
        name: escape
        base: paper
        t_end: 0.5
        step: 0.001
        cases: 1
    """,
        "paper.yaml",
    )
    row = run(paper, client=client2, progress=False).iloc[0]
    assert row["status"] == "blowup" and not row["success"]
    assert 0 < row["blowup_time"] < 0.5 and row["blowup_agent"].startswith("F")
    assert row["blowup_variable"][0] == "s" and row["blowup_variable"][1:].isdigit()
    assert math.isnan(row["rmse"]) and row["message"].startswith("blow-up")


def test_run_rejects_unknown_keywords(tiny):
    with pytest.raises(TypeError):
        run(tiny, worker=2)  # type: ignore[call-arg]
    with pytest.raises(ValueError, match="--max-cases: expected an integer >= 1"):
        run(load_campaign(tiny), max_cases=0)


def test_ctrl_c_keeps_finished_cases_and_a_rerun_completes(tiny, tmp_path, client2):
    out = tmp_path / "c"

    def interrupt(done, total, counts):
        if done == 2:
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        run(tiny, out=out, client=client2, progress=interrupt)
    info = json.loads((out / "run.json").read_text())
    kept = pd.read_parquet(out / "results.parquet")
    assert info["interrupted"] and info["cases_computed"] == 2 and len(kept) == 2
    assert len(list((out / "results").glob("case-*.json"))) == 2
    assert not (out / "summary.html").exists()
    df = run(tiny, out=out, client=client2, progress=False, summary=False)
    info = json.loads((out / "run.json").read_text())
    assert (info["cases_computed"], info["cases_reused"]) == (2, 2) and len(df) == 4


def test_cli_sweep_writes_the_results(tiny, tmp_path, capsys):
    from fodesign.cli import main

    out = tmp_path / "cli"
    assert main(["sweep", str(tiny), "--out", str(out), "--workers", "1", "--max-cases", "2",
                 "-q"]) == 0  # fmt: skip
    assert "sweep tiny: 2 cases (2 ok, 0 blowup, 0 error)" in capsys.readouterr().out
    df = pd.read_parquet(out / "results.parquet")
    assert list(df["case"]) == [0, 1]
    info = json.loads((out / "run.json").read_text())
    assert info["cases_total"] == 4 and info["cases_requested"] == 2 and info["workers"] == 1


def test_run_variants_overrides_the_cases(tiny, client2):
    """Variant gamma = 100 on the gamma = 30 cells' draws equals the gamma = 100 cells."""
    from fodesign.sweep import run_variants

    grid = run(tiny, client=client2, progress=False)
    var = run_variants(tiny, [{"controller.gamma[3-8]": 100.0}, {"controller.sign_k": 5.0}],
                       cases=[0, 1], client=client2)  # fmt: skip
    assert list(var["variant"]) == [0, 0, 1, 1] and list(var["case"]) == [0, 1, 0, 1]
    assert (var["controller.gamma[3-8]"][:2] == 100.0).all()
    assert (var["controller.sign_k"][2:] == 5.0).all()
    for k in (0, 1):
        got, want = var.iloc[k], grid.iloc[k + 2]
        for key in METRICS:
            assert got[key] == pytest.approx(want[key], rel=0, abs=0, nan_ok=True), key
    # sign_k = 5 changes the result of the same draw
    assert var.iloc[2]["rmse"] != grid.iloc[0]["rmse"]
    with pytest.raises(ValueError, match=r"variants\[0\].controller.nope: unknown path"):
        run_variants(tiny, [{"controller.nope": 1}], client=client2)
