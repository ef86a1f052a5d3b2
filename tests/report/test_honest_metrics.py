"""Issue 11: full-grid metrics through the report's run path, fault windows, and framing."""

from __future__ import annotations

import dataclasses
import json
import subprocess
import sys
from html.parser import HTMLParser

import numpy as np
import pytest

import fodesign
from fodesign.check import run_check
from fodesign.report.run import RunSpec, bias_scenario, execute, plan_runs

ROOT = __import__("pathlib").Path(__file__).resolve().parents[2]


@pytest.fixture(scope="module")
def repaired():
    return fodesign.load_scenario("repaired")


def _early_fault(sc, start: float, end: float, bias: float):
    """``sc`` with every fault moved to [start, end] and a larger bias (a short test horizon)."""
    fol = tuple(dataclasses.replace(f, faults=tuple(dataclasses.replace(
        w, start=start, end=end, bias=(bias,) * len(w.bias)) for w in f.faults))
        for f in sc.followers)  # fmt: skip
    return dataclasses.replace(sc, followers=fol)


def test_metrics_do_not_move_with_the_plotting_stride(repaired):
    spec = RunSpec(scenario=repaired, controller="symbolic", faults=True, t_end=0.5)
    n = 501
    got = [execute(spec, max_samples=n // k) for k in (1, 5, 10)]
    assert [len(r.traj.t) for r in got][0] == n and len(got[2].traj.t) < n // 5
    for r in got[1:]:
        for key in ("rmse", "max_abs_u", "effort", "settling_time"):
            assert getattr(r.metrics, key) == pytest.approx(getattr(got[0].metrics, key),
                                                            rel=1e-3), key  # fmt: skip
            assert r.record["metrics"][key] == getattr(r.metrics, key)  # the JSON edge
        assert r.metrics.observer.convergence == pytest.approx(
            got[0].metrics.observer.convergence, rel=1e-3)  # fmt: skip
    # the old way (metrics on a save stride) loses the first-step spike of |u|
    strided = fodesign.simulate(repaired, t_end=0.5, save_every=5)
    assert np.abs(strided.controls).max() < 0.9 * got[0].metrics.max_abs_u


def test_recovery_and_peak_are_nonzero_with_faults_and_zero_without(repaired):
    sc = _early_fault(repaired, 2.0, 2.5, 3.0)
    xi = run_check(sc, sdp=False).part.analysis.hull_weights
    on = execute(RunSpec(scenario=sc, controller="symbolic", faults=True, t_end=3.0),
                 hull_weights=xi).metrics  # fmt: skip
    off = execute(RunSpec(scenario=sc, controller="symbolic", faults=False, t_end=3.0),
                  hull_weights=xi).metrics  # fmt: skip
    assert on.fault_window == (2.0, 2.5) and off.fault_window is None
    assert on.recovery_time > 0 and on.peak_excursion > 0.05
    assert off.recovery_time == 0.0 and off.peak_excursion == 0.0
    # the same named windows on both runs, and the fault raises the fault window's RMSE
    assert on.windows == off.windows
    assert on.rmse_windows.fault > off.rmse_windows.fault
    assert set(on.settling_band_sensitivity.as_dict()) == {"0.02", "0.05", "0.1"}
    assert on.observer.true_convergence is not None and on.observer.error_ratio > 1


def test_the_bias_fault_of_section_5_1_is_its_own_run(repaired):
    import sympy as sp

    from fodesign.scenario.expr import t

    b = bias_scenario(repaired)
    assert all(w.bias == (sp.cos(sp.Rational(5, 2) * t),) * 3 and w.effectiveness == 0.55
               for f in b.followers for w in f.faults)  # fmt: skip
    specs = plan_runs([repaired], t_end=1.0)
    assert sum(s.bias for s in specs) == 1 and [s for s in specs if s.bias][0].faults


class _Text(HTMLParser):
    def __init__(self):
        super().__init__()
        self.text, self.heads = [], []
        self._th = False

    def handle_starttag(self, tag, attrs):
        self._th = tag == "th"

    def handle_endtag(self, tag):
        self._th = False

    def handle_data(self, data):
        self.text.append(data)
        if self._th:
            self.heads.append(data.strip())


@pytest.fixture(scope="module")
def repaired_report(tmp_path_factory):
    out = tmp_path_factory.mktemp("rep") / "r"
    subprocess.run([sys.executable, "-m", "fodesign.cli", "report", "repaired", "--quick",
                    "--no-fair-comparison", "--out", str(out)],
                   check=True, capture_output=True, cwd=ROOT)  # fmt: skip
    return out


def test_repaired_report_has_the_banner_and_the_paper_column(repaired_report):
    m = json.loads((repaired_report / "metrics.json").read_text())
    fr = m["framing"]
    assert fr["paper_example"] is False and "parameters.scale" in fr["changes"]
    p = _Text()
    p.feed((repaired_report / "report.html").read_text())
    text = " ".join(p.text)
    assert "Modified problem." in text and "parameters.scale" in text
    assert "paper" in p.heads  # the claims table's paper column
    md = (repaired_report / "report.md").read_text()
    first = md.split("## ")[0] + md.split("## ")[1][:2000]
    assert "Modified problem." in first
    table = next(line for line in md.splitlines() if line.startswith("| claim |"))
    assert "| paper |" in table
    assert "all conditions hold" not in text and "all conditions hold" not in md
    ids = {c["id"] for c in m["claims"]}
    assert {"containment", "lemma6", "P_positive", "assumption2", "ideal_gains",
            "observer_exponential", "smooth_control", "bias_fault_rejection",
            "recovery_time"} <= ids  # fmt: skip
