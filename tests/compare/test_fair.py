"""The fair comparison's protocol (issue 13): disjoint seeds, the contract's keys, verdicts."""

from __future__ import annotations

import json
from pathlib import Path

import distributed
import pytest

from fodesign.compare.fair import (
    COMPARED,
    FULL,
    METRICS,
    QUICK,
    VARIANTS,
    FairComparison,
    FairOptions,
    fair_comparison,
    it2_verdict,
    seed_sets,
)
from fodesign.tune import EVALUATION_OFFSET

TINY = FairOptions(budget=1, tuning_seeds=1, evaluation_seeds=3, horizon=1.0)


@pytest.fixture(scope="module")
def client():
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  dashboard_address=":0", silence_logs=40) as cluster:  # fmt: skip
        with distributed.Client(cluster) as c:
            yield c


@pytest.mark.parametrize("opts", [QUICK, FULL, TINY])
def test_tuning_and_evaluation_seeds_are_disjoint(opts):
    tuning, evaluation = seed_sets(opts)
    assert not set(tuning) & set(evaluation)
    assert max(tuning) < EVALUATION_OFFSET <= min(evaluation)
    assert len(evaluation) == opts.evaluation_seeds


def test_the_issue_minimum_seed_counts():
    assert QUICK.evaluation_seeds >= 10 and FULL.evaluation_seeds >= 30
    assert QUICK.tuning_seeds >= 3 and FULL.tuning_seeds >= 8
    assert QUICK.rule().max_budget <= FULL.rule().max_budget
    from fodesign.compare.fair import check_protocol

    with pytest.raises(AssertionError, match="tuning seeds"):
        check_protocol(QUICK, FairOptions(tuning_seeds=3, evaluation_seeds=30))
    with pytest.raises(AssertionError, match="evaluation seeds"):
        check_protocol(FairOptions(tuning_seeds=3, evaluation_seeds=5), FULL)


def test_every_test_carries_its_family_and_holm_p():
    from fodesign.compare.judge import families, family_of

    tests = [{"scenario": "s", "controller": "symbolic", "against": a, "metric": m,
              "p_value": p, "effect": 0.5, "verdict": "outperforms"}
             for (a, m), p in zip([("pid", "itae"), ("pid", "settling_time"),
                                   ("type1", "settling_time")], (0.01, 0.02, 0.03),
                                  strict=True)]  # fmt: skip
    tests.append({"scenario": "s", "controller": "full", "against": "no_sign", "metric": "itae",
                  "p_value": 0.04, "effect": 0.5, "verdict": "outperforms"})  # fmt: skip
    for t in tests:
        t["family"] = family_of(t)
    want = ["secondary:s", "outperforms_baselines:s", "outperforms_baselines:s",
            "ablation:s:no_sign"]  # fmt: skip
    assert [t["family"] for t in tests] == want
    families(tests, 0.05)
    # families adjust separately: {0.01} alone, {0.02, 0.03} -> 0.04, 0.04, {0.04} alone
    assert [t["p_holm"] for t in tests] == pytest.approx([0.01, 0.04, 0.04, 0.04])


def _t(against, metric, verdict, p=0.01, effect=0.5, rel=-0.2):
    return {"against": against, "metric": metric, "verdict": verdict, "p_value": p,
            "effect": effect, "relative_difference": rel}  # fmt: skip


def test_it2_verdict_needs_a_significant_win_over_the_type1_basis():
    ns = "no significant difference"
    assert "helps" in it2_verdict([_t("type1_basis", "itae", "outperforms")])["verdict"]
    only_fuzzy = it2_verdict([_t("type1_basis", "itae", ns, p=0.4),
                              _t("no_fuzzy", "itae", "outperforms")])["verdict"]  # fmt: skip
    assert "not measurably better than type-1" in only_fuzzy
    assert "no measurable" in it2_verdict([_t("type1_basis", "itae", ns, p=0.4)])["verdict"]
    assert "hurts" in it2_verdict([_t("no_fuzzy", "rmse_after_transient", "worse",
                                      effect=-0.6, rel=0.3)])["verdict"]  # fmt: skip
    # significant but tiny (1e-5 of the median) is not measurable
    assert "no measurable" in it2_verdict([_t("type1_basis", "rmse_after_transient",
                                              "outperforms", rel=-1e-5)])["verdict"]  # fmt: skip
    # a non-primary metric does not decide
    assert "no measurable" in it2_verdict([_t("type1_basis", "control_effort",
                                              "outperforms")])["verdict"]  # fmt: skip


def test_a_tune_file_tuned_on_an_evaluation_seed_is_refused(client, tmp_path):
    from fodesign.tune import formulation_sha256

    bad = {"gains": {}, "tuning_seeds": [EVALUATION_OFFSET], "objective_initial": 1.0,
           "objective_final": 1.0, "budget": 1, "objective": "",
           "provenance": {"formulation_sha256": formulation_sha256("repaired",
                                                                   "symbolic")}}  # fmt: skip
    f = tmp_path / "pid.json"
    f.write_text(json.dumps(bad))
    from fodesign.errors import ScenarioError

    # refused as input, by the file check, before the comparison's own assertion can fire
    with pytest.raises(ScenarioError, match="evaluation seeds 1000..1002, got \\[1000\\]") as e:
        fair_comparison(["repaired"], options=TINY, client=client,
                        tuned_files={("repaired", "symbolic"): str(f)})  # fmt: skip
    assert e.value.field == "--tuned" and "tuned on held-out data" in str(e.value)


def test_a_tiny_comparison_fills_every_key_of_the_contract(client, tmp_path):
    typed = fair_comparison(["repaired"], options=TINY, client=client, out=tmp_path)
    fc = typed.to_json()
    json.dumps(fc, allow_nan=False)  # JSON-ready, no NaN/inf
    assert FairComparison.from_json(fc).to_json() == fc  # reads back unchanged
    assert typed.tuned["repaired"]["pid"].result.controller == "pid"
    for key in ("tuning_seeds", "evaluation_seeds", "table", "tests", "ablations", "tuned",
                "samples", "blowups", "leader_speed", "it2_verdict"):  # fmt: skip
        assert key in fc
    assert fc["tuning_seeds"] == [0] and fc["evaluation_seeds"] == [1000, 1001, 1002]
    assert {(r["controller"], r["metric"]) for r in fc["table"]} == {
        (c, m) for c in COMPARED for m in METRICS}  # fmt: skip
    for row in fc["table"]:
        assert {"mean", "median", "interval", "blowup_rate", "n"} <= set(row)
    assert {(t["against"], t["metric"]) for t in fc["tests"]} == {
        (c, m) for c in COMPARED[1:] for m in METRICS}  # fmt: skip
    for t in fc["tests"]:
        assert {"metric", "p_value", "p_holm", "family", "effect", "verdict"} <= set(t)
    assert [a["variant"] for a in fc["ablations"]] == list(VARIANTS)
    for ctrl in COMPARED:
        tuned = fc["tuned"]["repaired"][ctrl]
        assert tuned["file"] == f"tuned/repaired-{ctrl}.json" and tuned["budget"] == 1
        assert tuned["source"] == "tuned" and tuned["simulations"] == tuned["candidates"] == 1
        assert tuned["converged"] is False and tuned["stop_reason"] == "max_budget"
        assert len(tuned["provenance"]["formulation_sha256"]) == 64
        assert json.loads((tmp_path / tuned["file"]).read_text())["gains"] == tuned["gains"]
        assert len(fc["samples"]["repaired"][ctrl]["itae"]) == 3


def test_report_fair_scenarios_are_data():
    from fodesign.compare.fair import fair_scenarios

    assert fair_scenarios("paper") == ["repaired", "moving"]  # paper.yaml's report.fair
    assert fair_scenarios("repaired") == ["repaired"]  # default: itself and its companions


@pytest.mark.parametrize(
    "argv, field",
    [
        (["--tuned", "/nonexistent-fodesign"], "--tuned"),
        (["--workers", "0"], "--workers"),
        (["--retune", "--tuned", "/tmp"], "--retune"),
    ],
)
def test_report_rejects_bad_fair_options_before_any_work(argv, field, tmp_path, capsys):
    from fodesign.cli import main

    out = tmp_path / "r"
    code = main(["report", "repaired", "--quick", "-q", "--out", str(out), *argv])
    err = capsys.readouterr().err
    assert code == 2 and field in err and len(err.strip().splitlines()) == 1
    assert not (out / "report.html").exists()


def test_tuned_files_of_a_report_are_found_again(tmp_path):
    from fodesign.compare.fair import tune_file_name, tuned_from

    for ctrl in COMPARED:
        f = tmp_path / tune_file_name("repaired", ctrl)
        f.parent.mkdir(exist_ok=True)
        f.write_text("{}")
    found = tuned_from(tmp_path, ["repaired"])
    assert set(found) == {("repaired", c) for c in COMPARED}
    assert tuned_from(tmp_path / "tuned", ["repaired"]) == found


def _horizon_3(doc: dict) -> str:
    doc["horizon"] = 3.0
    return json.dumps(doc)


@pytest.mark.parametrize(
    "edit, match",
    [(lambda d: "{not json", "strict JSON"), (lambda d: "[1, 2]", "JSON object"),
     (_horizon_3, "horizon 10")],
)  # fmt: skip
def test_a_bad_or_foreign_tune_file_is_refused_by_name(tmp_path, edit, match):
    from fodesign.compare.fair import FULL, check_tune_files, shipped_files
    from fodesign.errors import ScenarioError

    shipped = shipped_files(["repaired"])[("repaired", "symbolic")]
    f = tmp_path / "x.json"
    f.write_text(edit(json.loads(Path(shipped).read_text())))
    with pytest.raises(ScenarioError, match=match) as err:
        check_tune_files({("repaired", "symbolic"): f}, FULL, "--tuned")
    assert err.value.field == "--tuned" and "\n" not in str(err.value)
