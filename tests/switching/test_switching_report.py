"""The switching section in both renderers (``report switching --quick``), and campaigns
whose base is the switching scenario."""

from types import SimpleNamespace

import pytest

import fodesign.report.sections.switching  # noqa: F401 - registers the section (see report)
from fodesign.cli import main
from fodesign.report.sections import SECTIONS
from fodesign.scenario import load_scenario
from fodesign.sweep.runner import jobs
from fodesign.sweep.spec import campaign_from_data
from fodesign.sweep.worker import run_case


@pytest.fixture(scope="module")
def quick_report(tmp_path_factory):
    out = tmp_path_factory.mktemp("rep") / "r"
    assert (
        main(["report", "switching", "--quick", "--no-fair-comparison", "--out", str(out), "-q"])
        == 0
    )
    return (out / "report.md").read_text(), (out / "report.html").read_text()


def test_switching_section_in_markdown(quick_report):
    md, _ = quick_report
    sec = md[md.index("## Switching topology") :]
    for mode in ("nominal", "leader_loss", "rerouted"):
        assert f"| {mode} |" in sec
    assert "−L6→F1" in sec  # the dropped leader link is shown
    assert "one Lyapunov P for every mode" in sec and "common P (5×5" in sec
    # the closed loop: the 1 s quick run visits every mode, in the periodic order
    rows = [ln for ln in sec.splitlines() if ln.startswith("| [")]
    assert [r.split("|")[2].strip() for r in rows] == ["nominal", "leader_loss", "rerouted",
                                                       "nominal"]  # fmt: skip
    # the sector LMI and the synthesised K are in every scenario's certificate audit
    cert = md[md.index("## Certificates and assumption audit") : md.index("## Switching topology")]
    assert "sector margin" in cert and "| F5 |" in cert


def test_switching_section_in_html(quick_report):
    _, html = quick_report
    assert 'id="switching"' in html and "Switching topology" in html
    assert "leader_loss" in html and "common P" in html


def test_section_absent_for_a_fixed_topology():
    fake = SimpleNamespace(subject=load_scenario("repaired"), companions=(), checks={})
    assert SECTIONS.get("switching")(fake) is None


def test_campaign_on_the_switching_base_runs_and_sees_the_dwell():
    camp = campaign_from_data({
        "name": "dwell", "description": "switching, dwell grid", "base": "switching",
        "t_end": 0.12, "step": 0.001, "method": "pece", "controller": "symbolic",
        "faults": True, "seed": 0, "cases": 1,
        "grid": {"topology.switching.dwell": [0.02, 0.05]},
    })  # fmt: skip
    rows = [run_case(j) for j in jobs(camp, list(range(camp.n_cases)))]
    assert [r["status"] for r in rows] == ["ok", "ok"]
    assert rows[0]["final_error"] != rows[1]["final_error"]  # the graph really switches
