"""The import graph DESIGN.md asks for, checked on the source (every import, including the ones
inside functions), and the weight of a light import.

Packages: fodesign's subsystems (``fodesign.<name>`` and its submodules), ``lmi`` and
``codegen``; ``core`` is the foundation every layer may use (errors, options, registry, atomic
writes, versions).
"""

from __future__ import annotations

import ast
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
CORE = {"errors", "options", "registry", "atomic", "versions", "compiler"}
PACKAGES = (
    "scenario", "graph", "symbolic", "fde", "simulation", "metrics", "baselines", "check",
    "compare", "report", "cli", "codegen", "lmi", "sweep", "tune",
)  # fmt: skip
#: Arrows DESIGN forbids outright (besides any cycle): the pure packages stay pure, and the
#: simulator takes its controller as an object (the composition roots wire the C one in).
FORBIDDEN = {
    "fde": set(PACKAGES) - {"fde"},
    "lmi": set(PACKAGES) - {"lmi"} | {"core"},
    "simulation": {"codegen", "report", "cli", "sweep", "tune", "check", "compare"},
    "scenario": set(PACKAGES) - {"scenario", "fde", "lmi"},
    "compare": {"report", "cli"},  # after metrics, before the report that renders its results
}


def package_of(module: str) -> str | None:
    """The package a dotted module name belongs to (None: outside the project)."""
    parts = module.split(".")
    if parts[0] in ("lmi", "codegen"):
        return parts[0]
    if parts[0] != "fodesign" or len(parts) == 1:
        return None
    if parts[1].startswith("cli_"):  # a subcommand's module is part of the composition root
        return "cli"
    return "core" if parts[1] in CORE else parts[1]


def _module_name(path: Path) -> str:
    rel = path.relative_to(ROOT).with_suffix("")
    parts = list(rel.parts)
    if parts[-1] == "__init__":
        parts.pop()
    return ".".join(parts)


def _imports(path: Path, mod: str | None = None) -> set[str]:
    """Every module an import statement in ``path`` names, anywhere in the file."""
    mod = mod or _module_name(path)
    pkg = mod if path.name == "__init__.py" else mod.rpartition(".")[0]
    out: set[str] = set()
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.Import):
            out.update(a.name for a in node.names)
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = pkg.split(".")
                base = base[: len(base) - (node.level - 1)]
                target = ".".join([*base, node.module] if node.module else base)
            else:
                target = node.module or ""
            out.add(target)
            # ``from fodesign import simulation`` imports the submodule
            out.update(f"{target}.{a.name}" for a in node.names)
    return out


def package_graph() -> dict[str, dict[str, set[str]]]:
    """``{importer: {imported: {files...}}}`` between packages."""
    graph: dict[str, dict[str, set[str]]] = {}
    for top in ("fodesign", "lmi", "codegen"):
        for path in sorted((ROOT / top).rglob("*.py")):
            src = package_of(_module_name(path))
            if src is None:
                continue
            for target in _imports(path):
                dst = package_of(target)
                if dst is None or dst == src or (target.count(".") == 0 and dst is None):
                    continue
                if target in ("fodesign",):
                    continue
                # ``from fodesign.x import name``: the name may be a module or an object; both
                # count against x, which is what the first part already says
                graph.setdefault(src, {}).setdefault(dst, set()).add(str(path.relative_to(ROOT)))
    return graph


def _cycles(graph: dict[str, dict[str, set[str]]]) -> list[list[str]]:
    out, seen = [], set()

    def visit(node: str, stack: list[str]) -> None:
        for nxt in graph.get(node, {}):
            if nxt in stack:
                cyc = stack[stack.index(nxt) :] + [nxt]
                key = frozenset(cyc)
                if key not in seen:
                    seen.add(key)
                    out.append(cyc)
            elif len(stack) < 12:
                visit(nxt, [*stack, nxt])

    for start in graph:
        visit(start, [start])
    return out


def test_no_import_cycle_between_packages():
    graph = package_graph()
    cycles = _cycles(graph)
    detail = [
        " -> ".join(c) + "  (" + "; ".join(
            f"{a}->{b}: {sorted(graph[a][b])[0]}" for a, b in zip(c, c[1:], strict=False)
        ) + ")"
        for c in cycles
    ]  # fmt: skip
    assert not cycles, "import cycles:\n" + "\n".join(detail)


def test_no_forbidden_arrow():
    graph = package_graph()
    bad = [
        f"{src} -> {dst} ({sorted(files)[0]})"
        for src, dsts in graph.items()
        for dst, files in dsts.items()
        if dst in FORBIDDEN.get(src, ())
    ]
    assert not bad, "arrows DESIGN forbids:\n" + "\n".join(bad)


def test_checker_sees_function_level_and_relative_imports(tmp_path):
    """The AST walk finds imports hidden inside functions and resolves relative ones (facts the
    cycle test relies on)."""
    f = tmp_path / "x.py"
    f.write_text("import os\ndef f():\n    from fodesign.report import build\n"
                 "    from ..graph import laplacian\n")  # fmt: skip
    found = _imports(f, "fodesign.simulation.driver")
    assert {"fodesign.report", "fodesign.report.build", "fodesign.graph"} <= found
    assert {package_of(m) for m in found} == {None, "report", "graph"}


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
