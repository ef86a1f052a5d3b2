"""Per-case files, the results table, the Wilson interval and the worst-case reproduction."""

from __future__ import annotations

import math
from html import unescape

import numpy as np
import pandas as pd
import pytest

from fodesign.scenario.load import parse_yaml, scenario_from_data
from fodesign.sweep import load_campaign
from fodesign.sweep.draw import apply, base_data, case_at
from fodesign.sweep.store import CaseStore, frame
from fodesign.sweep.summary import reproduce, wilson, worst_cases
from fodesign.sweep.worker import scenario_sha256


def test_case_files_round_trip_non_finite_values(tmp_path):
    store = CaseStore(tmp_path, "abc")
    row = {
        "case": 3,
        "draw": 1,
        "seed": 0,
        "status": "ok",
        "settling_time": math.inf,
        "rmse": 0.5,
        "blowup_time": math.nan,
        "message": "nan",
        "bias": "cos(2.5*t)",
    }
    store.write(row)
    back = store.rows()[3]
    assert back["settling_time"] == math.inf and math.isnan(back["blowup_time"])
    assert back["message"] == "nan" and back["bias"] == "cos(2.5*t)" and back["rmse"] == 0.5
    # a file of another campaign, or a torn file, is not a finished case
    assert CaseStore(tmp_path, "other").done() == set()
    store.path(4).write_text('{"fingerprint": "abc", "row": {"case"')
    assert store.done() == {3}
    store.delete(3)
    assert store.done() == set()


def test_frame_gives_each_column_one_type():
    df = frame([{"case": 1, "draw": 0, "seed": 0, "success": True, "b": 0.2, "x": 1.0},
                {"case": 0, "draw": 0, "seed": 0, "success": False, "b": "cos(2.5*t)",
                 "x": math.nan}])  # fmt: skip
    assert list(df["case"]) == [0, 1]
    assert df["x"].dtype == float and df["success"].dtype == bool
    assert list(df["b"]) == ["cos(2.5*t)", "0.2"]


def test_consolidated_parquet_equals_the_case_files(tmp_path):
    store = CaseStore(tmp_path, "f")
    for i in (2, 0, 1):
        store.write({"case": i, "draw": i, "seed": 9, "status": "ok", "rmse": 0.1 * i,
                     "settling_time": math.inf if i == 1 else 1.0})  # fmt: skip
    df = store.consolidate()
    back = pd.read_parquet(tmp_path / "results.parquet")
    pd.testing.assert_frame_equal(df, back)
    assert list(back["case"]) == [0, 1, 2] and back["settling_time"][1] == math.inf


def _wilson_by_root_finding(k: int, n: int, z: float = 1.959963984540054):
    """The interval's definition: the p with (k/n - p)^2 = z^2 p (1 - p) / n."""
    phat = k / n
    a, b, c = 1 + z * z / n, -(2 * phat + z * z / n), phat * phat
    r = np.sort(np.roots([a, b, c]).real)
    return max(0.0, r[0]), min(1.0, r[1])


@pytest.mark.parametrize(("k", "n"), [(0, 10), (3, 10), (10, 10), (37, 40), (1, 1000)])
def test_wilson_interval_solves_its_defining_equation(k, n):
    lo, hi = wilson(k, n)
    rlo, rhi = _wilson_by_root_finding(k, n)
    assert lo == pytest.approx(rlo, abs=1e-12) and hi == pytest.approx(rhi, abs=1e-12)
    assert lo <= k / n <= hi


def test_worst_cases_rank_errors_then_blowups_then_the_metric(tiny):
    camp = load_campaign(tiny)
    df = frame([
        {"case": 0, "draw": 0, "seed": 5, "status": "ok", "rmse_after_transient": 0.3,
         "blowup_time": math.nan, "success": True},
        {"case": 1, "draw": 1, "seed": 5, "status": "blowup", "rmse_after_transient": math.nan,
         "blowup_time": 0.9, "success": False},
        {"case": 2, "draw": 0, "seed": 5, "status": "blowup", "rmse_after_transient": math.nan,
         "blowup_time": 0.1, "success": False},
        {"case": 3, "draw": 1, "seed": 5, "status": "ok", "rmse_after_transient": 0.7,
         "blowup_time": math.nan, "success": True},
    ])  # fmt: skip
    assert list(worst_cases(df, camp)["case"]) == [2, 1, 3, 0]


def test_reproduce_writes_the_case_scenario(tiny, tmp_path):
    camp = load_campaign(tiny)
    cmd = reproduce(camp, 3, tmp_path)
    path = tmp_path / "cases" / "case-000003.yaml"
    assert cmd.startswith(f"fodesign simulate {path} --t-end 0.2 --step 0.002")
    loaded = parse_yaml(path.read_text())
    expected = apply(base_data(camp), case_at(camp, 3).assignments)
    assert scenario_sha256(loaded) == scenario_sha256(expected)
    sc = scenario_from_data(loaded)
    assert sc.controller.gamma[0, 2] == 100.0


def test_map_over_two_grid_axes(tmp_path):
    from fodesign.document import Figure
    from fodesign.sweep.summary import _map_arrays, document
    from tests.sweep.conftest import write_campaign

    path = write_campaign(
        tmp_path,
        """
        name: map
        base: repaired
        t_end: 0.2
        step: 0.002
        cases: 2
        grid:
          order: [0.8, 0.85, 0.9]
          controller.sign_k: [10, 20]
    """,
    )
    camp = load_campaign(path)
    rng = np.random.default_rng(0)
    rows = []
    for i in range(camp.n_cases):
        c = case_at(camp, i)
        good = bool(rng.random() < 0.5)
        rows.append({"case": i, "draw": c.draw, "seed": 0, **c.parameters, "status": "ok",
                     "success": good, "rmse_after_transient": float(rng.random()),
                     "blowup_time": math.nan})  # fmt: skip
    df = frame(rows)
    pa, va, pb, vb, rate, med = _map_arrays(df, camp)
    assert (pa, pb) == ("order", "controller.sign_k") and rate.shape == (3, 2)
    for a, alpha in enumerate(va):
        for b, k in enumerate(vb):
            sel = df[(df["order"] == alpha) & (df["controller.sign_k"] == k)]
            assert len(sel) == 2
            assert rate[a, b] == sel["success"].mean()
            assert med[a, b] == np.median(sel["rmse_after_transient"])
    doc = document(camp, df, tmp_path)
    figs = {x.stem: x for sec in doc.sections for x in sec.blocks if isinstance(x, Figure)}
    assert set(figs) == {"distributions", "map"}
    assert figs["map"].png[:8] == b"\x89PNG\r\n\x1a\n"


def _rows(camp, n: int, *, seed: int = 0) -> pd.DataFrame:
    """``n`` completed cases of ``camp`` with random metrics (the campaign's first ``n``)."""
    rng = np.random.default_rng(seed)
    rows = []
    for i in range(n):
        c = case_at(camp, i)
        rows.append({"case": i, "draw": c.draw, "seed": 0, **c.parameters, "status": "ok",
                     "success": True, "rmse_after_transient": float(rng.random()),
                     "final_error": float(rng.random()), "blowup_time": math.nan})  # fmt: skip
    return frame(rows)


def test_summary_counts_the_cases_that_ran(tmp_path):
    """A run stopped after 6 of 200 draws says 6 ran, in both renderings (issue 24)."""
    from fodesign.sweep.summary import write_summary
    from tests.sweep.conftest import write_campaign

    path = write_campaign(tmp_path, """
        name: prefix
        base: repaired
        t_end: 0.2
        step: 0.002
        cases: 200
    """)  # fmt: skip
    camp = load_campaign(path)
    write_summary(camp, _rows(camp, 6), tmp_path / "out")
    md = (tmp_path / "out" / "summary.md").read_text()
    page = unescape((tmp_path / "out" / "summary.html").read_text())
    for text in (md, page):
        assert "6 of the campaign's 200 cases ran" in text
        assert "Campaign prefix: 6 cases on repaired" in text
    assert "6 of 6 = 100.0%" in md
    write_summary(camp, _rows(camp, 200), tmp_path / "all")
    assert "200 cases ran: all of the campaign's" in (tmp_path / "all" / "summary.md").read_text()


def test_histogram_count_axis_has_whole_number_ticks():
    """Three cases: matplotlib's default count ticks would be 0.5 apart; the summary's are
    whole numbers."""
    from fodesign.sweep.summary import distribution_plot

    ok = pd.DataFrame({"rmse_after_transient": [0.1, 0.2, 0.25], "final_error": [1.0, 2.0, 4.0]})
    fig = distribution_plot(ok)
    fig.canvas.draw()
    hist_axes = fig.axes[:2]  # the top row: one histogram per metric
    assert [ax.get_title() for ax in hist_axes] == ["rmse_after_transient", "final_error"]
    for ax in hist_axes:
        lo, hi = ax.get_ylim()
        ticks = [y for y in ax.get_yticks() if lo <= y <= hi]
        assert len(ticks) >= 2 and all(float(y).is_integer() for y in ticks), ticks


def test_summary_is_one_document_rendered_by_the_report_renderers(tmp_path):
    from fodesign.document import Document, render_html
    from fodesign.sweep.summary import document
    from tests.sweep.conftest import write_campaign

    path = write_campaign(tmp_path, "name: doc\nbase: repaired\nt_end: 0.2\nstep: 0.002\n"
                                    "cases: 4\n")  # fmt: skip
    camp = load_campaign(path)
    doc = document(camp, _rows(camp, 4), tmp_path)
    assert isinstance(doc, Document)
    assert [s.id for s in doc.sections][:2] == ["success", "metrics"]
    html = render_html(doc)
    assert html.startswith("<!DOCTYPE html>") and 'src="http' not in html


def test_save_every_keeps_at_most_the_samples():
    from fodesign.sweep.worker import save_every

    for t_end, step, samples in ((5.0, 1e-3, 10_000), (5.0, 1e-3, 1000), (50.0, 1e-3, 10_000),
                                 (0.2, 0.002, 7), (1.0, 0.3, 2)):  # fmt: skip
        steps = int(np.ceil(t_end / step - 1e-9))
        k = save_every(t_end, step, samples)
        assert len(range(0, steps + 1, k)) <= samples + 1
        assert k == 1 or len(range(0, steps + 1, k - 1)) > samples
