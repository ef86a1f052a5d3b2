"""The import rules of docs/architecture.md, checked on the source (every import, including the
ones inside functions; :mod:`tests.architecture.checker` does the reading), and the weight of a
light import.

Packages: fodesign's subsystems (``fodesign.<name>`` and its submodules), ``lmi`` and
``codegen``; ``core`` is the foundation every layer may use (the modules the table's first row
lists). The table is read from the docs, so the test and the docs cannot disagree.
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

from tests.architecture import checker

ROOT = Path(__file__).resolve().parents[2]
CORE, ALLOWED = checker.allowed_from_table((ROOT / "docs" / "architecture.md").read_text())
IMPORTS = checker.project_imports(ROOT)


def test_table_lists_every_package_and_the_foundation_exists():
    graph = checker.package_graph(IMPORTS, CORE)
    seen = set(graph) | {d for dsts in graph.values() for d in dsts}
    assert seen - set(ALLOWED) == set(), "packages missing from docs/architecture.md"
    assert len(ALLOWED) >= 16 and {"core", "lmi", "fde", "report", "cli"} <= set(ALLOWED)
    found = [m for m in CORE if (ROOT / "fodesign" / f"{m}.py").is_file()
             or (ROOT / "fodesign" / m / "__init__.py").is_file()]  # fmt: skip
    assert sorted(found) == sorted(CORE)


def test_no_forbidden_arrow():
    bad = checker.forbidden_arrows(checker.package_graph(IMPORTS, CORE), ALLOWED)
    assert not bad, "arrows docs/architecture.md forbids:\n" + "\n".join(bad)


def test_no_import_cycle_between_packages():
    graph = checker.package_graph(IMPORTS, CORE)
    cycles = checker.cycles({k: set(v) for k, v in graph.items()})
    assert not cycles, f"package cycles: {cycles}"


def test_no_import_cycle_between_modules():
    cycles = checker.cycles(checker.module_graph(IMPORTS))
    assert not cycles, "module cycles (function-level imports counted):\n" + "\n".join(
        " <-> ".join(c) for c in cycles
    )


#: Longest module, in lines.
MAX_LINES = 500
#: Exceptions to MAX_LINES, each naming its issue; a file may only shrink here (its entry is its
#: length today). None today.
LONG_FILES: dict[str, int] = {}


def test_no_file_over_500_lines():
    long = checker.long_files(ROOT, MAX_LINES)
    grown = {f: n for f, n in long.items() if n > LONG_FILES.get(f, MAX_LINES)}
    assert not grown, f"files over {MAX_LINES} lines (split them): {grown}"
    stale = sorted(f for f in LONG_FILES if f not in long)
    assert not stale, f"no longer over {MAX_LINES} lines: drop them from LONG_FILES: {stale}"


def test_no_private_name_across_packages():
    bad = checker.private_imports(IMPORTS, CORE)
    assert not bad, "private names imported across packages:\n" + "\n".join(bad)


def _loaded_after(statement: str) -> set[str]:
    code = f"import sys; {statement}; print('\\n'.join(sorted(sys.modules)))"
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         cwd=ROOT, timeout=120, check=True)  # fmt: skip
    return set(res.stdout.split())


@pytest.mark.parametrize(
    ("statement", "absent"),
    [
        # the solver's names come from fodesign.solver_names, not the solver (ctypes itself is
        # loaded by numpy >= 2; the solver's ctypes user is fodesign.fde.compiled_loop)
        (
            "import fodesign.scenario",
            (
                "casadi",
                "matplotlib",
                "cvxpy",
                "fodesign.simulation",
                "fodesign.fde",
                "fodesign.fde.compiled_loop",
                "scipy.optimize",
            ),
        ),  # fmt: skip
        ("import fodesign", ("casadi", "matplotlib", "cvxpy", "fodesign.simulation", "numpy")),
        ("import codegen", ("matplotlib", "cvxpy", "fodesign.simulation", "fodesign.report")),
    ],
)
def test_light_imports(statement, absent):
    loaded = _loaded_after(statement)
    assert not [m for m in absent if m in loaded], sorted(m for m in absent if m in loaded)


def test_version_loads_no_solver():
    """``fodesign --version`` builds the whole parser (every subcommand's choices) from names
    alone: no solver, CasADi, SciPy or numpy."""
    code = ("import sys\nfrom fodesign.cli import main\ntry:\n    main(['--version'])\n"
            "except SystemExit as e:\n    assert e.code == 0\n"
            "print('\\n'.join(sorted(sys.modules)))")  # fmt: skip
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=ROOT,
                         timeout=120, check=True)  # fmt: skip
    loaded = set(res.stdout.split())
    assert "fodesign" in res.stdout
    heavy = ("fodesign.fde", "fodesign.simulation.driver", "casadi", "scipy", "numpy", "sympy")
    assert not [m for m in heavy if m in loaded], sorted(m for m in heavy if m in loaded)


def test_import_sets_no_environment_variable():
    code = ("import os; before = dict(os.environ); import fodesign, fodesign.scenario; "
            "print(sorted(set(os.environ.items()) ^ set(before.items())))")  # fmt: skip
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=ROOT,
                         timeout=120, check=True, env={"PATH": "/usr/bin:/bin"})  # fmt: skip
    assert res.stdout.strip() == "[]"


def test_simulation_is_a_module_and_simulate_a_function():
    code = ("import fodesign, fodesign.simulation as m, types; "
            "assert isinstance(m, types.ModuleType); assert callable(fodesign.simulate); "
            "assert not isinstance(fodesign.simulate, types.ModuleType); "
            "print(fodesign.__version__)")  # fmt: skip
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=ROOT,
                         timeout=120)  # fmt: skip
    assert res.returncode == 0, res.stderr
    assert res.stdout.strip()
