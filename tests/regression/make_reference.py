"""Write the regression references pinned by ``test_pinned.py`` (run on purpose, never by CI).

``python tests/regression/make_reference.py`` records short closed-loop runs (every
``STRIDE``-th solver step) and the quick report's claims table. Re-run it only when a change
is *meant* to move these numbers, and say why in the commit.
"""

from __future__ import annotations

import json
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
DATA = HERE / "data"
STRIDE = 10
#: (file stem, scenario, options of fodesign.simulate)
RUNS = (
    ("paper_pece", "paper", {"t_end": 0.4}),
    ("repaired_pece", "repaired", {"t_end": 2.0}),
    ("repaired_trapezoid", "repaired", {"t_end": 0.5, "method": "trapezoid"}),
    ("repaired_fault_free", "repaired", {"t_end": 1.0, "faults": False}),
    ("repaired_pid", "repaired", {"t_end": 0.5, "controller": "pid"}),
)
#: Claim fields pinned (the rest is prose that may be reworded).
CLAIM_FIELDS = ("id", "verdict", "measured")


def run_reference(scenario: str, options: dict):
    import fodesign

    return fodesign.simulate(fodesign.load_scenario(scenario), **options)


def pinned_arrays(traj) -> dict[str, np.ndarray]:
    rows = slice(None, None, STRIDE)
    out = {"t": traj.t[rows], "y": traj.y[rows], "controls": traj.controls[rows]}
    if traj.observer_error is not None:
        out["observer_error"] = traj.observer_error[rows]
    out["blowup_t"] = np.array(np.nan if traj.blowup is None else traj.blowup.t)
    return out


def claims_table(metrics: dict) -> list[dict]:
    return [{k: c.get(k) for k in (*CLAIM_FIELDS, "scenario")} for c in metrics["claims"]]


#: Claims whose measurement is a wall time: pinned by id only (the machine is shared).
TIMED = ("per_update_time", "runtime_linear")
#: Scenarios whose quick report is pinned.
REPORTS = ("paper", "repaired")


def quick_report_claims(scenario: str) -> list[dict]:
    with tempfile.TemporaryDirectory() as tmp:
        subprocess.run([sys.executable, "-m", "fodesign.cli", "report", scenario, "--quick",
                        "--no-fair-comparison", "--out", f"{tmp}/r"],
                       check=True, capture_output=True)  # fmt: skip
        return claims_table(json.loads(Path(tmp, "r", "metrics.json").read_text()))


def main() -> None:
    DATA.mkdir(exist_ok=True)
    for stem, scenario, options in RUNS:
        np.savez_compressed(DATA / f"{stem}.npz", **pinned_arrays(run_reference(scenario, options)))
    for scenario in REPORTS:
        table = quick_report_claims(scenario)
        (DATA / f"claims_{scenario}.json").write_text(json.dumps(table, indent=1) + "\n")


if __name__ == "__main__":
    main()
