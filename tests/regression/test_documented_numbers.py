"""The numbers written in README, notes/ and repaired.yaml's comments, recomputed (issue 11).

Each documented figure is formatted here from the current code's output and must appear in its
file (whitespace-normalised): a change that moves a number makes this fail until the text is
updated. Runs: `repaired`, pece, h = 1e-3, full grid, T = 50 s with and without faults, and
sign_k = 10 and 20 with the former gains 100 to 26 s (about 40 s of one core).
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest

import fodesign
from fodesign.check import run_check
from fodesign.report.run import RunSpec, execute

ROOT = Path(__file__).resolve().parents[2]
FILES = {"readme": ROOT / "README.md", "notes": ROOT / "notes" / "repaired-scenario.md",
         "yaml": ROOT / "fodesign" / "scenario" / "builtin" / "repaired.yaml"}  # fmt: skip


def _text(key: str) -> str:
    raw = FILES[key].read_text(encoding="utf-8")
    if key == "yaml":  # comments continue over lines starting with "#"
        raw = raw.replace("\n  #  ", " ").replace("\n  #", " ")
    return " ".join(raw.split())


@pytest.fixture(scope="module")
def runs():
    sc = fodesign.load_scenario("repaired")
    xi = run_check(sc, sdp=False).part.analysis.hull_weights
    out = {}
    for name, faults in (("faults", True), ("no_faults", False)):
        out[name] = execute(RunSpec(scenario=sc, controller="symbolic", faults=faults,
                                    t_end=50.0), hull_weights=xi, max_samples=10**9)  # fmt: skip
    gam = sc.controller.gamma.copy()
    gam[:, 2:] = 100.0  # the gains before issue 11's tuning, for the sign_k history
    for k in (10.0, 20.0):
        v = dataclasses.replace(sc, controller=dataclasses.replace(sc.controller, sign_k=k,
                                                                   gamma=gam))  # fmt: skip
        out[f"k{k:g}"] = execute(RunSpec(scenario=v, controller="symbolic", faults=True,
                                         t_end=26.0))  # fmt: skip
    return out


def _snippets(runs) -> dict[str, list[str]]:
    # the numbers as metrics.json holds them (each run's JSON record)
    f, n, k, k20 = (runs[x].record["metrics"] for x in ("faults", "no_faults", "k10", "k20"))
    tr = runs["faults"].traj
    t_umax = float(tr.t[np.unravel_index(np.abs(tr.controls).argmax(), tr.controls.shape)[0]])
    sf, sn = f["settling_band_sensitivity"], n["settling_band_sensitivity"]
    rec = f["recovery_band_sensitivity"]
    lm = f["leader_motion"]
    fit = f["observer_decay"]

    history = (
        f"(gamma 100: k = 10 gives fault peak {k['peak_excursion']:.3f} and "
        f"{k['recovery_time']:.2f} s, k = 20 gives {k20['peak_excursion']:.3f} and "
        f"{k20['recovery_time']:.2f} s)"
    )

    def bands(d, fmt="{:.2f}"):
        return " / ".join(fmt.format(d[b]) for b in ("0.02", "0.05", "0.1"))

    def e4(x):
        return f"{x / 1e4:.2f}e4"

    return {
        "readme": [
            f"leaders ≤ {lm['speed_max']:.3g}/s after 5 s",
            f"time-weighted RMSE {f['rmse']:.3f} over 50 s, {f['rmse_after_transient']:.3f} "
            f"after 5 s ({n['rmse_after_transient']:.3f} without faults)",
            f"fault-free settling {bands(sn)} s at bands 0.02 / 0.05 / 0.1",
            f"the error peaks at {f['peak_excursion']:.3f} and is back in the 0.05 band "
            f"{f['recovery_time']:.2f} s after the onset ({rec['0.02']:.2f} s at band 0.02)",
            f"max |u| = {f['max_abs_u']:.0f} at the first steps",
            f"decays as t^-{fit['power_exponent']:.2f} (a power law",
        ],
        "notes": [
            f"| {n['rmse']:.3f} | {f['rmse']:.3f} |",
            f"| {n['rmse_after_transient']:.3f} | {f['rmse_after_transient']:.3f} |",
            f"| {n['rmse_windows']['fault']:.2g} | {f['rmse_windows']['fault']:.3g} |",
            f"| {bands(sn)} s | {bands(sf)} s |",
            f"| — | {bands(rec)} s |",
            f"| — | {f['peak_excursion']:.3f} |",
            f"| {n['max_abs_u']:.0f} | {f['max_abs_u']:.0f} |",
            f"| {e4(n['effort'])} | {e4(f['effort'])} |",
            f"t^-{fit['power_exponent']:.2f} (R² {fit['power_r2']:.3f})",
            f"from | {n['observer_true_convergence']:.3f} s | "
            f"{f['observer_true_convergence']:.3f} s",
            f"| {lm['speed_max']:.3g}/s / {lm['displacement']:.2g} |",
            f"displacement {lm['displacement']:.2g} < one band",
            f"The fault peak {f['peak_excursion']:.3f} "
            f"{'stays inside' if f['peak_excursion'] < 0.05 else 'leaves'} the 0.05 band "
            f"(recovery {rec['0.05']:.2f} s); a band of 0.02 gives {rec['0.02']:.2f} s",
            history,
        ],
        "yaml": [
            history,
            f"raise the first-step |u| ({f['max_abs_u']:.0f} at t = {t_umax:.3f} s)",
        ],
    }


@pytest.mark.slow
def test_documented_numbers_are_the_current_output(runs):
    stale = [(key, s) for key, items in _snippets(runs).items() for s in items
             if " ".join(s.split()) not in _text(key)]  # fmt: skip
    assert not stale, "stale or missing documented numbers:\n" + "\n".join(
        f"  {FILES[k].name}: {s}" for k, s in stale
    )
