"""The typed fair comparison (issue 22): :class:`FairComparison.to_json` is, byte for byte, the
``fair_comparison`` record the dict-returning code made (``data/fair_golden.json``, from
``make_fair_golden.py``; its ``expected`` since gained the ``solver_sensitivity`` key, null
there), it reads back, and its readers see typed values."""

from __future__ import annotations

import dataclasses
import json
from importlib import resources
from pathlib import Path

import jsonschema
import pytest

from fodesign.compare.result import ComparisonTest, FairComparison, TunedArm
from fodesign.compare.stats import PairedTest
from tests.compare.make_fair_golden import assemble

GOLDEN = Path(__file__).with_name("data") / "fair_golden.json"


@pytest.fixture(scope="module")
def golden() -> dict:
    return json.loads(GOLDEN.read_text(encoding="utf-8"))


@pytest.fixture(scope="module")
def fc(golden) -> FairComparison:
    return assemble(golden["inputs"])


def _dump(doc: dict) -> str:
    return json.dumps(doc, indent=2, allow_nan=False)  # as fodesign.atomic.write_json


def test_to_json_is_the_old_record_byte_for_byte(fc, golden):
    assert _dump(fc.to_json()) == _dump(golden["expected"])


def test_the_record_is_schema_valid_and_reads_back_unchanged(fc):
    doc = json.loads(_dump(fc.to_json()))
    schema = json.loads(resources.files("fodesign").joinpath("schemas/metrics.schema.json")
                        .read_text(encoding="utf-8"))  # fmt: skip
    jsonschema.validate(doc, schema["properties"]["fair_comparison"],
                        cls=jsonschema.Draft202012Validator)  # fmt: skip
    again = FairComparison.from_json(doc)
    assert _dump(again.to_json()) == _dump(doc)
    assert again.tuned == fc.tuned and again.tests == fc.tests
    # (a +inf mean or interval end is null in JSON, as it always was: not compared here)


def test_the_fixture_has_an_undefined_test_and_blow_ups(fc):
    """The cases whose JSON differs in shape are in the golden record."""
    undefined = [t for a in fc.ablations for t in a.tests if t.paired is None]
    assert undefined and all(t.verdict == t.verdict_raw == "undefined" for t in undefined)
    assert all(t.p_value is None and t.to_json()["p_holm"] is None for t in undefined)
    assert any(r.summary.blowup_rate > 0 for r in fc.table)
    assert {"outperforms", "no significant difference"} <= {t.verdict for t in fc.tests}


def test_typed_fields_are_frozen_and_typed(fc):
    assert isinstance(fc.tests[0].paired, PairedTest) and isinstance(fc.tests[0], ComparisonTest)
    arm = fc.tuned["repaired"]["pid"]
    assert isinstance(arm, TunedArm) and arm.source == "shipped"
    assert arm.file == "fodesign/tuned/repaired-pid.json"
    assert fc.budget == fc.rule.max_budget and fc.scenarios == ("repaired", "moving")
    with pytest.raises(dataclasses.FrozenInstanceError):
        fc.alpha = 0.1  # type: ignore[misc]


def test_adjusted_verdict_is_written_where_the_raw_one_stood(fc):
    t = next(t for t in fc.tests if t.verdict != t.paired.verdict)
    doc = t.to_json()
    keys = list(doc)
    assert keys.index("verdict") < keys.index("n") < keys.index("verdict_raw")
    assert (doc["verdict"], doc["verdict_raw"]) == (t.verdict, t.paired.verdict)


def test_a_provisional_file_is_not_converged(fc):
    arm = fc.tuned["repaired"]["symbolic"]
    prov = dataclasses.replace(arm.result.provenance, provisional=True)
    res = dataclasses.replace(arm.result, converged=True, provenance=prov)
    assert TunedArm(res, "shipped", arm.file).converged is False
    assert TunedArm(dataclasses.replace(res, provenance=None), "tuned", arm.file).converged


def _solver_record(tmp_path, **changes):
    from fodesign.compare.tune_files import tune_file_digests

    rec = {
        "paths": ["soe history, compiled loop", "fft history, Python loop"],
        "scenarios": ["repaired"],
        "compared": 42,
        "changed": [
            {
                "what": "repaired: symbolic vs type1 on itae",
                "at_first": "outperforms",
                "at_second": "no significant difference",
            }
        ],
        "tune_files": tune_file_digests(["repaired"]),
        "command": "python zq-bench --ship",
    }
    rec.update(changes)
    path = tmp_path / "solver_sensitivity.json"
    path.write_text(json.dumps(rec), encoding="utf-8")
    return rec, path


def test_a_solver_sensitivity_record_is_cited_only_for_the_tune_files_it_ran(tmp_path):
    from fodesign.compare.tune_files import shipped_solver_sensitivity

    rec, path = _solver_record(tmp_path)
    assert shipped_solver_sensitivity(path) == rec
    stale = dict(rec["tune_files"], **{"repaired/pid": "0" * 64})
    assert shipped_solver_sensitivity(_solver_record(tmp_path, tune_files=stale)[1]) is None
    assert shipped_solver_sensitivity(_solver_record(tmp_path, tune_files={})[1]) is None
    assert shipped_solver_sensitivity(tmp_path / "none.json") is None
    shipped = shipped_solver_sensitivity()  # the shipped record, if any, matches the files
    assert shipped is None or set(shipped["tune_files"]) >= {"repaired/symbolic"}


def test_the_report_states_the_solver_sensitivity_or_that_it_was_not_measured(fc, tmp_path):
    from fodesign.report.sections.fair import _solver

    assert "not measured for these tune files" in repr(_solver(fc))
    rec, _ = _solver_record(tmp_path)
    moved = repr(_solver(dataclasses.replace(fc, solver_sensitivity=rec)))
    assert "1 of 42 Holm-adjusted verdicts change" in moved
    assert "repaired: symbolic vs type1 on itae: outperforms → no significant difference" in moved
    calm = repr(_solver(dataclasses.replace(fc, solver_sensitivity=dict(rec, changed=[]))))
    assert "no verdict changes" in calm and "depends on the solver" not in calm
    doc = dataclasses.replace(fc, solver_sensitivity=rec).to_json()
    assert FairComparison.from_json(doc).solver_sensitivity == rec
