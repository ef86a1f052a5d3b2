"""The quick report renders in headless Chromium (skipped when no Chromium is installed)."""

from __future__ import annotations

import importlib.util
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]


def _load_script():
    spec = importlib.util.spec_from_file_location(
        "screenshot_report", ROOT / "benchmarks" / "screenshot_report.py"
    )
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


shot = _load_script()
CHROMIUM = shot.find_chromium()


@pytest.mark.skipif(
    CHROMIUM is None,
    reason="no chromium binary on PATH (Debian: apt-get install -y chromium; or set $CHROMIUM)",
)
def test_report_renders_in_headless_chromium(quick_report, tmp_path):
    assert quick_report.returncode == 0, quick_report.stderr[-2000:]
    html = quick_report.out / "report.html"
    png = shot.screenshot(html, tmp_path / "report.png", width=1400, height=4000,
                          chromium=CHROMIUM)  # fmt: skip
    assert png.stat().st_size > 50_000
    import matplotlib.image as mpimg

    img = mpimg.imread(png)
    assert img.shape[:2] == (4000, 1400)
    # a blank (or error) page is one flat colour; the report has text, tables and figures
    assert shot.pixel_std(png) > 0.05
    n, problems = shot.image_problems(html.read_text(encoding="utf-8"))
    assert n == len(quick_report.metrics["figures"]) and not problems, problems


@pytest.mark.skipif(CHROMIUM is None, reason="no chromium binary on PATH (see above)")
def test_first_screen_shows_what_was_checked_what_holds_what_fails(quick_report):
    """At 1400 x 900 px the verdict counts, the checks and the claims table's header are on
    the first screen, and every claim is one line of the table (its evidence folded)."""
    assert quick_report.returncode == 0, quick_report.stderr[-2000:]
    W, H = 1400, 900
    boxes = shot.element_boxes(quick_report.out / "report.html",
                               [".cards .card", "table.claims thead th",
                                "table.claims tbody > tr", "table.claims td.claim summary"],
                               width=W, height=H, chromium=CHROMIUM)  # fmt: skip
    cards = boxes[".cards .card"]
    texts = " ".join(c["text"].lower() for c in cards)
    for verdict in ("holds", "refuted", "not reproduced", "not checkable"):
        assert verdict in texts
    assert "check paper" in texts and "runs completed" in texts
    assert all(c["bottom"] <= H and c["right"] <= W for c in cards), cards
    head = boxes["table.claims thead th"]
    assert [h["text"].strip() for h in head[:4]] == ["claim", "paper", "measured (paper)",
                                                     "verdict"]  # fmt: skip
    assert all(h["bottom"] <= H and h["right"] <= W for h in head), head
    rows = boxes["table.claims tbody > tr"]
    assert len(rows) == len(quick_report.metrics["claims"])
    assert rows[0]["bottom"] <= H  # the first claim too
    # one text line each: every row as tall as the shortest (a wrapped row adds a line)
    low = min(r["height"] for r in rows)
    assert low < 45 and all(r["height"] <= low + 4 for r in rows), [
        (r["text"][:30], r["height"]) for r in rows if r["height"] > low + 4
    ]
    summaries = boxes["table.claims td.claim summary"]
    assert len(summaries) == len(rows) and all(s["height"] < 30 for s in summaries)


def test_image_check_flags_bad_data_uris():
    n, problems = shot.image_problems(
        '<img src="data:image/png;base64,aGVsbG8="><img src="https://example.org/a.png">'
        '<a href="http://example.org">x</a>'
    )
    assert n == 2 and len(problems) == 3
