"""MkDocs hook: the command-line reference, generated from ``fodesign.cli.build_parser()``.

A page containing the marker ``<!-- fodesign-cli-reference -->`` gets it replaced by one
section per subcommand (and per sub-subcommand such as ``scenario show``): its usage line,
description and a table of every positional argument and option, read from the argparse
parser itself, so the reference cannot drift from the code. ``tests/docs`` imports
:func:`render` to check that every subcommand of ``fodesign --help`` is listed.
"""

from __future__ import annotations

import argparse
import html

MARKER = "<!-- fodesign-cli-reference -->"
#: Replaced by the table of :func:`fodesign.report.tables.metric_definitions` (the report's own).
METRICS_MARKER = "<!-- fodesign-metric-definitions -->"


def _subparsers(parser: argparse.ArgumentParser) -> dict[str, argparse.ArgumentParser]:
    """The subcommands of ``parser`` in the order they were added (empty if none)."""
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            return dict(action.choices.items())
    return {}


def _help_of(parser: argparse.ArgumentParser, name: str) -> str:
    for action in parser._actions:
        if isinstance(action, argparse._SubParsersAction):
            for choice in action._choices_actions:
                if choice.dest == name:
                    return choice.help or ""
    return ""


def _cell(text: object) -> str:
    return html.escape(str(text), quote=False).replace("|", "&#124;").replace("\n", " ")


def _option_rows(parser: argparse.ArgumentParser) -> list[str]:
    rows = []
    for a in parser._actions:
        if isinstance(a, argparse._SubParsersAction | argparse._HelpAction):
            continue
        if a.option_strings:
            meta = f" {a.metavar or a.dest.upper()}" if a.nargs != 0 else ""
            names = ", ".join(f"`{s}{meta}`" for s in a.option_strings)
        else:
            names = f"`{a.metavar or a.dest}`" + (" (optional)" if a.nargs == "?" else "")
        text = _cell(a.help % {"default": a.default, "prog": parser.prog} if a.help else "")
        extra = []
        if a.choices is not None:
            extra.append("choices: " + ", ".join(f"`{c}`" for c in a.choices))
        if a.required and a.option_strings:
            extra.append("**required**")
        if a.default not in (None, False, argparse.SUPPRESS) and a.nargs != 0:
            extra.append(f"default: `{a.default}`")
        if extra:
            text += "<br>" + "; ".join(extra)
        rows.append(f"| {names} | {text} |")
    return rows


def _section(parser: argparse.ArgumentParser, title: str, level: int, help_: str) -> list[str]:
    out = [f"{'#' * level} `{title}`", ""]
    if help_:
        out += [f"*{_cell(help_)}*", ""]
    fmt = argparse.HelpFormatter(parser.prog, width=96)  # not the terminal's width
    fmt.add_usage(parser.usage, parser._actions, parser._mutually_exclusive_groups, prefix="")
    usage = fmt.format_help().strip()
    out += ["```text", usage, "```", ""]
    if parser.description:
        out += [_cell(parser.description), ""]
    rows = _option_rows(parser)
    if rows:
        out += ["| argument | meaning |", "|---|---|", *rows, ""]
    for name, sub in _subparsers(parser).items():
        out += _section(sub, f"{title} {name}", level + 1, _help_of(parser, name))
    return out


def render() -> str:
    """The reference of ``fodesign`` and each subcommand, as Markdown."""
    from fodesign.cli import build_parser

    parser = build_parser()
    lines = _section(parser, "fodesign", 2, "")
    return "\n".join(lines)


def subcommands() -> list[str]:
    """The names of ``fodesign``'s subcommands, in the parser's order."""
    from fodesign.cli import build_parser

    return list(_subparsers(build_parser()))


def render_metrics() -> str:
    """The report's metric definitions (quoted from :mod:`fodesign.metrics`), as a table."""
    from fodesign.report.tables import metric_definitions

    rows = ["| metric | definition | how the report applies it |", "|---|---|---|"]
    for d in metric_definitions():
        ref = f"[`{d.function.rsplit('.', 1)[-1]}`][{d.function}]"
        rows.append(f"| {_cell(d.name)} | {_cell(d.definition)} ({ref}) | {_cell(d.applied)} |")
    return "\n".join(rows)


def on_page_markdown(markdown: str, **kwargs) -> str:
    """MkDocs event: replace the markers by the generated reference and tables."""
    if MARKER in markdown:
        markdown = markdown.replace(MARKER, render())
    if METRICS_MARKER in markdown:
        markdown = markdown.replace(METRICS_MARKER, render_metrics())
    return markdown
