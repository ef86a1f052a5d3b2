"""Exceptions and exit codes shared by every fodesign front end.

Exceptions subclass built-ins (python-control style) and carry the offending *field* so the CLI
can print one line: ``<field>: expected X, got Y``.
"""

from __future__ import annotations

EXIT_OK = 0
EXIT_CONDITIONS_FAIL = 1
EXIT_INVALID_INPUT = 2
EXIT_BLOWUP = 3


class ScenarioError(ValueError):
    """Invalid scenario, edge list or option; ``field`` names the offending part."""

    def __init__(self, field: str, message: str) -> None:
        self.field = field
        self.message = message
        super().__init__(f"{field}: {message}")


class ExpressionError(ScenarioError):
    """An expression string uses something outside the whitelist."""


class BlowUpError(RuntimeError):
    """A simulation left the finite/bounded region; the message names time, agent, variable."""
