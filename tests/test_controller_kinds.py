"""The built-in controller kinds are declared once (fodesign.controller_names, issue 22): every
registry that takes a controller id holds them, the report's tables are keyed by them, a kind
written to data is a plain string, and an undeclared id at an edge is exit 2 naming the field."""

from __future__ import annotations

import json

import pytest
import yaml

from fodesign.cli import main
from fodesign.controller_names import BASELINES, COMPILED, PROPOSED, ControllerKind

KINDS = [k.value for k in ControllerKind]


def test_every_kind_is_a_registered_controller_and_a_tunable_one():
    from fodesign.simulation import CONTROLLERS
    from fodesign.tune import TUNABLES

    assert set(KINDS) <= set(CONTROLLERS.names())
    assert TUNABLES.names() == KINDS  # the tuner knows exactly the built-in ones
    assert COMPILED not in CONTROLLERS.names()  # built by the CLI per scenario, never registered
    assert [PROPOSED, *BASELINES] == KINDS


def test_the_report_and_the_comparison_are_keyed_by_the_kinds():
    from fodesign.compare.protocol import COMPARED, compared
    from fodesign.report import paper
    from fodesign.report.figures.helpers import CONTROLLER_COLORS

    assert list(paper.ROW_LABELS) == KINDS and set(paper.TABLE3) == set(KINDS)
    assert set(KINDS) <= set(CONTROLLER_COLORS)
    assert COMPARED == compared() == tuple(KINDS)


def test_a_kind_in_data_is_its_plain_string():
    # campaign YAML is written with safe_dump, which refuses an enum member
    for kind in (PROPOSED, *BASELINES):
        assert type(kind) is str
    doc = {"controller": PROPOSED, "baselines": list(BASELINES)}
    assert yaml.safe_load(yaml.safe_dump(doc)) == doc
    assert json.loads(json.dumps(doc)) == {"controller": "symbolic", "baselines": ["pid", "type1"]}


def test_an_undeclared_controller_is_exit_2_naming_the_field(tmp_path, capsys):
    with pytest.raises(SystemExit) as exc:  # argparse's choices: the registry plus "c"
        main(["simulate", "paper", "--controller", "lqr"])
    err = capsys.readouterr().err
    assert exc.value.code == 2 and "argument --controller: invalid choice: 'lqr'" in err
    code = main(["tune", "repaired", "--controller", "lqr", "--out", str(tmp_path / "t.json")])
    err = capsys.readouterr().err
    assert code == 2 and err.strip().splitlines() == [
        "fodesign: error: --controller: expected one of pid, type1, proposed, got 'lqr'"
    ]
    assert not (tmp_path / "t.json").exists()
