"""One quick report built through the real command line, shared by the report tests."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]


@dataclass(frozen=True)
class Built:
    out: Path
    returncode: int
    stdout: str
    stderr: str

    @property
    def metrics(self) -> dict:
        return json.loads((self.out / "metrics.json").read_text(encoding="utf-8"))

    @property
    def html(self) -> str:
        return (self.out / "report.html").read_text(encoding="utf-8")


@pytest.fixture(scope="session")
def quick_report(tmp_path_factory) -> Built:
    """``fodesign report --quick --out DIR`` (the default scenario: paper + repaired)."""
    out = tmp_path_factory.mktemp("report") / "quick"
    env = dict(os.environ, PYTHONPATH=str(ROOT) + os.pathsep + os.environ.get("PYTHONPATH", ""))
    proc = subprocess.run(
        [sys.executable, "-m", "fodesign.cli", "report", "--quick", "--no-fair-comparison",
         "--out", str(out)],
        capture_output=True, text=True, cwd=ROOT, env=env, timeout=600,
    )  # fmt: skip
    return Built(out=out, returncode=proc.returncode, stdout=proc.stdout, stderr=proc.stderr)
