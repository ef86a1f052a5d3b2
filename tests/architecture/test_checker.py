"""Each architecture check fails on a planted violation in a small synthetic tree (so a passing
test_imports.py means the rule holds, not that the checker sees nothing)."""

from __future__ import annotations

from pathlib import Path

from tests.architecture import checker

TABLE = """# Architecture

## Packages and the direction of imports

| package | job | may import |
|---|---|---|
| `fodesign.errors`, `options` | the foundation | nothing of fodesign |
| `lmi` | certificates | nothing of fodesign |
| `fodesign.fde` | solver | foundation only (knows no agents) |
| `fodesign.scenario` | scenario | foundation, `lmi.functions` |
| `fodesign.graph` | graph | scenario |
| `fodesign.sweep` | campaigns | graph — never report |
| `fodesign.tune` | tuner | sweep |
| `fodesign.cli` | the composition root | everything |

## Next section

| `fodesign.graph` | not the table | fde |
"""


def tree(tmp_path: Path, files: dict[str, str]) -> Path:
    """``tmp_path`` with the package skeleton and ``files`` (path -> source)."""
    skeleton = {"fodesign/__init__.py": "", "fodesign/errors.py": "", "fodesign/options.py": "",
                "lmi/__init__.py": "", "codegen/__init__.py": ""}  # fmt: skip
    for rel, text in {**skeleton, **files}.items():
        path = tmp_path / rel
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(text, encoding="utf-8")
    return tmp_path


def test_table_is_read_with_layers_and_the_foundation():
    core, allowed = checker.allowed_from_table(TABLE)
    assert core == {"errors", "options"}
    assert allowed["lmi"] == set() and allowed["fde"] == {"core"}
    assert allowed["scenario"] == {"core", "lmi"}
    assert allowed["tune"] == {"core", "lmi", "scenario", "graph", "sweep"}  # layers
    assert allowed["cli"] is None  # everything
    assert "report" not in allowed["sweep"]


def test_forbidden_arrow_and_a_package_missing_from_the_table(tmp_path):
    root = tree(tmp_path, {
        "fodesign/fde/__init__.py": "",
        "fodesign/fde/solve.py": "def f():\n    from fodesign.graph import laplacian\n",
        "fodesign/graph.py": "from fodesign.scenario import model\nimport fodesign.errors\n",
        "fodesign/scenario/__init__.py": "", "fodesign/scenario/model.py": "",
        "fodesign/report/__init__.py": "from fodesign import graph\n",
        "lmi/x.py": "from fodesign.errors import ScenarioError\n",
    })  # fmt: skip
    core, allowed = checker.allowed_from_table(TABLE)
    graph = checker.package_graph(checker.project_imports(root), core)
    bad = checker.forbidden_arrows(graph, allowed)
    assert bad == ["fde -> graph (fodesign.fde.solve)", "lmi -> core (lmi.x)",
                   "report: not in the table"]  # fmt: skip


def test_module_cycle_through_a_function_level_import(tmp_path):
    files = {
        "fodesign/scenario/__init__.py": "",
        "fodesign/scenario/model.py": "from fodesign.scenario.baselines import B\n",
        "fodesign/scenario/baselines.py": "def f():\n    from . import fields\n",
        "fodesign/scenario/fields.py": "import fodesign.scenario.model as m\n",
        "fodesign/scenario/plants.py": "from typing import TYPE_CHECKING\n"
        "if TYPE_CHECKING:\n    from fodesign.scenario.model import Scenario\n",
    }
    imports = checker.project_imports(tree(tmp_path, files))
    cyc = checker.cycles(checker.module_graph(imports))
    assert cyc == [["fodesign.scenario.baselines", "fodesign.scenario.fields",
                    "fodesign.scenario.model"]]  # fmt: skip
    # the same tree without the function-level import has none (and TYPE_CHECKING never runs)
    files["fodesign/scenario/baselines.py"] = "def f():\n    pass\n"
    files["fodesign/scenario/model.py"] += "from fodesign.scenario import plants\n"
    imports = checker.project_imports(tree(tmp_path, files))
    assert checker.cycles(checker.module_graph(imports)) == []


def test_private_name_across_packages_but_not_inside_one(tmp_path):
    root = tree(tmp_path, {
        "fodesign/sweep/__init__.py": "",
        "fodesign/sweep/runner.py": "def _client():\n    pass\n",
        "fodesign/sweep/spec.py": "from fodesign.sweep.runner import _client\n",
        "fodesign/tune.py": "def t():\n    from fodesign.sweep.runner import _client, jobs\n",
        "fodesign/graph.py": "from fodesign.sweep import _private_module\n",
    })  # fmt: skip
    core, _ = checker.allowed_from_table(TABLE)
    bad = checker.private_imports(checker.project_imports(root), core)
    assert bad == ["fodesign.graph:1 takes '_private_module' from fodesign.sweep",
                   "fodesign.tune:2 takes '_client' from fodesign.sweep.runner"]  # fmt: skip


def test_relative_imports_are_resolved(tmp_path):
    f = tmp_path / "x.py"
    f.write_text("import os\ndef f():\n    from fodesign.report import build\n"
                 "    from ..graph import laplacian\n")  # fmt: skip
    found = checker.file_imports(f, "fodesign.simulation.driver", is_package=False)
    assert {i.target for i in found} == {"os", "fodesign.report", "fodesign.graph"}
    assert [i.names for i in found if i.target == "fodesign.graph"] == [("laplacian",)]


def test_long_files(tmp_path):
    root = tree(tmp_path, {"fodesign/big.py": "x = 1\n" * 501, "lmi/ok.py": "x = 1\n" * 500})
    assert checker.long_files(root, 500) == {"fodesign/big.py": 501}
