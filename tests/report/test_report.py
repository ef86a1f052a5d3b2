"""``fodesign report``: a quick report end to end, its schema, HTML, claims and bad input."""

from __future__ import annotations

import base64
import json
import math
from html.parser import HTMLParser
from importlib import resources

import jsonschema
import pytest

from fodesign.cli import main
from fodesign.report.changes import change_table, parse_changes, value_at
from fodesign.report.claims import CLAIM_IDS, TOLERANCE, VERDICTS
from fodesign.report.timing import linear_fit
from fodesign.scenario.load import scenario_text

#: Claims read at every band of fodesign.metrics.BANDS or on two windows: (run key, metric).
BAND_CLAIMS = {
    "settling_fault_free": ("repaired/proposed/no-faults", "settling_band_sensitivity"),
    "settling_faulty": ("repaired/proposed/faults", "settling_band_sensitivity"),
    # RMSE: whole record and after the transient must agree
    "rmse_fault_free": ("repaired/proposed/no-faults", "rmse"),
    "rmse_faulty": ("repaired/proposed/faults", "rmse"),
}
PERFORMANCE = {
    "rmse_fault_free", "settling_fault_free", "overshoot_fault_free", "rmse_faulty",
    "settling_faulty", "overshoot_faulty", "rejection_time", "observer_convergence",
    *(f"{c}_{m}" for c in ("pid", "type1") for m in ("rmse", "settling", "overshoot", "rejection")),
}  # fmt: skip


def _claims(built) -> dict[str, dict]:
    return {c["id"]: c for c in built.metrics["claims"]}


def _on(claim: dict, scenario: str) -> dict:
    """A claim's outcome on a companion scenario (metrics.json ``companions``)."""
    return next(c for c in claim["companions"] if c["scenario"] == scenario)


class _Page(HTMLParser):
    """Images, links and the claim ids of the claims table."""

    def __init__(self) -> None:
        super().__init__()
        self.imgs: list[str] = []
        self.urls: list[str] = []
        self.claim_ids: list[str] = []
        self.figures = 0
        self._cid = False

    def handle_starttag(self, tag, attrs):
        a = dict(attrs)
        if tag == "img":
            self.imgs.append(a.get("src") or "")
        if tag == "figure":
            self.figures += 1
        for key in ("src", "href"):
            if a.get(key) is not None:
                self.urls.append(a[key])
        self._cid = tag == "span" and a.get("class") == "cid"

    def handle_data(self, data):
        if self._cid:
            self.claim_ids.append(data.strip())
            self._cid = False


def test_cli_builds_quick_report_with_progress(quick_report):
    assert quick_report.returncode == 0, quick_report.stderr[-2000:]
    for name in ("report.html", "report.md", "metrics.json"):
        assert (quick_report.out / name).stat().st_size > 0
    # 12 runs and the proposed one under the bias fault on each scenario
    assert "[report" in quick_report.stderr and "simulate 14/14" in quick_report.stderr
    assert "30 claims" in quick_report.stdout or "claims (" in quick_report.stdout


def test_metrics_json_matches_the_shipped_schema(quick_report):
    schema = json.loads(resources.files("fodesign").joinpath("schemas/metrics.schema.json")
                        .read_text(encoding="utf-8"))  # fmt: skip
    jsonschema.Draft202012Validator.check_schema(schema)
    jsonschema.validate(quick_report.metrics, schema, cls=jsonschema.Draft202012Validator)
    m = quick_report.metrics
    assert [c["id"] for c in m["claims"]] == list(CLAIM_IDS)
    rep = m["reproducibility"]
    assert rep["scenario_hash"] == m["scenario"]["hash"] and rep["machine"]["cpu_count"] >= 1
    # paper's data names repaired as its companion (the paper blows up): repaired runs too
    assert [c["name"] for c in m["companions"]] == ["repaired"]
    assert {(r["scenario"], r["controller"], r["faults"]) for r in m["runs"]} == {
        (s, c, f) for s in ("paper", "repaired") for c in ("proposed", "PID", "type-1 fuzzy")
        for f in (True, False)}  # fmt: skip


def test_html_is_self_contained_with_figures_and_a_row_per_claim(quick_report):
    page = _Page()
    page.feed(quick_report.html)
    assert page.imgs and len(page.imgs) == page.figures == len(quick_report.metrics["figures"])
    for src in page.imgs:
        head, _, data = src.partition(",")
        assert head == "data:image/png;base64" and data
        assert base64.b64decode(data).startswith(b"\x89PNG\r\n\x1a\n")
    assert all(u.startswith(("data:", "#")) for u in page.urls), [
        u[:60] for u in page.urls if not u.startswith(("data:", "#"))
    ]
    assert sorted(page.claim_ids) == sorted(CLAIM_IDS)
    md = (quick_report.out / "report.md").read_text(encoding="utf-8")
    assert all(f"`{cid}`" in md for cid in CLAIM_IDS)
    for f in quick_report.metrics["figures"]:
        png = quick_report.out / "figures" / f"{f['stem']}.png"
        svg = quick_report.out / "figures" / f"{f['stem']}.svg"
        assert png.read_bytes().startswith(b"\x89PNG") and b"<svg" in svg.read_bytes()[:2000]
        assert f"figures/{f['stem']}.png" in md


def test_certified_claims_have_the_verdicts_their_numbers_imply(quick_report):
    c = _claims(quick_report)
    assert all(x["verdict"] in VERDICTS and x["evidence"] for x in c.values())
    # P: the printed 4 decimals are the rounding of the exact solution
    assert c["P"]["verdict"] == "holds" and c["P"]["measured"] <= 5e-5
    # rho2: g_12 = exp(-s1) has |d/ds1| = e^65 at s1 = -65, inside the box: no constant is 148.7
    assert c["rho2"]["measured"] >= math.exp(65) * (1 - 1e-9) > 148.7
    assert c["rho2"]["verdict"] == "refuted"
    # rho1: g_11 has d(s3^2)/ds3 = -130 at s3 = -65
    assert c["rho1"]["measured"] >= 130 - 1e-9 and c["rho1"]["verdict"] == "refuted"
    # tau_1 = 0.3 cos t < 0 at t = pi; the repaired |0.3 cos t| never is
    assert c["window_positive"]["measured"] <= -0.3 + 1e-9
    assert c["window_positive"]["verdict"] == "refuted"
    assert _on(c["window_positive"], "repaired")["verdict"] == "holds"
    # d_1' = 0.5 sin 2t reaches -0.5: the stated lower bound 0 < d' fails; sup d' = 0.5 < 1
    assert c["delay_rate_lower"]["measured"] <= -0.5 + 1e-6
    assert c["delay_rate_lower"]["verdict"] == "refuted"
    assert c["delay_rate_upper"]["verdict"] == "holds" and c["delay_rate_upper"]["measured"] < 1


def test_simulation_claims_are_consistent_with_the_runs(quick_report):
    m = quick_report.metrics
    c = _claims(quick_report)
    paper_run = next(r for r in m["runs"] if r["key"] == "paper/proposed/faults")
    assert not paper_run["completed"] and paper_run["blowup"]["name"] == "F4.s1"
    assert paper_run["blowup"]["t"] < 0.4
    for cid in PERFORMANCE:
        claim = c[cid]
        assert claim["verdict"] == "not reproduced"  # the faithful scenario blows up
        assert str(claim["measured"]).startswith("blow-up at t =")
        rep = _on(claim, "repaired")
        if cid in BAND_CLAIMS:  # judged at every band: all agree, or not checkable
            run = next(r for r in m["runs"] if r["key"] == BAND_CLAIMS[cid][0])
            got = run["metrics"][BAND_CLAIMS[cid][1]]
            raw = list(got.values() if isinstance(got, dict)
                       else (got, run["metrics"]["rmse_after_transient"]))  # fmt: skip
            vals = [float(v) for v in raw if v is not None]  # "inf"; None: an undefined window
            ok = [math.isfinite(v) and v <= claim["paper"] * (1 + TOLERANCE) + 1e-12
                  for v in vals]  # fmt: skip
            want = "holds" if all(ok) else ("not reproduced" if not any(ok) else "not checkable")
            if None in raw:  # one window only (the quick horizon ends by the transient)
                want = "not checkable"
            assert rep["verdict"] == want, cid
        elif isinstance(rep["measured"], int | float):
            want = (
                "holds"
                if rep["measured"] <= claim["paper"] * (1 + TOLERANCE) + 1e-12
                else "not reproduced"
            )
            assert rep["verdict"] == want, cid
        elif rep["measured"] is None:
            assert rep["verdict"] == "not checkable", cid
        else:
            assert rep["verdict"] == "not reproduced", cid
    # quick horizon (1 s) ends before the fault onset (20 s): nothing to reject
    assert _on(c["rejection_time"], "repaired")["verdict"] == "not checkable"
    pu = c["per_update_time"]
    assert pu["verdict"] == ("holds" if pu["measured"] < 1e-3 else "not reproduced")


def test_leaders_are_not_chaotic_at_order_085_and_the_control_is(quick_report):
    m = quick_report.metrics
    ch = m["chaos"]["paper"]
    claim = _claims(quick_report)["leaders_chaotic"]
    assert claim["measured"] == ch["fractional"]["largest_exponent"] < 0
    assert claim["verdict"] == "refuted"
    # the same measurement detects the chaos of the classical (order-1) Lorenz system
    assert ch["integer"]["largest_exponent"] > 0.3


@pytest.mark.parametrize(
    "args, field",
    [(["--t-end", "-1"], "--t-end"), (["--t-end", "nan"], "--t-end"),
     (["no-such-scenario"], "scenario")],
)  # fmt: skip
def test_bad_input_exits_2_and_writes_nothing(tmp_path, capsys, args, field):
    out = tmp_path / "nothing"
    rc = main(["report", *args, "--out", str(out)])
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 2 and len(err) == 1 and err[0].startswith("fodesign: error:") and field in err[0]
    assert not out.exists()


def test_build_report_rejects_unknown_keywords():
    from fodesign.report.build import build_report

    with pytest.raises(TypeError):
        build_report("paper", horizon=1.0)


def test_change_list_parses_continuations_and_several_keys():
    text = (
        "a: 1\n# repaired: b.c[1], d: 2, not 1: because\n#   it is measured.\nb: {c: [0, 2]}\n"
        "# repaired: e: one line\n#not a continuation\n"
    )
    ch = parse_changes(text)
    assert [c.keys for c in ch] == [("b.c[1]", "d"), ("e",)]
    assert ch[0].text == "2, not 1: because it is measured." and ch[0].line == 2
    assert value_at({"b": {"c": [0, 2]}}, "b.c[1]") == 2


def test_every_repaired_change_differs_from_the_paper():
    rows = change_table(scenario_text("repaired")[0], scenario_text("paper")[0])
    assert rows and all(r["text"] for r in rows)
    for r in rows:
        for v in r["values"]:
            assert v["derived"] is not None and v["derived"] != v["base"], v["key"]


def test_linear_fit_recovers_a_line_and_a_power():
    fit = linear_fit([1, 2, 4, 8], [3.0, 5.0, 9.0, 17.0])
    assert fit.slope == pytest.approx(2) and fit.intercept == pytest.approx(1)
    assert fit.r2 == pytest.approx(1)
    assert linear_fit([1, 2, 4, 8], [1.0, 4.0, 16.0, 64.0]).exponent == pytest.approx(2)
