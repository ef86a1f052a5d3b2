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


def _same(a, b, *, abs_tol: float = 1e-12) -> bool:
    if isinstance(a, float) and isinstance(b, float):
        close = math.isclose(a, b, rel_tol=1e-9, abs_tol=abs_tol)
        return close or (math.isnan(a) and math.isnan(b))
    return a == b


def exponent_sensitivity(divergence: dict) -> float:
    """How far one rounding (one ulp of a state) can move a finite-time exponent (issue 25).

    The exponent is the least-squares slope of ln|delta(t)| over the fit window of length L,
    and delta is a difference of two trajectories delta0 apart: a rounding of eps * |y| in a
    state moves ln|delta| by up to eps * |y| / min|delta|, with min|delta| >= delta0 *
    min(ratio, 1) in the linear regime, and the slope by that over L. At the quick reports'
    settings this is ~1e-5 (1/s): the separation is ~1e-10 of the state, so a BLAS of another
    thread count, CPU kernel or version moves the pinned value by 1e-7 .. 1e-6 relative
    (-0.3056364 against the pinned -0.3056360 on a fresh install), far above a 1e-9 tolerance
    and far below the claim's threshold (0.01).
    """
    eps = float(np.finfo(float).eps)
    worst = 0.0
    for st in divergence["starts"]:
        size = max(abs(x) for x in (*st["initial"], *st["final"]))
        low = divergence["delta0"] * min(st["ratio"], 1.0)
        length = st["fit_window"][1] - st["fit_window"][0]
        worst = max(worst, eps * size / low / length)
    return worst


#: Claims whose value amplifies rounding: the absolute tolerance of each, from the run's metrics.
SENSITIVE = {
    "leaders_chaotic": lambda metrics, scenario: exponent_sensitivity(
        metrics["chaos"][scenario]["fractional"]
    ),
}


@pytest.mark.slow
@pytest.mark.parametrize("scenario", REPORTS)
def test_quick_report_claims_match_reference(scenario, tmp_path):
    subprocess.run([sys.executable, "-m", "fodesign.cli", "report", scenario, "--quick",
                    "--no-fair-comparison", "--out", str(tmp_path / "r")],
                   check=True, capture_output=True, cwd=ROOT)  # fmt: skip
    metrics = json.loads((tmp_path / "r" / "metrics.json").read_text())
    got = claims_table(metrics)
    ref = json.loads((DATA / f"claims_{scenario}.json").read_text())
    assert [c["id"] for c in got] == [c["id"] for c in ref]
    for g, r in zip(got, ref, strict=True):
        if g["id"] in TIMED:
            continue
        assert g["verdict"] == r["verdict"], g["id"]
        tol = SENSITIVE[g["id"]](metrics, scenario) if g["id"] in SENSITIVE else 1e-12
        assert _same(g["measured"], r["measured"], abs_tol=tol), (g["id"], g["measured"],
                                                                  r["measured"], tol)  # fmt: skip
