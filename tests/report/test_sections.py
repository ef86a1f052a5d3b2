"""The report's document model: one registered section reaches both renderers; Assumption 1
failures and bad output paths; the companion relation comes from data; no pyplot at import."""

from __future__ import annotations

import contextlib
import io
import json
import subprocess
import sys
from dataclasses import dataclass
from importlib import resources
from pathlib import Path

import jsonschema
import pytest
import yaml

from fodesign.cli import main
from fodesign.document import Callout, Paragraph, Section, Span, Table
from fodesign.report.sections import SECTIONS
from fodesign.scenario import scenario_text
from fodesign.scenario.load import parse_yaml

ROOT = Path(__file__).resolve().parents[2]
MARK = "zq-marker-7f3e"  # text that no other part of a report contains


def _test_section(report) -> Section:
    rows = tuple(((name,), (str(len(c.followers)),)) for name, c in report.checks.items())
    return Section("extra", f"Extra section {MARK}", (
        Paragraph(("Written once, rendered twice: ", Span(MARK, "code"))),
        Callout((f"callout {MARK}",), "good"),
        Table((("scenario",), ("followers",)), rows),
    ))  # fmt: skip


@dataclass(frozen=True)
class Run:
    returncode: int
    stderr: str


@pytest.fixture(scope="module")
def broken_report(tmp_path_factory):
    """``report --quick`` on the paper's example with no edges (Assumption 1 fails), with one
    extra section registered by this fixture only (one registration, nothing else edited)."""
    tmp = tmp_path_factory.mktemp("a1")
    data = parse_yaml(scenario_text("paper")[0])
    data["topology"]["edges"] = []
    del data["report"]  # the paper's companion would double the runs; not what is tested here
    src = tmp / "no_edges.yaml"
    src.write_text(yaml.safe_dump(data))
    out = tmp / "out"
    err = io.StringIO()
    SECTIONS.register("extra", _test_section, display="Extra")
    try:
        with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
            code = main(
                ["report", str(src), "--quick", "--no-fair-comparison", "--out", str(out), "-q"]
            )
    finally:
        SECTIONS.unregister("extra")
    return Run(code, err.getvalue()), out


def test_assumption1_failure_completes_the_report_and_exits_1(broken_report):
    proc, out = broken_report
    assert proc.returncode == 1, proc.stderr[-2000:]
    assert "Traceback" not in proc.stderr
    err = [x for x in proc.stderr.splitlines() if x.startswith("fodesign:")]
    assert len(err) == 1 and "Assumption 1 fails: followers F1, F2, F3, F4, F5" in err[0]
    assert "not computable: P, Omega_M, xi" in err[0]
    m = json.loads((out / "metrics.json").read_text(encoding="utf-8"))
    schema = json.loads(resources.files("fodesign").joinpath("schemas/metrics.schema.json")
                        .read_text(encoding="utf-8"))  # fmt: skip
    jsonschema.validate(m, schema, cls=jsonschema.Draft202012Validator)
    claims = {c["id"]: c for c in m["claims"]}
    assert claims["P"]["verdict"] == "not checkable"
    assert "Assumption 1 fails" in claims["P"]["evidence"]
    assert m["companions"] == []  # a scenario file declares no companion: none is added
    html = (out / "report.html").read_text(encoding="utf-8")
    assert f"Assumption 1 fails on {m['scenario']['name']}: " in html  # the summary call-out


def test_a_section_registered_once_appears_in_html_and_markdown(broken_report):
    proc, out = broken_report
    html = (out / "report.html").read_text(encoding="utf-8")
    md = (out / "report.md").read_text(encoding="utf-8")
    assert f'<h2 id="extra">Extra section {MARK}</h2>' in html
    assert f"<code>{MARK}</code>" in html and f"callout {MARK}" in html
    assert '<a href="#extra">Extra</a>' in html  # and in the table of contents
    assert f"## Extra section {MARK}" in md and f"`{MARK}`" in md and f"> callout {MARK}" in md
    name = json.loads((out / "metrics.json").read_text())["scenario"]["name"]
    assert f"| {name} | 5 |" in md and f"<td>{name}</td><td>5</td>" in html
    assert "extra" not in SECTIONS  # the fixture's registration is gone


def _fail_if_called(*args, **kwargs):
    raise AssertionError("computed before --out was checked")


@pytest.mark.parametrize("where", ["proc", "file"])
def test_bad_out_exits_2_before_any_work(tmp_path, capsys, monkeypatch, where):
    import fodesign.report.build as build

    monkeypatch.setattr(build, "build_report", _fail_if_called)
    monkeypatch.setattr(build, "resolve_scenarios", _fail_if_called)
    existing = tmp_path / "a-file"
    existing.write_text("keep me")
    out = "/proc/fodesign-nope/out" if where == "proc" else str(existing)
    assert main(["report", "--quick", "--out", out]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("fodesign: error: --out: expected"), err
    assert existing.read_text() == "keep me" and sorted(tmp_path.iterdir()) == [existing]


def test_companions_come_from_the_scenarios_data(tmp_path):
    from fodesign.errors import ScenarioError
    from fodesign.report.relations import relations
    from fodesign.scenario import load_scenario
    from fodesign.scenario.load import scenario_from_data

    paper = load_scenario("paper")
    assert relations(paper).companions == ("repaired",)
    assert relations(load_scenario("repaired")).derived_from == "paper"
    # the relation is data: a user's copy keeps it, the same copy without the key has none
    copy = tmp_path / "paper.yaml"
    copy.write_text(scenario_text("paper")[0])
    assert relations(load_scenario(str(copy))).companions == ("repaired",)
    data = parse_yaml(scenario_text("paper")[0])
    del data["report"]
    assert relations(scenario_from_data(data)).companions == ()
    data["report"] = {"companions": ["a", "b"], "derived_from": "c"}
    assert relations(scenario_from_data(data)) == type(relations(paper))(("a", "b"), "c")
    for bad, field in (({"companion": ["a"]}, "report.companion"),
                       ({"companions": "a"}, "report.companions"),
                       ({"derived_from": 3}, "report.derived_from")):  # fmt: skip
        data["report"] = bad
        with pytest.raises(ScenarioError) as info:
            scenario_from_data(data)
        assert info.value.field == field


def test_claims_are_typed_specs_with_unique_ids():
    from fodesign.report.claims import CLAIM_IDS, ClaimSpec, claim_specs

    specs = claim_specs()
    assert all(isinstance(s, ClaimSpec) for s in specs) and len(set(CLAIM_IDS)) == len(specs)
    assert [s.id for s in specs if not s.per_scenario] == ["per_update_time", "runtime_linear"]


def test_figures_need_no_pyplot_and_no_backend_switch():
    # dict.__getitem__: the raw rcParam (reading rcParams['backend'] would resolve it via pyplot)
    code = ("import sys, matplotlib; raw = lambda: dict.__getitem__(matplotlib.rcParams, "
            "'backend'); before = raw();"
            "from fodesign.report import figures as fg; from matplotlib.figure import Figure;"
            "f = Figure(); f.subplots().plot([0, 1]); png, svg = fg.render_figure(f);"
            "assert png.startswith(b'\\x89PNG') and b'<svg' in svg[:2000];"
            "assert 'matplotlib.pyplot' not in sys.modules, 'pyplot imported';"
            "assert raw() == before")  # fmt: skip
    subprocess.run([sys.executable, "-c", code], check=True, cwd=ROOT, timeout=120)


def test_both_renderers_walk_every_block_and_escape_user_text():
    from fodesign.document import (
        BR,
        Bullets,
        Card,
        Cards,
        Code,
        Document,
        Figure,
        Math,
        Subsection,
        b,
        code,
    )
    from fodesign.document.html import render_html
    from fodesign.document.markdown import render_markdown

    evil = "<script>x|y</script>"
    blocks = (
        Paragraph((b("bold"), " ", code(evil), BR, Span("holds", "verdict"))),
        Table((("a|b",),), (((evil,),),), frozenset({0})),
        Callout((evil,), "bad"),
        Code("E = mc^2", "latex", "eq. (1)"),
        Bullets((("one",), ("two",))),
        Cards((Card("3", "holds", "holds"), Card("ok", "check", "ok"))),
        Subsection(("inner",), (Paragraph(("deep",)),), "closed"),
        Figure("stem", "A title", "A caption", b"\x89PNG fake", b"<svg/>"),
        Math(r"\frac{a}{b} + \mathcal{D}^{0.9} x", "(4)"),
        Table(
            (("claim",), ("v",)),
            (((b("c1"),), ("1",)), (("c2",), ("2",))),
            folded=((evil,), ("why 2",)),
        ),
    )
    doc = Document("T", (("head",),), (Section("s", "S", blocks, toc="S"),), ("foot",))
    html, md = render_html(doc), render_markdown(doc)
    assert "<script>" not in html and "&lt;script&gt;x|y&lt;/script&gt;" in html
    assert '<span class="pill holds">holds</span>' in html and "<details><summary>inner" in html
    assert 'src="data:image/png;base64,' in html and '<a href="#s">S</a>' in html
    assert "| a\\|b |" in md and "x\\|y" in md  # a pipe cannot break the Markdown table
    assert "**bold**" in md and "**holds**" in md and "```latex\nE = mc^2\n```" in md
    assert "![A title](figures/stem.png)" in md and "### inner" in md and "- two" in md
    # an equation: MathML in the page (no LaTeX source left), $$ LaTeX in the Markdown
    assert "<mfrac>" in html and "\\frac" not in html and "$$\n\\frac{a}{b}" in md
    # folded rows: one <tr> each, the fold escaped inside <details> of the first cell
    assert (
        '<tr><td><details><summary><b>c1</b></summary><div class="fold">'
        "&lt;script&gt;x|y&lt;/script&gt;</div></details></td><td>1</td></tr>"
    ) in html
    assert "- c2: why 2" in md
    with pytest.raises(ValueError):
        Table((("a",),), ((("1",),),), folded=(("x",), ("y",)))
    with pytest.raises(ValueError):
        Span("x", "blink")


def test_a_baseline_registered_once_reaches_the_report(tmp_path):
    """One ``CONTROLLERS.register`` call, nothing else edited: the report runs and shows it."""
    from fodesign.simulation import CONTROLLERS, baseline_controller
    from tests.simulate.conftest import proportional

    CONTROLLERS.register("prop", baseline_controller(proportional), display="P only (fixture)")
    try:
        with contextlib.redirect_stderr(io.StringIO()), contextlib.redirect_stdout(io.StringIO()):
            code = main(
                [
                    "report",
                    "repaired",
                    "--quick",
                    "--no-fair-comparison",
                    "--out",
                    str(tmp_path / "r"),
                    "-q",
                ]
            )
    finally:
        CONTROLLERS.unregister("prop")
    assert code == 0
    metrics = json.loads((tmp_path / "r" / "metrics.json").read_text())
    assert any(r["controller"] == "P only (fixture)" for r in metrics["runs"])
    for name in ("report.md", "report.html"):
        assert "P only (fixture)" in (tmp_path / "r" / name).read_text(encoding="utf-8")
