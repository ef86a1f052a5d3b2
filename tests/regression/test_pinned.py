"""Same numbers after a refactor: short closed-loop runs and the quick reports' claims tables.

The references were written by ``make_reference.py`` from the code before the middle-layer
redesign (issue 9); a change that is meant to move them regenerates them and says why.
"""

from __future__ import annotations

import json
import math
import subprocess
import sys

import numpy as np
import pytest

from tests.regression.make_reference import (
    DATA,
    REPORTS,
    RUNS,
    TIMED,
    claims_table,
    pinned_arrays,
    run_reference,
)

ROOT = DATA.parents[2]


@pytest.mark.parametrize(("stem", "scenario", "options"), RUNS, ids=[r[0] for r in RUNS])
def test_trajectory_matches_reference(stem, scenario, options):
    ref = np.load(DATA / f"{stem}.npz")
    got = pinned_arrays(run_reference(scenario, options))
    assert set(got) == set(ref.files)
    for key in ref.files:
        a, b = got[key], ref[key]
        assert a.shape == b.shape, key
        np.testing.assert_allclose(a, b, rtol=1e-12, atol=1e-12, equal_nan=True, err_msg=key)


def _same(a, b) -> bool:
    if isinstance(a, float) and isinstance(b, float):
        return math.isclose(a, b, rel_tol=1e-9, abs_tol=1e-12) or (math.isnan(a) and math.isnan(b))
    return a == b


@pytest.mark.slow
@pytest.mark.parametrize("scenario", REPORTS)
def test_quick_report_claims_match_reference(scenario, tmp_path):
    subprocess.run([sys.executable, "-m", "fodesign.cli", "report", scenario, "--quick",
                    "--no-fair-comparison", "--out", str(tmp_path / "r")],
                   check=True, capture_output=True, cwd=ROOT)  # fmt: skip
    got = claims_table(json.loads((tmp_path / "r" / "metrics.json").read_text()))
    ref = json.loads((DATA / f"claims_{scenario}.json").read_text())
    assert [c["id"] for c in got] == [c["id"] for c in ref]
    for g, r in zip(got, ref, strict=True):
        if g["id"] in TIMED:
            continue
        assert g["verdict"] == r["verdict"], g["id"]
        assert _same(g["measured"], r["measured"]), (g["id"], g["measured"], r["measured"])
