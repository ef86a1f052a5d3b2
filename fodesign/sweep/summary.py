"""The campaign report: ``DIR/summary.html`` (self-contained) and ``DIR/summary.md``.

One list of blocks (headings, paragraphs, tables, figures) rendered twice: HTML with figures
as base64 PNG and escaped text (opens offline), Markdown with figures linked from
``DIR/figures/``. Contents: success rate with a Wilson 95 % interval, status counts, metric
distributions (histogram and ECDF), maps over two grid axes (success rate and the campaign's
metric), and the worst cases, each written to ``DIR/cases/case-NNNNNN.yaml`` with the
``fodesign simulate`` command that reproduces it alone.
"""

from __future__ import annotations

import base64
import html
import io
import math
import shlex
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd
import yaml

from fodesign.atomic import write_bytes, write_text
from fodesign.metrics import BAND
from fodesign.sweep.draw import apply, base_data, case_at
from fodesign.sweep.spec import Campaign
from fodesign.sweep.worker import save_every

#: Metrics whose distributions the summary shows (keys of trajectory_metrics).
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


@dataclass(frozen=True)
class Block:
    """``kind`` in heading, text, table, figure, code; ``data`` as the kind needs."""

    kind: str
    data: object


def _fmt(x: object) -> str:
    if isinstance(x, float | np.floating):
        return "–" if math.isnan(x) else ("inf" if math.isinf(x) else f"{x:.4g}")
    return str(x)


def _png(fig) -> bytes:
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=110, bbox_inches="tight")
    import matplotlib.pyplot as plt

    plt.close(fig)
    return buf.getvalue()


def _distribution_figure(ok: pd.DataFrame) -> bytes | None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    cols = [m for m in SHOWN if m in ok and np.isfinite(ok[m].to_numpy(float)).any()]
    if not cols:
        return None
    fig, axes = plt.subplots(2, len(cols), figsize=(3.2 * len(cols), 5.2), squeeze=False)
    for k, m in enumerate(cols):
        x = ok[m].to_numpy(float)
        x = np.sort(x[np.isfinite(x)])
        axes[0, k].hist(x, bins=min(30, max(5, len(x) // 3)), color="#0b5cad")
        axes[0, k].set_title(m, fontsize=9)
        axes[1, k].step(x, np.arange(1, len(x) + 1) / len(x), where="post", color="#b3261e")
        axes[1, k].set_ylim(0, 1.02)
        axes[1, k].set_xlabel(m, fontsize=8)
    axes[0, 0].set_ylabel("cases")
    axes[1, 0].set_ylabel("ECDF")
    return _png(fig)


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


def _grid_tables(df: pd.DataFrame, camp: Campaign) -> list[Block]:
    """Per grid axis: success rate (Wilson 95 %) and median metric at each value, the other
    axes and the draws pooled."""
    shape = tuple(len(v) for _, v in camp.grid)
    idx = np.unravel_index(df["case"].to_numpy() // camp.cases, shape)
    out = [Block("heading", "Grid axes")]
    for axis, (path, values) in enumerate(camp.grid):
        rows = []
        for k, v in enumerate(values):
            sel = df[idx[axis] == k]
            n, ok = len(sel), int(sel["success"].sum())
            lo, hi = wilson(ok, n)
            vals = sel.loc[sel["status"] == "ok", camp.metric].to_numpy(float)
            rows.append([_fmt(v), n, f"{ok / n:.0%}" if n else "–",
                         f"[{lo:.0%}, {hi:.0%}]" if n else "–",
                         int((sel["status"] == "blowup").sum()),
                         float(np.median(vals)) if vals.size else math.nan])  # fmt: skip
        out.append(Block("table", ([path, "cases", "success", "Wilson 95 %", "blow-ups",
                                    f"median {camp.metric}"], rows)))  # fmt: skip
    return out


def _map_figure(arrays) -> bytes:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    pa, va, pb, vb, rate, med = arrays
    fig, axes = plt.subplots(1, 2, figsize=(11, 4.2))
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
    return _png(fig)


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


def blocks(camp: Campaign, df: pd.DataFrame, out: Path) -> tuple[list[Block], dict]:
    """The summary's blocks and its figures ``{stem: png}``."""
    n = len(df)
    k = int(df["success"].sum())
    lo, hi = wilson(k, n)
    counts = df["status"].value_counts().to_dict()
    B = [Block("heading", f"Campaign {camp.name}: {n} cases on {camp.base}"),
         Block("text", camp.description or ""),
         Block("text", f"Controller {camp.controller}, method {camp.method}, h = {camp.step:g} s, "
                       f"T = {camp.t_end:g} s, faults {'on' if camp.faults else 'off'}, seed "
                       f"{camp.seed}, {camp.cases} draws x {camp.n_cells} grid cells."),
         Block("heading", "Success rate"),
         Block("text", f"Success = completed without blow-up and final containment error "
                       f"max_i dist(s_i, Co{{v_k}}) <= {BAND:g} (eqs. (11)-(12)): {k} of {n} = "
                       f"{k / n:.1%}, Wilson 95 % interval [{lo:.1%}, {hi:.1%}]."),
         Block("table", (["status", "cases"], [[s, counts.get(s, 0)]
                                               for s in ("ok", "blowup", "error")]))]  # fmt: skip
    figs: dict[str, bytes] = {}
    ok = df[df["status"] == "ok"]
    if len(ok):
        rows = []
        for m in (m for m in SHOWN if m in ok):
            x = ok[m].to_numpy(float)
            f = x[np.isfinite(x)]
            q = np.percentile(f, [0, 50, 95, 100]) if f.size else [math.nan] * 4
            rows.append([m, f.size, len(x) - f.size, *q])
        B += [Block("heading", "Metric distributions (completed cases)"),
              Block("table", (["metric", "finite", "inf/nan", "min", "median", "p95", "max"],
                              rows))]  # fmt: skip
        png = _distribution_figure(ok)
        if png is not None:
            figs["distributions"] = png
            B.append(Block("figure", ("distributions", "Histograms (top) and ECDFs (bottom)")))
    if camp.grid:
        B += _grid_tables(df, camp)
    arrays = _map_arrays(df, camp)
    if arrays is not None:
        pa, va, pb, vb, rate, med = arrays
        figs["map"] = _map_figure(arrays)
        B += [Block("heading", f"Map over {pa} x {pb}"),
              Block("text", f"Left: success rate per cell; right: median {camp.metric} of the "
                            "completed cases (other grid axes and draws pooled)."),
              Block("figure", ("map", f"success rate and {camp.metric}")),
              Block("table", ([f"{pa} \\ {pb}", *map(_fmt, vb)],
                              [[_fmt(va[a]), *(f"{rate[a, b]:.0%}" if np.isfinite(rate[a, b])
                                               else "–" for b in range(len(vb)))]
                               for a in range(len(va))]))]  # fmt: skip
    worst = worst_cases(df, camp)
    if len(worst):
        B.append(Block("heading", f"Worst {len(worst)} cases"))
        rows = []
        for _, r in worst.iterrows():
            cmd = reproduce(camp, int(r["case"]), out)
            rows.append(
                [
                    int(r["case"]),
                    r["status"],
                    _fmt(r["blowup_time"]),
                    _fmt(r[camp.metric]),
                    str(r.get("message", ""))[:120],
                    cmd,
                ]
            )
        B.append(Block("table", (["case", "status", "blow-up t", camp.metric, "message",
                                  "reproduce"], rows)))  # fmt: skip
    return B, figs


def render_markdown(B: list[Block]) -> str:
    """The blocks as Markdown (figures linked from ``figures/``)."""
    L = []
    for b in B:
        if b.kind == "heading":
            L.append(("# " if not L else "## ") + str(b.data) + "\n")
        elif b.kind == "text" and b.data:
            L.append(str(b.data) + "\n")
        elif b.kind == "figure":
            stem, cap = b.data
            L.append(f"![{cap}](figures/{stem}.png)\n")
        elif b.kind == "table":
            head, rows = b.data
            cell = [[_fmt(c).replace("|", "\\|") for c in r] for r in rows]
            L.append("\n".join(["| " + " | ".join(map(str, head)) + " |",
                                "|" + "---|" * len(head)]
                               + ["| " + " | ".join(r) + " |" for r in cell]) + "\n")  # fmt: skip
    return "\n".join(L)


CSS = ("body{font:15px/1.5 system-ui,sans-serif;max-width:1200px;margin:0 auto;padding:0 24px "
       "48px;color:#1f2328}table{border-collapse:collapse;margin:8px 0 16px;font-size:13px}"
       "th,td{border-bottom:1px solid #d1d9e0;padding:5px 8px;text-align:left;vertical-align:"
       "top}th{background:#f6f8fa}td code{font-size:12px;word-break:break-all}img{max-width:"
       "100%}")  # fmt: skip


def render_html(B: list[Block], figs: dict[str, bytes]) -> str:
    """The blocks as one self-contained HTML page."""
    e = html.escape
    title = next((str(b.data) for b in B if b.kind == "heading"), "campaign")
    L = [
        f"<!doctype html><html lang=en><meta charset=utf-8><title>{e(title)}</title>"
        f"<style>{CSS}</style><body>"
    ]
    first = True
    for b in B:
        if b.kind == "heading":
            L.append(f"<h{1 if first else 2}>{e(str(b.data))}</h{1 if first else 2}>")
            first = False
        elif b.kind == "text" and b.data:
            L.append(f"<p>{e(str(b.data))}</p>")
        elif b.kind == "figure":
            stem, cap = b.data
            data = base64.b64encode(figs[stem]).decode("ascii")
            L.append(
                f'<figure><img alt="{e(cap)}" src="data:image/png;base64,{data}">'
                f"<figcaption>{e(cap)}</figcaption></figure>"
            )
        elif b.kind == "table":
            head, rows = b.data
            L.append("<table><tr>" + "".join(f"<th>{e(str(h))}</th>" for h in head) + "</tr>")
            for r in rows:
                tds = [f"<td><code>{e(_fmt(c))}</code></td>" if str(c).startswith("fodesign ")
                       else f"<td>{e(_fmt(c))}</td>" for c in r]  # fmt: skip
                L.append("<tr>" + "".join(tds) + "</tr>")
            L.append("</table>")
    return "\n".join(L) + "\n</body></html>\n"


def write_summary(camp: Campaign, df: pd.DataFrame, out: str | Path) -> None:
    """Write ``summary.html``, ``summary.md``, ``figures/*.png`` and the worst cases' files."""
    out = Path(out)
    B, figs = blocks(camp, df, out)
    for stem, png in figs.items():
        write_bytes(out / "figures" / f"{stem}.png", png)
    write_text(out / "summary.md", render_markdown(B))
    write_text(out / "summary.html", render_html(B, figs))
