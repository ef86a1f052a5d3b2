"""The campaign report: ``DIR/summary.html`` (self-contained) and ``DIR/summary.md``.

One :class:`fodesign.document.Document` (the report's model, from the foundation) rendered by
its two renderers: HTML with figures as base64 PNG and escaped text (opens offline), Markdown
with figures linked from ``DIR/figures/``. Contents: the cases that ran (of the campaign's),
success rate with a Wilson 95 % interval, status counts, metric distributions (histogram and
ECDF), maps over two grid axes (success rate and the campaign's metric), and the worst cases,
each written to ``DIR/cases/case-NNNNNN.yaml`` with the ``fodesign simulate`` command that
reproduces it alone.
"""

from __future__ import annotations

import io
import math
import shlex
from pathlib import Path

import numpy as np
import pandas as pd
import yaml

from fodesign.atomic import write_bytes, write_text
from fodesign.document import (
    Document,
    Figure,
    Paragraph,
    Rich,
    Section,
    Table,
    code,
    render_html,
    render_markdown,
    rich,
)
from fodesign.metrics import BAND
from fodesign.sweep.draw import apply, base_data, case_at
from fodesign.sweep.spec import Campaign
from fodesign.sweep.worker import save_every

#: Metrics whose distributions the summary shows (keys of RunMetrics.as_dict()).
SHOWN = ("rmse_after_transient", "final_error", "settling_time", "max_abs_u", "control_effort")
Z95 = 1.959963984540054


def wilson(successes: int, n: int, z: float = Z95) -> tuple[float, float]:
    """Wilson score interval for a binomial proportion (95 % for the default ``z``).

    ``(p + z^2/2n -+ z sqrt(p(1-p)/n + z^2/4n^2)) / (1 + z^2/n)``; ``(0, 1)`` for ``n = 0``.
    """
    if n == 0:
        return 0.0, 1.0
    p = successes / n
    den = 1 + z * z / n
    mid = (p + z * z / (2 * n)) / den
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / den
    # exact ends for 0 and n successes (the formula gives them up to rounding)
    lo = 0.0 if successes == 0 else max(0.0, mid - half)
    hi = 1.0 if successes == n else min(1.0, mid + half)
    return lo, hi


def _fmt(x: object) -> str:
    if isinstance(x, float | np.floating):
        return "–" if math.isnan(x) else ("inf" if math.isinf(x) else f"{x:.4g}")
    return str(x)


def _cells(*values: object) -> tuple[Rich, ...]:
    """Table cells from plain values (numbers formatted, ``fodesign ...`` commands as code)."""
    return tuple((code(v),) if str(v).startswith("fodesign ") else (_fmt(v),) for v in values)


def _figure(stem: str, title: str, caption: str, fig) -> Figure:
    png, svg = io.BytesIO(), io.BytesIO()
    fig.savefig(png, format="png", dpi=110, bbox_inches="tight")
    fig.savefig(svg, format="svg", bbox_inches="tight")
    return Figure(stem, title, caption, png.getvalue(), svg.getvalue())


def distribution_plot(ok: pd.DataFrame):
    """Histogram (count axis with whole-number ticks) and ECDF of every shown metric, as a
    matplotlib Figure (None: no finite value to show)."""
    from matplotlib.figure import Figure as MplFigure
    from matplotlib.ticker import MaxNLocator

    cols = [m for m in SHOWN if m in ok and np.isfinite(ok[m].to_numpy(float)).any()]
    if not cols:
        return None
    fig = MplFigure(figsize=(3.2 * len(cols), 5.2), layout="constrained")
    axes = fig.subplots(2, len(cols), squeeze=False)
    for k, m in enumerate(cols):
        x = ok[m].to_numpy(float)
        x = np.sort(x[np.isfinite(x)])
        axes[0, k].hist(x, bins=min(30, max(5, len(x) // 3)), color="#0b5cad")
        axes[0, k].yaxis.set_major_locator(MaxNLocator(integer=True))  # counts: no 0.5 ticks
        axes[0, k].set_title(m, fontsize=9)
        axes[1, k].step(x, np.arange(1, len(x) + 1) / len(x), where="post", color="#b3261e")
        axes[1, k].set_ylim(0, 1.02)
        axes[1, k].set_xlabel(m, fontsize=8)
    axes[0, 0].set_ylabel("cases")
    axes[1, 0].set_ylabel("ECDF")
    return fig


def _distribution_figure(ok: pd.DataFrame) -> Figure | None:
    fig = distribution_plot(ok)
    if fig is None:
        return None
    return _figure("distributions", "Metric distributions",
                   "Histograms (top, cases per bin) and ECDFs (bottom) of the completed cases.",
                   fig)  # fmt: skip


def _map_arrays(df: pd.DataFrame, camp: Campaign) -> tuple | None:
    """Success rate and median metric over the first two grid axes (others pooled)."""
    if len(camp.grid) < 2:
        return None
    (pa, va), (pb, vb) = camp.grid[0], camp.grid[1]
    rate = np.full((len(va), len(vb)), np.nan)
    med = np.full_like(rate, np.nan)
    cell = df["case"].to_numpy() // camp.cases
    shape = tuple(len(v) for _, v in camp.grid)
    ia, ib = np.unravel_index(cell, shape)[:2]
    for a in range(len(va)):
        for b in range(len(vb)):
            sel = df[(ia == a) & (ib == b)]
            if len(sel):
                rate[a, b] = sel["success"].mean()
                vals = sel.loc[sel["status"] == "ok", camp.metric].to_numpy(float)
                med[a, b] = np.median(vals) if vals.size else np.nan
    return pa, va, pb, vb, rate, med


def _grid_tables(df: pd.DataFrame, camp: Campaign) -> Section:
    """Per grid axis: success rate (Wilson 95 %) and median metric at each value, the other
    axes and the draws pooled."""
    shape = tuple(len(v) for _, v in camp.grid)
    idx = np.unravel_index(df["case"].to_numpy() // camp.cases, shape)
    tables = []
    for axis, (path, values) in enumerate(camp.grid):
        rows = []
        for k, v in enumerate(values):
            sel = df[idx[axis] == k]
            n, ok = len(sel), int(sel["success"].sum())
            lo, hi = wilson(ok, n)
            vals = sel.loc[sel["status"] == "ok", camp.metric].to_numpy(float)
            rows.append(_cells(v, n, f"{ok / n:.0%}" if n else "–",
                               f"[{lo:.0%}, {hi:.0%}]" if n else "–",
                               int((sel["status"] == "blowup").sum()),
                               float(np.median(vals)) if vals.size else math.nan))  # fmt: skip
        head = _cells(path, "cases", "success", "Wilson 95 %", "blow-ups", f"median {camp.metric}")
        tables.append(Table(head, tuple(rows), numeric=frozenset({1, 4, 5})))
    return Section("grid", "Grid axes", tuple(tables))


def _map_figure(arrays, metric: str) -> Figure:
    from matplotlib.figure import Figure as MplFigure

    pa, va, pb, vb, rate, med = arrays
    fig = MplFigure(figsize=(11, 4.2), layout="constrained")
    axes = fig.subplots(1, 2)
    for ax, z, title, cmap in (
        (axes[0], rate, "success rate", "RdYlGn"),
        (axes[1], med, "median metric (ok cases)", "viridis"),
    ):
        scale = {"vmin": 0.0, "vmax": 1.0} if z is rate else {}
        im = ax.imshow(z, origin="lower", aspect="auto", cmap=cmap, **scale)
        ax.set_xticks(range(len(vb)), [_fmt(v) for v in vb], fontsize=8)
        ax.set_yticks(range(len(va)), [_fmt(v) for v in va], fontsize=8)
        ax.set_xlabel(pb)
        ax.set_ylabel(pa)
        ax.set_title(title, fontsize=10)
        fig.colorbar(im, ax=ax)
    return _figure("map", f"success rate and {metric}",
                   f"Left: success rate per cell; right: median {metric} of the completed "
                   "cases (other grid axes and draws pooled).", fig)  # fmt: skip


def worst_cases(df: pd.DataFrame, camp: Campaign) -> pd.DataFrame:
    """Errors, then blow-ups (earliest first), then the largest ``camp.metric``."""
    rank = df["status"].map({"error": 0, "blowup": 1, "ok": 2}).fillna(0)
    key = np.where(df["status"] == "blowup", df["blowup_time"].to_numpy(float),
                   -df[camp.metric].to_numpy(float))  # fmt: skip
    order = np.lexsort((df["case"].to_numpy(), np.nan_to_num(key, nan=np.inf), rank.to_numpy()))
    return df.iloc[order[: camp.worst]]


def reproduce(camp: Campaign, case: int, out: Path) -> str:
    """Write ``out/cases/case-NNNNNN.yaml`` (the case's scenario) and return the command."""
    c = case_at(camp, case)
    data = apply(base_data(camp), c.assignments)
    path = out / "cases" / f"case-{case:06d}.yaml"
    head = (f"# campaign {camp.name!r}, case {case} (draw {c.draw}, seed {camp.seed}): the "
            f"base {camp.base!r} with\n" + "".join(f"#   {k} = {v}\n"
                                                  for k, v in c.parameters.items()))  # fmt: skip
    write_text(path, head + yaml.safe_dump(data, sort_keys=False))
    parts = ["fodesign", "simulate", str(path), "--t-end", f"{camp.t_end:g}", "--step",
             f"{camp.step:g}", "--method", camp.method, "--controller", camp.controller,
             "--save-every", str(save_every(camp.t_end, camp.step, camp.samples)),
             "--history", camp.history, "--engine", camp.engine,
             "--out", str(out / "cases" / f"case-{case:06d}")]  # fmt: skip
    return shlex.join(parts + ([] if camp.faults else ["--no-faults"]))


def document(camp: Campaign, df: pd.DataFrame, out: Path) -> Document:
    """The summary of the cases that ran (``df``, one row per case) as a document.

    Counts are of the rows of ``df``: a run stopped by ``max_cases`` says so, and how many of
    the campaign's cases it ran.
    """
    n = len(df)
    k = int(df["success"].sum())
    lo, hi = wilson(k, n)
    counts = df["status"].value_counts().to_dict()
    planned = camp.n_cases
    grid = f"{camp.cases} draws x {camp.n_cells} grid cells"
    if n >= planned:
        ran = f"{n} cases ran: all of the campaign's {grid}"
    else:  # a prefix of the campaign (max_cases)
        ran = f"{n} of the campaign's {planned} cases ran (the first {n} of {grid}: max_cases)"
    header = (rich(camp.description or ""),
              rich(f"Controller {camp.controller}, method {camp.method}, h = {camp.step:g} s, "
                   f"T = {camp.t_end:g} s, faults {'on' if camp.faults else 'off'}, seed "
                   f"{camp.seed}; {ran}."))  # fmt: skip
    success = Section("success", "Success rate", (
        Paragraph(rich(f"Success = completed without blow-up and final containment error "
                       f"max_i dist(s_i, Co{{v_k}}) <= {BAND:g} (eqs. (11)-(12)): {k} of {n} = "
                       f"{k / n:.1%}, Wilson 95 % interval [{lo:.1%}, {hi:.1%}].")),
        Table(_cells("status", "cases"),
              tuple(_cells(s, counts.get(s, 0)) for s in ("ok", "blowup", "error")),
              numeric=frozenset({1}))))  # fmt: skip
    sections = [success]
    ok = df[df["status"] == "ok"]
    if len(ok):
        rows = []
        for m in (m for m in SHOWN if m in ok):
            x = ok[m].to_numpy(float)
            f = x[np.isfinite(x)]
            q = np.percentile(f, [0, 50, 95, 100]) if f.size else [math.nan] * 4
            rows.append(_cells(m, f.size, len(x) - f.size, *q))
        head = _cells("metric", "finite", "inf/nan", "min", "median", "p95", "max")
        blocks: list = [Table(head, tuple(rows), numeric=frozenset(range(1, 7)))]
        fig = _distribution_figure(ok)
        if fig is not None:
            blocks.append(fig)
        sections.append(Section("metrics", "Metric distributions (completed cases)",
                                tuple(blocks)))  # fmt: skip
    if camp.grid:
        sections.append(_grid_tables(df, camp))
    arrays = _map_arrays(df, camp)
    if arrays is not None:
        pa, va, pb, vb, rate, med = arrays
        table = Table(_cells(f"{pa} \\ {pb}", *vb),
                      tuple(_cells(va[a], *(f"{rate[a, b]:.0%}" if np.isfinite(rate[a, b])
                                            else "–" for b in range(len(vb))))
                            for a in range(len(va))))  # fmt: skip
        sections.append(Section("map", f"Map over {pa} x {pb}",
                                (_map_figure(arrays, camp.metric), table)))  # fmt: skip
    worst = worst_cases(df, camp)
    if len(worst):
        rows = [_cells(int(r["case"]), r["status"], r["blowup_time"], r[camp.metric],
                       str(r.get("message", ""))[:120], reproduce(camp, int(r["case"]), out))
                for _, r in worst.iterrows()]  # fmt: skip
        sections.append(Section("worst", f"Worst {len(worst)} cases", (
            Table(_cells("case", "status", "blow-up t", camp.metric, "message", "reproduce"),
                  tuple(rows), numeric=frozenset({0, 2, 3})),)))  # fmt: skip
    return Document(f"Campaign {camp.name}: {n} cases on {camp.base}", header, tuple(sections))


def write_summary(camp: Campaign, df: pd.DataFrame, out: str | Path) -> None:
    """Write ``summary.html``, ``summary.md``, ``figures/*.png`` and the worst cases' files."""
    out = Path(out)
    doc = document(camp, df, out)
    for sec in doc.sections:
        for fig in (x for x in sec.blocks if isinstance(x, Figure)):
            write_bytes(out / "figures" / f"{fig.stem}.png", fig.png)
    write_text(out / "summary.md", render_markdown(doc))
    write_text(out / "summary.html", render_html(doc))
