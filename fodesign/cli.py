"""Command-line interface: the one composition root that wires the stages together.

Exit codes: 0 success (every condition holds), 1 a condition fails, 2 invalid input,
3 a detected blow-up. Invalid input prints one line ``fodesign: error: <field>: <message>``
on stderr and writes nothing.
"""

from __future__ import annotations

import argparse
import sys
import traceback
from collections.abc import Sequence

from fodesign.cli_codegen import add_codegen, cmd_codegen
from fodesign.cli_inspect import (
    add_check,
    add_model,
    add_scenario,
    add_topology,
    cmd_check,
    cmd_model,
    cmd_scenario,
    cmd_topology,
)
from fodesign.cli_parser import Parser
from fodesign.cli_simulate import add_simulate, cmd_simulate
from fodesign.cli_sweep import add_sweep, cmd_sweep
from fodesign.errors import (
    EXIT_INTERNAL,
    EXIT_INTERRUPTED,
    EXIT_INVALID_INPUT,
    EXIT_OK,
    BlowUpError,
    FodesignError,
)


def _cmd_report(args: argparse.Namespace) -> int:
    from fodesign.cli_report import cmd_report

    return cmd_report(args)


def _cmd_tune(args: argparse.Namespace) -> int:
    from fodesign.cli_tune import cmd_tune

    return cmd_tune(args)


COMMANDS = {
    "scenario": cmd_scenario,
    "check": cmd_check,
    "topology": cmd_topology,
    "model": cmd_model,
    "codegen": cmd_codegen,
    "simulate": cmd_simulate,
    "report": _cmd_report,
    "sweep": cmd_sweep,
    "tune": _cmd_tune,
}


def build_parser() -> argparse.ArgumentParser:
    """The ``fodesign`` argument parser (exposed for documentation and tests)."""
    p = Parser(
        prog="fodesign",
        description="Design and verify fault-tolerant containment controllers for "
        "fractional-order multi-agent systems (Hu & Niazi: IT2 fuzzy logic, adaptive observers).",
    )
    from fodesign import __version__

    p.add_argument("--version", action="version", version=f"fodesign {__version__}")
    p.add_argument(
        "--debug",
        action="store_true",
        help="show the Python traceback of an internal error (for bug reports)",
    )
    sub = p.add_subparsers(dest="command", required=True, parser_class=Parser)
    add_scenario(sub)
    add_check(sub)
    add_topology(sub)
    add_model(sub)
    add_codegen(sub)
    add_simulate(sub)
    from fodesign.cli_report import add_report

    add_report(sub)
    add_sweep(sub)
    from fodesign.cli_tune import add_tune

    add_tune(sub)
    return p


#: Longest field and message printed (a 400 KB key must not reach the terminal whole).
MAX_FIELD, MAX_MESSAGE = 100, 280


def _one_line(exc: FodesignError | Exception) -> str:
    """``field: message`` on one line, each part capped (the rest summarised by its length)."""

    def cap(text: str, limit: int) -> str:
        text = " ".join(str(text).split())  # one line, whatever the input held
        return text if len(text) <= limit else f"{text[: limit - 30]}... ({len(text)} characters)"

    message = cap(exc.message, MAX_MESSAGE)
    return f"{cap(exc.field, MAX_FIELD)}: {message}" if exc.field else message


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``fodesign`` console script; returns the exit code.

    Every error fodesign reports derives from :class:`fodesign.errors.FodesignError` (the
    solver's ``FdeInputError`` and codegen's ``CodegenError`` included) or, from the pure
    certificate layer, :class:`lmi.errors.LmiError` (exit 2), and prints one line with its own
    exit code; Ctrl-C prints one line and exits 130. Anything else is a
    bug: one line asking for a report, exit 70, and the traceback only with ``--debug``.
    """
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return COMMANDS[args.command](args)
    except FodesignError as exc:
        kind = "blow-up" if isinstance(exc, BlowUpError) else "error"
        print(f"fodesign: {kind}: {_one_line(exc)}", file=sys.stderr)
        return exc.exit_code
    except KeyboardInterrupt:
        print("fodesign: interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED
    except BrokenPipeError:
        return EXIT_OK
    except Exception as exc:  # a bug: say so, and keep the traceback out of the user's way
        from lmi.errors import LmiError  # lmi's own root (pure); the check layer translates it

        if isinstance(exc, LmiError):  # one that reached here through another stage
            print(f"fodesign: error: {_one_line(exc)}", file=sys.stderr)
            return EXIT_INVALID_INPUT
        if getattr(args, "debug", False):
            traceback.print_exc()
        first = str(exc).splitlines()[0][:200] if str(exc) else ""
        print(
            f"fodesign: internal error ({type(exc).__name__}: {first}); please report it "
            "with the command line (rerun with --debug for the traceback)",
            file=sys.stderr,
        )
        return EXIT_INTERNAL


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
