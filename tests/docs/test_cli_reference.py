"""The site's CLI reference (docs/hooks/cli_reference.py) covers every subcommand and option."""

from __future__ import annotations

import importlib.util
import re
import subprocess
import sys
from pathlib import Path

from fodesign.cli import build_parser

ROOT = Path(__file__).resolve().parents[2]


def _hook():
    spec = importlib.util.spec_from_file_location(
        "cli_reference", ROOT / "docs/hooks/cli_reference.py"
    )
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def _help_subcommands() -> list[str]:
    out = subprocess.run([sys.executable, "-m", "fodesign.cli", "--help"], capture_output=True,
                         text=True, check=True, cwd=ROOT, timeout=120).stdout  # fmt: skip
    return re.search(r"\{([a-z,_-]+)\}", out).group(1).split(",")


def test_reference_lists_every_subcommand_of_fodesign_help():
    hook = _hook()
    text = hook.render()
    names = _help_subcommands()
    assert names == hook.subcommands()
    for name in names:
        assert f"### `fodesign {name}`" in text, name


def test_reference_lists_every_option_and_sub_subcommand():
    text = _hook().render()
    parser = build_parser()
    stack = [(parser, "fodesign")]
    seen = 0
    while stack:
        p, title = stack.pop()
        assert f"`{title}`" in text, title
        for action in p._actions:
            for opt in action.option_strings:
                if opt not in ("-h", "--help"):
                    assert f"`{opt}" in text, (title, opt)
                    seen += 1
            for name, sub in (
                getattr(action, "choices", None).items()
                if hasattr(action, "_name_parser_map")
                else ()
            ):
                stack.append((sub, f"{title} {name}"))
    assert seen > 40  # the walk reached the subcommands' options


def test_metric_table_comes_from_the_report():
    from fodesign.report.tables import metric_definitions

    table = _hook().render_metrics()
    assert table.count("\n") == len(metric_definitions()) + 1
