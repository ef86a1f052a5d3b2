"""One error root: each exception family a stage raises reaches a CLI user as one line with its
own exit code (2 for bad input), never as an internal error (exit 70) or a traceback."""

from __future__ import annotations

import dataclasses
import pickle

import pytest

from fodesign.cli import main
from fodesign.compiler import CodegenError, CompileError
from fodesign.errors import EXIT_INVALID_INPUT, BlowUpError, FodesignError, OutputPathError
from fodesign.fde import FdeInputError
from fodesign.fde.exceptions import WindowError
from fodesign.scenario.plants import PaperPlant
from fodesign.simulation import CONTROLLERS


def _run(argv: list[str], capsys) -> tuple[int, str]:
    code = main(argv)
    return code, capsys.readouterr().err


def _one_line_error(err: str, field: str) -> None:
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert lines[0].startswith(f"fodesign: error: {field}: "), err
    assert "Traceback" not in err and "internal error" not in err


def test_solver_and_codegen_errors_share_the_root():
    for cls, builtin in ((FdeInputError, ValueError), (CodegenError, RuntimeError)):
        assert issubclass(cls, FodesignError) and issubclass(cls, builtin)
        exc = cls("x", "expected y, got z")
        assert (exc.field, exc.exit_code) == ("x", EXIT_INVALID_INPUT)
        assert str(exc) == "x: expected y, got z"


@pytest.mark.parametrize(
    "exc",
    [
        FdeInputError("x", "expected y, got z"),
        WindowError(0.5, 2, -1.0),
        CompileError(["gcc", "-c", "a.c"], "a.c:1: error: nope\nmore"),
        BlowUpError("F1.s1 is non-finite at t = 0.3 s"),
        OutputPathError("--out", "expected a folder, got a file"),
    ],
    ids=lambda e: type(e).__name__,
)
def test_errors_survive_pickling(exc):
    # an error raised in a worker process (dask, a process pool) reaches the caller pickled
    back = pickle.loads(pickle.dumps(exc))
    assert type(back) is type(exc) and str(back) == str(exc) and back.args == exc.args
    assert vars(back) == vars(exc) and back.exit_code == exc.exit_code


@pytest.fixture
def bad_alpha_controller():
    """A registered controller whose loop hands the solver an order outside (0, 1]: the solver's
    own check (FdeInputError) is what reports it."""

    def build(scenario, *, faults, method):
        loop = CONTROLLERS.get("symbolic")(scenario, faults=faults, method=method)
        return dataclasses.replace(loop, alpha=loop.alpha * 0 + 1.5)

    CONTROLLERS.register("bad_alpha", build, doc="test fixture: alpha = 1.5")
    try:
        yield "bad_alpha"
    finally:
        CONTROLLERS.unregister("bad_alpha")


def test_fde_input_error_is_exit_2(bad_alpha_controller, tmp_path, capsys):
    argv = ["simulate", "paper", "--controller", bad_alpha_controller, "--t-end", "0.01",
            "--no-plots", "--out", str(tmp_path / "o")]  # fmt: skip
    code, err = _run(argv, capsys)
    assert code == EXIT_INVALID_INPUT
    _one_line_error(err, "alpha")
    assert not (tmp_path / "o").exists()  # nothing half-written


def test_codegen_error_is_exit_2(tmp_path, monkeypatch, capsys):
    """``$CC`` is a program that exits 1: the compile of ``--controller c`` fails
    (CompileError, a CodegenError) and the user sees the compiler named, not a bug report."""
    monkeypatch.setenv("CC", "false")
    monkeypatch.setenv("FODESIGN_CACHE_DIR", str(tmp_path / "cache"))
    argv = ["simulate", "paper", "--controller", "c", "--t-end", "0.01", "--no-plots",
            "--out", str(tmp_path / "o")]  # fmt: skip
    code, err = _run(argv, capsys)
    assert code == EXIT_INVALID_INPUT
    _one_line_error(err, "cc")
    assert "'false'" in err


def test_lmi_error_is_translated_by_the_check_layer(monkeypatch, capsys):
    """lmi raises its own root (it imports nothing of fodesign); ``check`` reports it with the
    field lmi named (here a plant whose delay is a string, not a sympy expression)."""
    monkeypatch.setattr(PaperPlant, "delay_expression", lambda self: "0.1")
    code, err = _run(["check", "paper", "--no-sdp"], capsys)
    assert code == EXIT_INVALID_INPUT
    _one_line_error(err, "delay")


def test_lmi_error_reaching_the_cli_is_exit_2(monkeypatch, capsys):
    """The CLI's last net: an LmiError from a stage that does not translate it."""
    import fodesign.cli as cli
    from lmi.errors import LmiError

    def raises(args):
        raise LmiError("omega1", "expected a square matrix, got shape (2, 3)")

    monkeypatch.setitem(cli.COMMANDS, "check", raises)
    code, err = _run(["check", "paper"], capsys)
    assert code == EXIT_INVALID_INPUT
    _one_line_error(err, "omega1")
