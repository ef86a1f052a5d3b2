"""A tune file read as a TuneResult writes back byte for byte (the shipped files included)."""

from __future__ import annotations

import dataclasses
import json
import pickle
from importlib import resources

import pytest

from fodesign.compare.tune_files import RECORDS
from fodesign.tune import TuneResult, json_ready


def _shipped() -> list:
    folder = resources.files("fodesign").joinpath("tuned")
    return sorted(p for p in folder.iterdir() if p.name.endswith(".json")
                  and p.name not in RECORDS)  # fmt: skip


@pytest.mark.parametrize("path", _shipped(), ids=lambda p: p.name)
def test_a_shipped_file_reads_typed_and_writes_back_the_same(path):
    text = path.read_text(encoding="utf-8")
    doc = json.loads(text)
    res = TuneResult.from_dict(doc)
    assert res.controller in path.name and res.converged is doc["converged"]
    assert res.rule.max_budget == doc["rule"]["max_budget"] == res.budget
    assert res.provenance.formulation_sha256 == doc["provenance"]["formulation_sha256"]
    assert [p.name for p in res.parameters] == [p["name"] for p in doc["parameters"]]
    back = json_ready(res.as_dict())
    assert json.dumps(back) == json.dumps(doc)  # same keys, order and values
    with pytest.raises(dataclasses.FrozenInstanceError):
        res.converged = False  # type: ignore[misc]
    assert pickle.loads(pickle.dumps(res)) == res


def test_unknown_and_optional_keys_are_kept_where_they_were():
    doc = json.loads(_shipped()[0].read_text(encoding="utf-8"))
    doc["source"] = "tuned"  # a report's tuned/ file carries it
    del doc["wall_time_s"], doc["parameters"][0]["log"]
    res = TuneResult.from_dict(doc)
    assert res.wall_time_s is None and dict(res.extra) == {"source": "tuned"}
    assert json.dumps(json_ready(res.as_dict())) == json.dumps(doc)
    vec = {k: v for k, v in res.variant.items() if isinstance(v, list)}
    assert all(isinstance(v, tuple) for k, v in res.gains.items() if k in vec)


def test_a_tune_file_whose_rule_contradicts_itself_is_input_naming_the_file(tmp_path):
    from fodesign.compare.fair import FULL, check_tune_files
    from fodesign.errors import ScenarioError

    src = resources.files("fodesign").joinpath("tuned", "repaired-pid.json")
    doc = json.loads(src.read_text(encoding="utf-8"))
    doc["rule"]["min_budget"] = doc["rule"]["max_budget"] + 1  # schema-valid, contradictory
    path = tmp_path / "repaired-pid.json"
    path.write_text(json.dumps(doc), encoding="utf-8")
    with pytest.raises(ScenarioError) as err:
        check_tune_files({("repaired", "pid"): str(path)}, FULL, "--tuned")
    assert err.value.field == "--tuned" and err.value.exit_code == 2
    assert str(path) in err.value.message and "rule.min_budget: expected at most" in str(err.value)
    ok = check_tune_files({("repaired", "pid"): str(src)}, FULL, "--tuned")
    assert isinstance(ok[("repaired", "pid")], TuneResult)
