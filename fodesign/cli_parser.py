"""The ``fodesign`` argument parser class, shared by the CLI's subcommand modules."""

from __future__ import annotations

import argparse

from fodesign.errors import EXIT_INVALID_INPUT


class Parser(argparse.ArgumentParser):
    """argparse with one-line errors and exit code 2 (its default code, kept explicit)."""

    def error(self, message: str) -> None:  # type: ignore[override]
        self.exit(EXIT_INVALID_INPUT, f"fodesign: error: {message}\n")
