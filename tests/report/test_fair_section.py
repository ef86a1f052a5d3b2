"""The "Fair comparison" section and the Table 3 claims judged from a fair comparison (issue 13),
on synthetic ``fair_comparison`` records built with the real statistics of fodesign.compare
(read as the report receives them: :meth:`FairComparison.from_json`)."""

from __future__ import annotations

import json
import time
from importlib import resources
from types import SimpleNamespace

import jsonschema
import numpy as np
import pytest

from fodesign.compare.judge import families, family_of
from fodesign.compare.result import FairComparison
from fodesign.compare.stats import HOLM, paired_test, summary
from fodesign.document import Document
from fodesign.document.html import render_html
from fodesign.document.markdown import render_markdown
from fodesign.report import build
from fodesign.report.claims import Claim, ClaimInputs, ScenarioOutcome, claim_specs
from fodesign.report.figures.fair import fair_figures, plot_fair_samples
from fodesign.report.jsonify import clean
from fodesign.report.sections import SECTIONS
from fodesign.scenario import load_scenario
from fodesign.tune import StoppingRule, TuneProvenance, TuneResult

METRICS = ["rmse_after_transient", "overshoot_percent", "settling_time", "itae"]
SCENARIOS = ["repaired", "moving"]
EVAL = list(range(100, 112))
TUNE = [1, 2, 3, 4]


def _draws(rng, centre: float, n: int) -> list:
    return (centre * (1.0 + 0.2 * rng.standard_normal(n)).clip(0.3)).tolist()


def _fair(*, pid_wins_overshoot: bool) -> dict:
    """A fair_comparison dict in the contract's shape. The proposed method is ~3x lower on every
    metric than both baselines, except (``pid_wins_overshoot``) PID's overshoot, 3x lower than
    proposed.
    The tuned type-1 FLC blows up on 7 of 12 seeds (None = blow-up)."""
    rng = np.random.default_rng(5)
    n = len(EVAL)
    samples, table, tests, ablations = {}, [], [], []
    for sc in SCENARIOS:
        base = {m: _draws(rng, 0.1 * (k + 1), n) for k, m in enumerate(METRICS)}
        s = {"symbolic": base,
             "pid": {m: [3 * v for v in vals] for m, vals in base.items()},
             "type1": {m: [None if k < 7 else 3 * v for k, v in enumerate(vals)]
                       for m, vals in base.items()},
             "full": base,
             "no_fuzzy": {m: [1.02 * v for v in vals] for m, vals in base.items()}}  # fmt: skip
        if pid_wins_overshoot:
            s["pid"]["overshoot_percent"] = [v / 3 for v in base["overshoot_percent"]]
        samples[sc] = s
        for ctrl in ("symbolic", "pid", "type1"):
            for m in METRICS:
                row = summary(s[ctrl][m], blowup=None).as_dict()
                table.append({"scenario": sc, "controller": ctrl, "display": ctrl, "metric": m,
                              **row})  # fmt: skip
        for against in ("pid", "type1"):
            for m in METRICS:
                t = paired_test(s["symbolic"][m], s[against][m], blowup_a=None,
                                blowup_b=None).as_dict()  # fmt: skip
                tests.append({"scenario": sc, "metric": m, "controller": "symbolic",
                              "against": against, **t})  # fmt: skip
        abl_tests = [{"scenario": sc, "metric": m, "controller": "full", "against": "no_fuzzy",
                      **paired_test(s["full"][m], s["no_fuzzy"][m], blowup_a=None,
                                    blowup_b=None).as_dict()} for m in METRICS]  # fmt: skip
        for t in abl_tests:
            t["family"] = family_of(t)
        families(abl_tests, 0.05)
        ablations.append({"scenario": sc, "variant": "no_fuzzy",
                          "description": "gamma5 = gamma6 = 0 (fuzzy term off)",
                          "metrics": {m: summary(s["no_fuzzy"][m], blowup=None).as_dict()
                                      for m in METRICS}, "tests": abl_tests})  # fmt: skip
    for t in tests:
        t["family"] = family_of(t)
    families(tests, 0.05)
    rule = StoppingRule(8, 40)
    tuned = {sc: {c: TuneResult(
        scenario=sc, controller=c, objective="ITAE + 0.01 effort",
        gains={"baselines.pid.kp": 1.7, "baselines.pid.ki": (0.1, 0.2, 0.3)},
        objective_initial=9.5, objective_final=1.25, budget=40, rule=rule,
        tuning_seeds=tuple(TUNE), converged=True, candidates=10, simulations=40,
        stop_reason="converged", blowups_on_tuning_seeds=(),
        best_so_far=(9.5, 3.0, 2.0, 1.3, 1.26, 1.25, 1.25, 1.25, 1.25, 1.25),
        provenance=TuneProvenance(command=f"zq-made-by-{c}", budget=rule.as_dict(),
                                  tuning_seeds=tuple(TUNE), optimiser="nm", optimiser_seed=0,
                                  versions={"fodesign": "0"}, formulation_sha256="ab" * 32),
    ).as_dict() | {"source": "tuned", "file": f"tuned/{sc}_{c}.json"}
                  for c in ("symbolic", "pid", "type1")}
             for sc in SCENARIOS}  # fmt: skip
    return {
        "scenarios": SCENARIOS, "horizon": 10.0, "step": 0.001, "budget": 40,
        "rule": rule.as_dict(), "quick": True,
        "objective": "mean over tuning seeds of ITAE(max_i dist(s_i, Co)) + 0.01 effort",
        "optimiser": "Nelder-Mead with 3 restarts", "tuning_seeds": TUNE,
        "evaluation_seeds": EVAL, "source": "tuned", "metrics": METRICS, "alpha": 0.05,
        "multiplicity": HOLM, "tuned": tuned, "table": table,
        "tests": tests, "ablations": ablations,
        "it2_verdict": {sc: {"verdict": "no measurable help", "detail": "zq-it2-detail"}
                        for sc in SCENARIOS},
        "leader_speed": {sc: {"window": [5.0, 10.0], "speed_min": 0.8, "speed_mean": 1.9,
                              "speed_max": 2.5, "displacement": 4.2} for sc in SCENARIOS},
        "samples": samples,
        "blowups": {sc: {"type1": 7 / 12} for sc in SCENARIOS}, "stability": None,
        "wall_time_s": 12.5,
    }  # fmt: skip


@pytest.fixture(scope="module")
def repaired():
    return load_scenario("repaired")


def _typed(fair: dict | None) -> FairComparison | None:
    """The synthetic record as the report receives it (the tests edit the record first)."""
    return None if fair is None else FairComparison.from_json(fair)


def _inputs(sc, fair) -> ClaimInputs:
    return ClaimInputs(subject=sc, companions=(), checks={}, runs={}, chaos={}, per_update=None,
                       scaling=None, fair_comparison=_typed(fair))  # fmt: skip


def _spec(cid: str):
    return next(s for s in claim_specs() if s.id == cid)


def test_outperforms_holds_only_where_every_test_says_outperforms(repaired):
    fair = _fair(pid_wins_overshoot=False)
    assert all(t["verdict"] == "outperforms" for t in fair["tests"])  # the construction
    o = _spec("outperforms_baselines").evaluate(repaired, _inputs(repaired, fair))
    assert o.verdict == "holds", o.evidence
    assert o.measured == "3/3 vs tuned PID; 3/3 vs tuned type-1 fuzzy"
    assert "12 evaluation seeds disjoint from 4 tuning seeds" in o.evidence
    p = next(t["p_value"] for t in fair["tests"] if t["scenario"] == "repaired"
             and t["against"] == "pid" and t["metric"] == "overshoot_percent")  # fmt: skip
    assert f"p = {p:.3g}" in o.evidence
    # ITAE is in the section's tables but not a Table 3 column: losing it refutes nothing
    for t in fair["tests"]:
        if t["metric"] == "itae":
            t["verdict"] = "worse"
    assert _spec("outperforms_baselines").evaluate(repaired, _inputs(repaired, fair)).verdict == (
        "holds"
    )


def test_outperforms_is_refuted_where_a_tuned_baseline_is_better(repaired):
    fair = _fair(pid_wins_overshoot=True)
    itae = next(t for t in fair["tests"] if t["scenario"] == "repaired"
                and t["against"] == "pid" and t["metric"] == "overshoot_percent")  # fmt: skip
    assert itae["verdict"] == "worse"
    o = _spec("outperforms_baselines").evaluate(repaired, _inputs(repaired, fair))
    assert o.verdict == "refuted" and o.measured.startswith("2/3 vs tuned PID")
    assert "overshoot_percent worse" in o.evidence and f"p = {itae['p_value']:.3g}" in o.evidence
    # a tie (no significant difference) is not a win either, nor a contradiction
    tie = _fair(pid_wins_overshoot=False)
    for t in tie["tests"]:
        if t["against"] == "type1" and t["metric"] == "settling_time":
            t["verdict"], t["p_value"] = "no significant difference", 0.3
    o = _spec("outperforms_baselines").evaluate(repaired, _inputs(repaired, tie))
    assert o.verdict == "not reproduced" and "no significant difference" in o.evidence
    # a test without enough pairs (the orchestrator's "undefined") decides nothing
    for t in tie["tests"]:
        if t["against"] == "type1" and t["metric"] == "settling_time":
            t["verdict"], t["p_value"] = "undefined", None
    o = _spec("outperforms_baselines").evaluate(repaired, _inputs(repaired, tie))
    assert o.verdict == "not checkable" and "undefined" in o.evidence


def test_without_a_fair_comparison_the_single_run_rule_stays(repaired):
    spec = _spec("outperforms_baselines")
    old = spec.evaluate(repaired, _inputs(repaired, None))
    assert (old.verdict, old.evidence) == ("not checkable", "not simulated")
    other = dict(_fair(pid_wins_overshoot=False), scenarios=["moving"])  # does not cover repaired
    assert spec.evaluate(repaired, _inputs(repaired, other)) == old
    assert _spec("pid_rmse").evaluate(repaired, _inputs(repaired, None)).evidence == (
        "not simulated")  # fmt: skip


def test_table3_baseline_rows_read_the_tuned_held_out_medians(repaired):
    fair = _fair(pid_wins_overshoot=False)
    inp = _inputs(repaired, fair)
    pid = _spec("pid_rmse").evaluate(repaired, inp)
    want = float(np.median(fair["samples"]["repaired"]["pid"]["rmse_after_transient"]))
    assert pid.measured == pytest.approx(want)
    assert want > 0.082 * 1.1 and pid.verdict == "not reproduced"  # ~0.3 by construction
    assert "stand-in for rmse" in pid.evidence
    settle = _spec("pid_settling").evaluate(repaired, inp)
    want = float(np.median(fair["samples"]["repaired"]["pid"]["settling_time"]))
    assert settle.measured == pytest.approx(want) and settle.verdict == "holds"
    # type-1 blows up on 7 of 12 seeds: its median over all seeds is a blow-up
    t1 = _spec("type1_settling").evaluate(repaired, inp)
    assert (t1.measured, t1.verdict) == ("inf", "not reproduced") and "58%" in t1.evidence
    # the same numbers after a round trip through metrics.json (inf as strings)
    again = _spec("type1_settling").evaluate(repaired, _inputs(repaired, json.loads(
        json.dumps(clean(fair)))))  # fmt: skip
    assert again == t1


def test_box_plot_marks_every_blow_up():
    fair = _fair(pid_wins_overshoot=False)
    samples = fair["samples"]["repaired"]
    samples["pid"]["itae"][0] = float("inf")  # never met the band: marked too
    fig = plot_fair_samples(samples, METRICS, title="t")
    axes = [ax for ax in fig.axes if ax.get_visible()]
    assert [ax.get_title() for ax in axes] == METRICS
    for ax, m in zip(axes, METRICS, strict=True):
        crosses = [ln for ln in ax.get_lines() if ln.get_marker() == "x"]
        assert len(crosses) == 1 and crosses[0].get_color() == "red"  # type-1's blow-ups
        assert "7" in [t.get_text() for t in ax.texts]
        tri = [ln for ln in ax.get_lines() if ln.get_marker() == "^"]
        assert len(tri) == (m == "itae")


def _document(report) -> Document:
    sec = SECTIONS.get("fair")(report)
    return Document(title="t", header=(), sections=(sec,))


def test_section_renders_in_html_and_markdown_and_writes_its_figures(
    repaired, tmp_path, monkeypatch
):
    fair = _fair(pid_wins_overshoot=True)
    figs = tuple(fair_figures(_typed(fair)))
    assert [s for s, _ in figs] == ["fair:repaired"] * 2 + ["fair:moving"] * 2
    spec = _spec("outperforms_baselines")
    inp = _inputs(repaired, fair)
    claim = Claim(spec, "repaired", spec.evaluate(repaired, inp),
                  (ScenarioOutcome("moving", spec.evaluate(repaired, inp)),))  # fmt: skip
    report = SimpleNamespace(fair_comparison=_typed(fair), figures=figs, claims=(claim,),
                             metrics={"fair_comparison": clean(fair)})  # fmt: skip
    doc = _document(report)
    md, html = render_markdown(doc), render_html(doc)
    for page in (md, html):
        assert "Fair comparison" in page and "Nelder-Mead with 3 restarts" in page
        assert "tuned/repaired_pid.json" in page and "9.5 → 1.25" in page
        assert "zq-it2-detail" in page and "no_fuzzy" in page and "58%" in page
        assert "outperforms" in page and "worse" in page and "refuted" in page
        assert "tuning and evaluation seeds are disjoint" in page
        assert "speed min 0.8" in page
        assert "full: " in page  # the ablation verdict names its arm
        assert "coverage 94%" in page  # type-1: 5 runs left, [min, max] covers 1 - 2/32
    assert "figures/repaired_fair_samples.png" in md and "figures/moving_fair_samples.png" in md
    assert html.count("data:image/png;base64,") == 4  # tuning curves + samples, per scenario
    monkeypatch.setattr("fodesign.report.sections.build_document", _document)
    written = build.write_report(report, tmp_path / "out")
    png = tmp_path / "out" / "figures" / "repaired_fair_samples.png"
    assert png in written and png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    m = json.loads((tmp_path / "out" / "metrics.json").read_text(encoding="utf-8"))
    assert m["fair_comparison"]["evaluation_seeds"] == EVAL


def test_seed_overlap_is_shown_and_no_fair_comparison_omits_the_section():
    fair = _fair(pid_wins_overshoot=False)
    fair["tuning_seeds"] = [1, 100]
    doc = _document(SimpleNamespace(fair_comparison=_typed(fair), figures=(), claims=()))
    assert "Tuning and evaluation seeds overlap" in render_markdown(doc)
    assert SECTIONS.get("fair")(SimpleNamespace(fair_comparison=None)) is None


def test_report_field_defaults_to_none():
    fields = build.Report.__dataclass_fields__
    assert fields["fair_comparison"].default is None
    assert ClaimInputs.__dataclass_fields__["fair_comparison"].default is None


def test_build_report_carries_the_fair_comparison_end_to_end(tmp_path):
    """``build_report(..., fair_comparison=...)``: metrics.json (schema-valid), the claims on the
    covered scenario, the section and its figures in both pages."""
    fair = _fair(pid_wins_overshoot=False)
    rep = build.build_report("repaired", quick=True, progress=False,
                             fair_comparison=_typed(fair))  # fmt: skip
    build.write_report(rep, tmp_path / "r")
    m = json.loads((tmp_path / "r" / "metrics.json").read_text(encoding="utf-8"))
    schema = json.loads(resources.files("fodesign").joinpath("schemas/metrics.schema.json")
                        .read_text(encoding="utf-8"))  # fmt: skip
    jsonschema.validate(m, schema, cls=jsonschema.Draft202012Validator)
    assert m["fair_comparison"]["tuning_seeds"] == TUNE
    claims = {c["id"]: c for c in m["claims"]}
    assert claims["outperforms_baselines"]["verdict"] == "holds"
    assert claims["type1_rmse"]["measured"] == "inf"
    assert {f["section"] for f in m["figures"]} >= {"fair:repaired", "fair:moving"}
    assert (tmp_path / "r" / "figures" / "moving_fair_samples.svg").exists()
    md = (tmp_path / "r" / "report.md").read_text(encoding="utf-8")
    assert "## Fair comparison" in md and "figures/repaired_fair_samples.png" in md


def test_tuning_curves_share_one_axis_and_mark_the_stopping_points():
    from fodesign.report.figures.fair import plot_tuning_curves

    fair = _fair(pid_wins_overshoot=False)
    per = fair["tuned"]["repaired"]
    per["pid"] = dict(per["pid"], converged=False, stop_reason="max_budget",
                      best_so_far=[9.0, 8.0, 7.0, 6.0, 5.0])  # fmt: skip
    fig = plot_tuning_curves(_typed(fair).tuned["repaired"])
    (ax,) = fig.axes
    lines = [ln for ln in ax.get_lines() if ln.get_linestyle() == "-"]
    assert len(lines) == 3 and ax.get_xlabel().startswith("simulations")
    stops = [ln for ln in ax.get_lines() if ln.get_marker() in ("o", "x")]
    assert sorted(ln.get_marker() for ln in stops) == ["o", "o", "x"]
    cross = next(ln for ln in stops if ln.get_marker() == "x")
    assert list(cross.get_xdata()) == [4 * 5] and list(cross.get_ydata()) == [5.0]  # 4 seeds


def test_a_controller_whose_tuning_did_not_converge_makes_its_claims_not_checkable(tmp_path):
    """Parsed from the written report: metrics.json's claims and report.md's rows."""
    fair = _fair(pid_wins_overshoot=False)
    fair["tuned"]["repaired"]["pid"].update(converged=False, stop_reason="max_budget")
    # the command started 1000 s ago (a fair comparison ran first): the whole command is timed
    rep = build.build_report("repaired", quick=True, progress=False, fair_comparison=_typed(fair),
                             command_started=time.perf_counter() - 1000.0)  # fmt: skip
    build.write_report(rep, tmp_path / "r")
    m = json.loads((tmp_path / "r" / "metrics.json").read_text(encoding="utf-8"))
    claims = {c["id"]: c for c in m["claims"]}
    for cid in ("outperforms_baselines", "pid_rmse", "pid_settling"):
        assert claims[cid]["verdict"] == "not checkable", (cid, claims[cid])
        assert claims[cid]["measured"] == "tuning not converged"
        assert "stopped by max_budget" in claims[cid]["evidence"]
    # a claim that depends only on a converged controller is still judged
    assert claims["type1_rmse"]["measured"] == "inf"
    md = (tmp_path / "r" / "report.md").read_text(encoding="utf-8")
    row = next(ln for ln in md.splitlines() if "outperforms_baselines" in ln and "|" in ln)
    assert "not checkable" in row and "tuning not converged" in row
    assert "not converged (max_budget)" in md
    assert "tuned gains from `tuned/repaired_pid.json`, made by `zq-made-by-pid`" in md
    assert "figures/repaired_tuning_curves.png" in md
    assert m["reproducibility"]["wall_time"] >= 1000.0


def test_outperforms_reads_the_holm_adjusted_p_values(repaired):
    fair = _fair(pid_wins_overshoot=False)
    fam = [t for t in fair["tests"] if t["family"] == "outperforms_baselines:repaired"]
    assert len(fam) == 6  # three Table 3 metrics of the fixture x two baselines
    # two raw p just under alpha are no win once adjusted: the larger two of six get 2 p
    for t in fam[:2]:
        t["p_value"], t["effect"] = 0.04, 0.5
    families(fam, 0.05)
    assert [t["p_holm"] for t in fam[:2]] == pytest.approx([0.08, 0.08])
    assert {t["verdict"] for t in fam[:2]} == {"no significant difference"}
    assert {t["verdict_raw"] for t in fam[:2]} == {"outperforms"}
    o = _spec("outperforms_baselines").evaluate(repaired, _inputs(repaired, fair))
    assert o.verdict == "not reproduced" and "p_holm = " in o.evidence
