"""Exceptions and exit codes shared by every fodesign front end.

One root, :class:`FodesignError`, carries the offending ``field`` and the ``exit_code`` the CLI
returns; every class also subclasses the built-in that fits (python-control style), so Python
callers can catch ``ValueError``. Messages say ``<field>: expected X, got Y``.
"""

from __future__ import annotations

EXIT_OK = 0
EXIT_CONDITIONS_FAIL = 1
EXIT_INVALID_INPUT = 2
EXIT_BLOWUP = 3
#: An exception that is not a FodesignError: a bug (BSD ``EX_SOFTWARE``).
EXIT_INTERNAL = 70
#: Ctrl-C (128 + SIGINT), the shell's convention.
EXIT_INTERRUPTED = 130

#: Longest user-supplied text echoed inside a message (an alias bomb must not reach stderr).
MAX_ECHO = 80


def echo(value: object, limit: int = MAX_ECHO) -> str:
    """``repr(value)`` cut to ``limit`` characters, for quoting user input in a message.

    Containers are summarised by type and length before any ``repr`` is built, so a value that
    expands to gigabytes (a YAML alias bomb) costs nothing here.
    """
    if isinstance(value, list | tuple | dict | set):
        head = type(value).__name__
        return f"a {head} of {len(value)} item{'s' if len(value) != 1 else ''}"
    if isinstance(value, str) and len(value) > limit:
        return repr(value[:limit]) + f"... ({len(value)} characters)"
    text = repr(value)
    return text if len(text) <= limit else text[: limit - 3] + "..."


def choices(names, limit: int = MAX_ECHO) -> str:
    """``['a', 'b', ...]`` for a message, cut to about ``limit`` characters (``+N more``)."""
    shown: list[str] = []
    used = 0
    for k, n in enumerate(names):
        item = echo(n, 24)
        if shown and used + len(item) > limit:
            return "[" + ", ".join(shown) + f", ... +{len(names) - k} more]"
        shown.append(item)
        used += len(item) + 2
    return "[" + ", ".join(shown) + "]"


class FodesignError(Exception):
    """Root of every error fodesign reports to a user; ``field`` names the offending part."""

    exit_code = EXIT_INVALID_INPUT

    def __init__(self, field: str, message: str) -> None:
        self.field = field
        self.message = message
        super().__init__(f"{field}: {message}" if field else message)

    def __reduce__(self):
        # the default pickles args only, which __init__ cannot take back: an error raised in a
        # worker process (a campaign case, a report run) must reach the caller intact
        return (_restored, (type(self), self.args, dict(self.__dict__)))


def _restored(cls: type, args: tuple, state: dict) -> FodesignError:
    err = cls.__new__(cls)
    Exception.__init__(err, *args)
    err.__dict__.update(state)
    return err


class ScenarioError(FodesignError, ValueError):
    """Invalid scenario, edge list or option (exit 2)."""


class ExpressionError(ScenarioError):
    """An expression string uses something outside the whitelist, or is degenerate."""


class OutputPathError(FodesignError, OSError):
    """An output path (``--out``, ``--json``) that cannot be written (exit 2), checked first."""


class ResourceError(FodesignError, MemoryError):
    """A run whose estimated memory or time exceeds a stated limit (exit 2, with the estimate)."""


class BlowUpError(FodesignError, RuntimeError):
    """A simulation left the finite/bounded region; the message names time, agent, variable."""

    exit_code = EXIT_BLOWUP

    def __init__(self, message: str, *, field: str = "") -> None:
        super().__init__(field, message)
