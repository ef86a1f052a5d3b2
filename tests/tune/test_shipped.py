"""The shipped tune files (issue 21): present for every fair scenario x controller, schema-valid,
tuned on the formulation they claim, and their recorded objective reproducible; a stale file
stops ``fodesign report`` before any work (exit 2 naming it)."""

from __future__ import annotations

import json
import shutil
from importlib import resources

import distributed
import jsonschema
import pytest
import yaml

from fodesign.cli import main
from fodesign.compare.fair import compared, fair_scenarios, shipped_files, shipped_path
from fodesign.scenario.load import scenario_text
from fodesign.tune import formulation_sha256, objective_of

SCENARIOS = fair_scenarios("paper")
PAIRS = [(sc, c) for sc in SCENARIOS for c in compared()]


def _load(sc: str, ctrl: str) -> dict:
    return json.loads(shipped_path(sc, ctrl).read_text(encoding="utf-8"))


@pytest.fixture(scope="module")
def schema():
    return json.loads(resources.files("fodesign").joinpath("schemas/tune.schema.json")
                      .read_text(encoding="utf-8"))  # fmt: skip


def test_a_shipped_file_for_every_fair_scenario_and_controller():
    assert SCENARIOS == ["repaired", "moving"] and set(compared()) == {"symbolic", "pid", "type1"}
    assert set(shipped_files(SCENARIOS)) == set(PAIRS)


@pytest.mark.parametrize("sc, ctrl", PAIRS)
def test_shipped_file_is_schema_valid_and_its_formulation_hash_matches(sc, ctrl, schema):
    doc = _load(sc, ctrl)
    jsonschema.validate(doc, schema, cls=jsonschema.Draft202012Validator)
    assert (doc["scenario"], doc["controller"]) == (sc, ctrl)
    assert doc["provenance"]["formulation_sha256"] == formulation_sha256(sc, ctrl)
    assert doc["provenance"]["command"].startswith(("python benchmarks/make_tuned.py",
                                                     "fodesign tune"))  # fmt: skip
    assert doc["best_so_far"][-1] == doc["objective_final"] == min(doc["history"])


def test_formulation_hash_ignores_the_tuned_values_and_sees_everything_else(tmp_path):
    data = yaml.safe_load(scenario_text("repaired")[0])
    base = tmp_path / "a.yaml"
    base.write_text(yaml.safe_dump(data))
    retuned = dict(data, controller=dict(data["controller"], gamma3=123.0, sign_k=7.0))
    (tmp_path / "b.yaml").write_text(yaml.safe_dump(retuned))
    other = dict(data, controller=dict(data["controller"], eps1=0.123))  # not a tuned path
    (tmp_path / "c.yaml").write_text(yaml.safe_dump(other))
    h = formulation_sha256(str(base), "proposed")
    assert h == formulation_sha256(str(tmp_path / "b.yaml"), "symbolic")
    assert h != formulation_sha256(str(tmp_path / "c.yaml"), "symbolic")
    assert h != formulation_sha256(str(base), "pid")  # another controller


def test_one_shipped_file_reevaluates_to_its_recorded_objective():
    # the tuner's own path (the campaign default: every seed on the compiled loop of one
    # formulation) reproduces the record (the Python loop agrees to the rounding sensitivity
    # of these stiff faulted runs, ~4e-4 relative in J: objective_of's docstring)
    doc = _load("repaired", "type1")
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                  dashboard_address=":0", silence_logs=40) as cluster:  # fmt: skip
        with distributed.Client(cluster) as client:
            got = objective_of(doc, client=client)
    assert got == pytest.approx(doc["objective_final"], rel=1e-9, abs=0.0)


def _copy_shipped(folder) -> None:
    folder.mkdir()
    for sc, ctrl in PAIRS:
        shutil.copy(str(shipped_path(sc, ctrl)), folder / f"{sc}-{ctrl}.json")


def _stale(path) -> None:
    doc = json.loads(path.read_text())
    doc["provenance"]["formulation_sha256"] = "0" * 64
    path.write_text(json.dumps(doc))


def test_report_refuses_a_tuned_file_whose_hash_does_not_match(tmp_path, capsys):
    _copy_shipped(tmp_path / "tuned")
    _stale(tmp_path / "tuned" / "moving-pid.json")
    out = tmp_path / "r"
    code = main(["report", "--quick", "-q", "--tuned", str(tmp_path / "tuned"), "--out",
                 str(out)])  # fmt: skip
    err = capsys.readouterr().err
    assert code == 2 and "--tuned" in err and "moving-pid.json" in err and "formulation" in err
    assert len(err.strip().splitlines()) == 1 and not (out / "report.html").exists()


def test_report_refuses_a_stale_shipped_file_naming_it(tmp_path, capsys, monkeypatch):
    folder = tmp_path / "fodesign" / "tuned"
    folder.parent.mkdir()
    _copy_shipped(folder)
    _stale(folder / "repaired-symbolic.json")
    monkeypatch.setattr("fodesign.compare.tune_files.shipped_path",
                        lambda sc, ctrl: folder / f"{sc}-{ctrl}.json")  # fmt: skip
    out = tmp_path / "r"
    code = main(["report", "--quick", "-q", "--out", str(out)])
    err = capsys.readouterr().err
    assert code == 2 and "fodesign/tuned/repaired-symbolic.json" in err and "--retune" in err
    assert not (out / "report.html").exists()
