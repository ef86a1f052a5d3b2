"""Where generated code is cached (``$FODESIGN_CACHE_DIR``, else the platform's user cache
directory; never the working directory), what an unwritable cache gives (one line naming
FODESIGN_CACHE_DIR, exit 2), and what ``import codegen`` loads."""

from __future__ import annotations

import ast
import os
import subprocess
import sys
from pathlib import Path

import platformdirs
import pytest

from codegen.compiled import compile_controllers
from codegen.generate import CACHE_ENV, cache_root, generate_controller
from fodesign.errors import OutputPathError

ROOT = Path(__file__).resolve().parents[2]


def test_env_variable_names_the_cache(paper, tmp_path, monkeypatch):
    assert CACHE_ENV == "FODESIGN_CACHE_DIR"
    monkeypatch.setenv("FODESIGN_CACHE_DIR", str(tmp_path / "envcache"))
    gen = generate_controller(paper, 0)
    assert gen.directory.is_relative_to(tmp_path / "envcache" / "codegen")
    assert gen.source.is_file() and gen.manifest.is_file()


def test_default_is_the_platform_cache_not_the_working_directory(paper, tmp_path, monkeypatch):
    monkeypatch.delenv("FODESIGN_CACHE_DIR", raising=False)
    calls = []

    def user_cache_dir(app, *args, **kwargs):
        calls.append(app)
        return str(tmp_path / "platform" / app)

    monkeypatch.setattr(platformdirs, "user_cache_dir", user_cache_dir)
    work = tmp_path / "cwd"
    work.mkdir()
    monkeypatch.chdir(work)
    assert cache_root() == tmp_path / "platform" / "fodesign"
    gen = generate_controller(paper, 1)
    assert calls and set(calls) == {"fodesign"}
    assert gen.directory.is_relative_to(tmp_path / "platform" / "fodesign")
    assert list(work.iterdir()) == []  # no .fodesign-cache/ beside the user's files


@pytest.mark.parametrize("kind", ["under-a-file", "proc"])
def test_unwritable_cache_is_one_line_naming_the_variable(paper, tmp_path, monkeypatch, kind):
    (tmp_path / "file").write_text("x")
    bad = {"under-a-file": tmp_path / "file" / "cache", "proc": Path("/proc/fodesign-cache")}[kind]
    monkeypatch.setenv("FODESIGN_CACHE_DIR", str(bad))
    for call in (lambda: generate_controller(paper, 0), lambda: compile_controllers(paper)):
        with pytest.raises(OutputPathError) as info:
            call()
        err = info.value
        assert err.field == "FODESIGN_CACHE_DIR" and err.exit_code == 2
        assert "\n" not in str(err) and str(err).startswith("FODESIGN_CACHE_DIR: expected")
    assert (tmp_path / "file").read_text() == "x"


def test_cli_reports_an_unwritable_cache_in_one_line(tmp_path):
    # the composition root that compiles controllers: simulate --controller c
    (tmp_path / "file").write_text("x")
    env = dict(os.environ, FODESIGN_CACHE_DIR=str(tmp_path / "file" / "cache"))
    run = subprocess.run(
        [sys.executable, "-m", "fodesign.cli", "simulate", "paper", "--controller", "c",
         "--t-end", "0.01", "--out", str(tmp_path / "sim")],
        capture_output=True, text=True, timeout=300, env=env, cwd=tmp_path,
    )  # fmt: skip
    assert run.returncode == 2, run.stdout + run.stderr
    lines = run.stderr.strip().splitlines()
    assert len(lines) == 1 and "FODESIGN_CACHE_DIR" in lines[0], run.stderr
    assert "Traceback" not in run.stderr


# ----------------------------------------------------------------------------- imports

#: What codegen may import from fodesign (DESIGN: scenario <- graph <- symbolic <- codegen).
ALLOWED = ("fodesign.scenario", "fodesign.symbolic", "fodesign.errors", "fodesign.atomic",
           "fodesign.options", "fodesign.versions", "fodesign.fde",
           "fodesign.compiler", "fodesign.solver_names")  # fmt: skip


def _imports(path: Path) -> set[str]:
    out = set()
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.Import):
            out.update(a.name for a in node.names)
        elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
            out.add(node.module)
            out.update(f"{node.module}.{a.name}" for a in node.names)
    return out


def test_codegen_imports_only_the_layers_below_it():
    bad = {}
    for path in sorted((ROOT / "codegen").rglob("*.py")):
        names = _imports(path)
        wrong = sorted(n for n in names if (n == "fodesign" or n.startswith("fodesign."))
                       and not n.startswith(ALLOWED))  # fmt: skip
        wrong += sorted(n for n in names if n.split(".")[0] in ("matplotlib", "lmi"))
        if wrong:
            bad[path.name] = wrong
    assert not bad, bad


def _loaded_after(statement: str) -> set[str]:
    code = f"import sys; {statement}; print('\\n'.join(sorted(sys.modules)))"
    res = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         cwd=ROOT, timeout=120, check=True)  # fmt: skip
    return set(res.stdout.split())


HEAVY = ("fodesign.simulate", "fodesign.simulation", "fodesign.report", "matplotlib", "cvxpy")


def test_import_codegen_is_light():
    eager = [m for m in HEAVY if m in _loaded_after("import fodesign")]
    if eager:  # codegen cannot be lighter than the package it builds on
        pytest.skip(f"`import fodesign` itself loads {eager} (fodesign/__init__.py is not lazy)")
    loaded = _loaded_after("import codegen")
    assert not [m for m in HEAVY if m in loaded], sorted(m for m in HEAVY if m in loaded)
