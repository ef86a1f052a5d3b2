"""The report as a newcomer reads it (issue 24): one line per claim with its evidence folded,
equations rendered as MathML (no raw LaTeX in the page's text), figures that show what their
captions promise."""

from __future__ import annotations

import re
from types import SimpleNamespace

import numpy as np
from bs4 import BeautifulSoup

from fodesign.report.claims import CLAIM_IDS

#: A LaTeX command as it would appear in unrendered source (``\frac``, ``\mathcal`` ...).
LATEX_COMMAND = re.compile(r"\\[A-Za-z]{2,}")


def _soup(quick_report) -> BeautifulSoup:
    assert quick_report.returncode == 0, quick_report.stderr[-2000:]
    return BeautifulSoup(quick_report.html, "html.parser")


def test_claims_table_has_one_line_per_claim_with_evidence_folded(quick_report):
    soup = _soup(quick_report)
    table = soup.find("table", class_="claims")
    head = [th.get_text() for th in table.thead.find_all("th")]
    assert head[:4] == ["claim", "paper", "measured (paper)", "verdict"]
    assert "evidence" not in head  # the evidence is folded, not a column
    rows = table.tbody.find_all("tr", recursive=False)
    assert len(rows) == len(CLAIM_IDS)
    claims = {c["id"]: c for c in quick_report.metrics["claims"]}
    for tr in rows:
        cells = tr.find_all("td", recursive=False)
        assert len(cells) == len(head)
        details = cells[0].find_all("details")
        assert len(details) == 1 and details[0].get("open") is None  # folded until opened
        cid = details[0].summary.find("span", class_="cid").get_text()
        claim = claims[cid]
        fold = details[0].find("div", class_="fold").get_text()
        assert claim["evidence"] in fold and f"rule: {claim['rule']}" in fold
        # the line itself: no evidence and no line break outside the folded text
        for td in cells:
            for d in td.find_all("div", class_="fold"):
                d.decompose()
            assert td.find("br") is None
            assert claim["evidence"] not in td.get_text() or len(claim["evidence"]) < 12
        assert cells[3].get_text() == claim["verdict"]


def test_equations_are_mathml_and_no_latex_source_is_left_in_the_text(quick_report):
    soup = _soup(quick_report)
    section = soup.find("h2", id="equations")
    assert section is not None
    maths = soup.find_all("math")
    labelled = soup.select("div.eq > div.math > math")
    assert len(maths) == len(labelled) > 10  # every equation of both scenarios, with its label
    assert all(m.get("display") == "block" for m in maths)
    for tag in soup(["style"]):
        tag.decompose()
    text = soup.get_text(" ")
    assert not LATEX_COMMAND.findall(text), sorted(set(LATEX_COMMAND.findall(text)))[:10]
    # the Markdown keeps the LaTeX (for a reader's own renderer), as display-math blocks
    md = (quick_report.out / "report.md").read_text(encoding="utf-8")
    assert md.count("$$\n") >= 2 * len(maths) and "\\frac" in md


def _traj(t_end: float, *, faults=((20.0, 40.0),), blowup: float | None = None, leaders=2):
    """A stand-in trajectory: 2 followers, ``leaders`` leaders, 3 states, one fault window."""
    t = np.linspace(0.0, t_end, 50)
    windows = tuple(SimpleNamespace(start=a, end=b) for a, b in faults)
    follower = SimpleNamespace(faults=windows)
    return SimpleNamespace(
        t=t,
        layout=SimpleNamespace(n_state=3, n_followers=2, n_leaders=leaders,
                               follower_names=("F1", "F2"),
                               leader_names=tuple(f"L{6 + k}" for k in range(leaders))),
        followers=np.zeros((t.size, 2, 3)),
        leaders=np.arange(leaders)[None, :, None] + np.zeros((t.size, leaders, 3)),
        scenario=SimpleNamespace(name="x", followers=(follower, follower)),
        faults=True,
        controller="proposed",
        blowup=None if blowup is None else SimpleNamespace(t=blowup, name="F1.s1"),
    )  # fmt: skip


def test_leaders_are_drawn_in_distinct_styles():
    from matplotlib.figure import Figure

    from fodesign.report.figures.runs import _draw_follower_states

    ax = Figure().subplots()
    _draw_follower_states(ax, _traj(1.0, leaders=3), 0)
    styles = {ln.get_label(): ln.get_linestyle() for ln in ax.get_lines()
              if ln.get_label().startswith("L")}  # fmt: skip
    assert set(styles) == {"L6", "L7", "L8"} and len(set(styles.values())) == 3, styles


def test_states_caption_promises_only_what_the_record_shows():
    from matplotlib.figure import Figure

    from fodesign.report.figures.catalog import states_caption
    from fodesign.report.figures.runs import _decorate

    # the paper's quick record: blow-up at 0.326 s, long before the fault on [20, 40] s
    short = _traj(0.326, blowup=0.326)
    cap = states_caption(short, "Figs. 8-10")
    assert "grey" not in cap and "starts after this record ends (t = 0.326 s)" in cap
    assert "blow-up at t = 0.326 s (red dotted line)" in cap
    ax = Figure().subplots()
    _decorate(ax, short)
    assert not [p for p in ax.patches]  # no fault span drawn
    assert ax.get_xlim()[1] > 0.326  # the red line is inside the frame, not on it
    # a record that reaches the fault: the grey window is drawn and named
    long = _traj(50.0)
    cap = states_caption(long, "Figs. 8-10")
    assert "grey: fault window [20, 40] s" in cap and "red" not in cap
    ax = Figure().subplots()
    _decorate(ax, long)
    assert len(ax.patches) == 1
    # a fault-free run promises no window
    free = _traj(50.0)
    free.faults = False
    assert "fault" not in states_caption(free, "Figs. 5-7").split(".")[0]
