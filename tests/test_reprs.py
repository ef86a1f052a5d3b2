"""Short reprs for what a notebook cell shows (issue 24): under 500 characters, naming it."""

from __future__ import annotations

import fodesign
from fodesign.check import run_check
from fodesign.scenario.load import load_scenario
from fodesign.sweep import load_campaign


def test_reprs_are_short_and_say_what_it_is():
    sc = load_scenario("repaired")
    tr = fodesign.simulate(sc, t_end=0.01)
    reprs = {
        "Scenario('repaired'": repr(sc),
        "Trajectory('symbolic'": repr(tr),
        "Campaign('robustness'": repr(load_campaign("robustness")),
        "CheckResult('repaired'": repr(run_check(sc)),
    }
    for head, text in reprs.items():
        assert text.startswith(head) and len(text) < 500, text
    assert "5 followers" in reprs["Scenario('repaired'"]
    assert "completed" in reprs["Trajectory('symbolic'"]


def test_html_reprs_are_small_tables_of_facts():
    """``_repr_html_`` (what Jupyter shows): one escaped table naming the object and its facts."""
    from dataclasses import replace

    from bs4 import BeautifulSoup

    sc = load_scenario("repaired")
    tr = fodesign.simulate(sc, t_end=0.01, faults=False)
    chk = run_check(sc)
    camp = load_campaign("robustness")
    for obj, title, facts in (
        (sc, "Scenario repaired", {"agents": "5 followers, 2 leaders, 3 states each",
                                   "fuzzy rules": str(sc.fuzzy.n_rules)}),
        (tr, "Trajectory", {"controller": "symbolic", "faults": "off", "outcome": "completed",
                            "rows x states": f"{len(tr.t)} x {tr.y.shape[1]}"}),
        (chk, "CheckResult repaired", {"verdict": "conditions hold" if chk.verdict.ok
                                       else f"{len(chk.verdict.failures)} failing"}),
        (camp, "Campaign robustness", {"cases": f"{camp.n_cases} = {camp.cases} draws x "
                                                f"{camp.n_cells} grid cells"}),
    ):  # fmt: skip
        text = obj._repr_html_()
        soup = BeautifulSoup(text, "html.parser")
        assert len(soup.find_all("table")) == 1 and len(text) < 3000, len(text)
        assert soup.caption.get_text() == title
        rows = {tr_.th.get_text(): tr_.td.get_text() for tr_ in soup.find_all("tr")}
        for k, v in facts.items():
            assert rows[k] == v, (title, k, rows.get(k))
    # user text is escaped, never markup
    evil = replace(sc, description="<script>alert(1)</script>")
    assert "<script>" not in evil._repr_html_() and "&lt;script&gt;" in evil._repr_html_()
