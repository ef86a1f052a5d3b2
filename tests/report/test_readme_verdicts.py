"""The README's stated verdicts on the paper's claims are the ones the report computes
(issue 21): its verdict table is parsed and checked against the quick report's claims."""

from __future__ import annotations

import re
from pathlib import Path

from fodesign.report.claims import CLAIM_IDS, VERDICTS

README = Path(__file__).resolve().parents[2] / "README.md"
ROW = re.compile(r"^\| (holds|refuted|not reproduced|not checkable) \| (.+) \|$", re.M)


def readme_verdicts(text: str) -> dict[str, str]:
    """``{claim id: verdict}`` from the README's table of verdicts on ``paper``."""
    out: dict[str, str] = {}
    for verdict, cell in ROW.findall(text):
        for cid in re.findall(r"`([A-Za-z0-9_]+)`", cell):
            assert cid not in out, f"{cid} listed twice in the README"
            out[cid] = verdict
    return out


def test_parser_reads_every_row():
    text = "| holds | `a`, `b` (why) |\n| refuted | `c` |\n| other | `d` |\n"
    assert readme_verdicts(text) == {"a": "holds", "b": "holds", "c": "refuted"}


def test_readme_verdicts_are_the_reports(quick_report):
    assert quick_report.returncode == 0, quick_report.stderr[-2000:]
    stated = readme_verdicts(README.read_text(encoding="utf-8"))
    assert len(stated) >= 20 and set(stated.values()) <= set(VERDICTS)
    assert set(stated) <= set(CLAIM_IDS), set(stated) - set(CLAIM_IDS)
    computed = {c["id"]: c["verdict"] for c in quick_report.metrics["claims"]}
    assert quick_report.metrics["scenario"]["name"] == "paper"
    wrong = {cid: (v, computed[cid]) for cid, v in stated.items() if computed[cid] != v}
    assert not wrong, f"README says (stated, computed): {wrong}"
