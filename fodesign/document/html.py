"""A document as one self-contained HTML page (figures as base64 PNG, no external resources).

A thin renderer: it walks a :class:`fodesign.document.Document` and knows nothing about
claims, checks, scenarios or campaigns. Every text is escaped; equations (:class:`Math`) are
converted to MathML by ``latex2mathml`` (rendered natively by browsers: no script, no CDN), so
the file opens offline in any browser. A table's folded rows are ``<details>`` in the row's
first cell: one line per row until opened.
"""

from __future__ import annotations

import base64
import html

from fodesign.document.model import (
    VERDICT_CLASS,
    Bullets,
    Callout,
    Cards,
    Code,
    Document,
    Figure,
    Math,
    Paragraph,
    Rich,
    Section,
    Span,
    Subsection,
    Table,
)

CSS = """
:root { --fg:#1f2328; --muted:#59636e; --line:#d1d9e0; --bg:#ffffff; --soft:#f6f8fa;
  --accent:#0b5cad; --holds:#1a7f37; --holds-bg:#dafbe1; --refuted:#b3261e;
  --refuted-bg:#ffebe9; --notrep:#8a5a00; --notrep-bg:#fff3c4; --notchk:#59636e;
  --notchk-bg:#eaeef2; }
* { box-sizing: border-box; }
body { margin:0; font: 15px/1.5 system-ui, -apple-system, "Segoe UI", Roboto, "Helvetica Neue",
  Arial, sans-serif; color:var(--fg); background:var(--bg); }
main { max-width: 1220px; margin: 0 auto; padding: 0 28px 64px; }
header.top { background: linear-gradient(120deg, #0b3d6e, #0b5cad); color:#fff;
  padding: 28px 0 22px; margin-bottom: 18px; }
header.top .inner { max-width:1220px; margin:0 auto; padding:0 28px; }
header.top h1 { margin:0 0 6px; font-size: 26px; font-weight:650; letter-spacing:.2px; }
header.top p { margin: 2px 0; color:#dbe8f6; font-size:14px; }
h2 { font-size: 21px; margin: 30px 0 10px; padding-bottom: 6px;
  border-bottom: 2px solid var(--line); }
h3 { font-size: 17px; margin: 24px 0 8px; }
p, li { max-width: 78em; }
a { color: var(--accent); text-decoration: none; } a:hover { text-decoration: underline; }
nav.toc { display:flex; flex-wrap:wrap; gap:6px 14px; font-size:14px; margin: 6px 0 4px; }
.cards { display:flex; flex-wrap:wrap; gap:12px; margin: 14px 0; }
.card { border:1px solid var(--line); border-radius:10px; padding:10px 16px; min-width:150px;
  background: var(--soft); }
.card .n { font-size: 26px; font-weight: 700; line-height:1.1; }
.card .l { font-size: 12.5px; color: var(--muted); text-transform: uppercase;
  letter-spacing:.4px; }
.card.holds .n { color: var(--holds); } .card.refuted .n { color: var(--refuted); }
.card.notrep .n { color: var(--notrep); } .card.notchk .n { color: var(--notchk); }
.callout { border-left: 5px solid #d4a72c; background:#fff8e1; padding: 10px 16px;
  border-radius: 6px; margin: 14px 0; }
.callout.bad { border-color: var(--refuted); background: var(--refuted-bg); }
.callout.good { border-color: var(--holds); background: var(--holds-bg); }
table { border-collapse: collapse; width:100%; margin: 8px 0 14px; font-size: 13.5px; }
th, td { border-bottom: 1px solid var(--line); padding: 6px 9px; text-align:left;
  vertical-align: top; }
th { background: var(--soft); font-weight: 600; position: sticky; top: 0; }
tbody tr:nth-child(even) td { background: #fbfcfd; }
td.num, th.num { text-align: right; font-variant-numeric: tabular-nums; white-space: nowrap; }
td.ev { color: var(--muted); font-size: 12.5px; min-width: 20em; }
td.claim { min-width: 15em; max-width: 21em; }
.cid { display:block; font-family: ui-monospace, SFMono-Regular, Menlo, Consolas, monospace;
  font-size:12px; color: var(--accent); font-weight:600; }
table.claims { table-layout: fixed; }
table.claims th, table.claims td { white-space: nowrap; overflow: hidden;
  text-overflow: ellipsis; }
table.claims th.claim { width: 36%; } table.claims th.verdict { width: 9.8em; }
table.claims td.claim summary { overflow: hidden; text-overflow: ellipsis; white-space: nowrap;
  font-weight: 400; }
table.claims .cid { display: inline; margin-right: 4px; }
table.claims .fold { white-space: normal; color: var(--muted); font-size: 12.5px;
  padding: 4px 0 2px 14px; }
table.claims details { margin: 0; }
table.claims details[open] summary { white-space: normal; }
.pill { display:inline-block; padding: 1px 9px; border-radius: 999px; font-size: 12.5px;
  font-weight: 600; white-space: nowrap; }
.pill.holds { color: var(--holds); background: var(--holds-bg); }
.pill.refuted { color: var(--refuted); background: var(--refuted-bg); }
.pill.notrep { color: var(--notrep); background: var(--notrep-bg); }
.pill.notchk { color: var(--notchk); background: var(--notchk-bg); }
.paperval { color: var(--muted); font-size: 12px; display:block; }
.blow { color: var(--refuted); font-weight:600; }
figure { margin: 18px 0 26px; border:1px solid var(--line); border-radius:10px; padding: 12px;
  background:#fff; }
figure img { max-width: 100%; height: auto; display:block; margin: 0 auto; }
figcaption { color: var(--muted); font-size: 13px; margin-top: 6px; }
figcaption b { color: var(--fg); }
.grid2 { display:grid; grid-template-columns: 1fr 1fr; gap: 14px; }
@media (max-width: 980px) { .grid2 { grid-template-columns: 1fr; } }
pre { background: var(--soft); border:1px solid var(--line); border-radius:6px; padding:8px 10px;
  overflow-x:auto; font-size: 12px; line-height:1.4; margin: 4px 0 10px; white-space: pre-wrap;
  word-break: break-word; }
.eqlabel { font-weight:600; font-size: 13px; }
.math { overflow-x: auto; padding: 4px 0 10px; font-size: 15px; }
details { margin: 6px 0 12px; } summary { cursor: pointer; font-weight: 600; }
blockquote { margin: 0; padding: 0 0 0 10px; border-left: 3px solid var(--line);
  color: var(--fg); }
.muted { color: var(--muted); } .small { font-size: 12.5px; }
code { font-family: ui-monospace, SFMono-Regular, Menlo, Consolas, monospace; font-size: 12.5px;
  background: var(--soft); padding: 0 4px; border-radius: 4px; }
.ok { color: var(--holds); font-weight:600; } .fail { color: var(--refuted); font-weight:600; }
footer { margin-top: 40px; color: var(--muted); font-size: 12.5px; }
"""

_TAGS = {"b": "b", "i": "i", "code": "code"}
_CLASSES = {"ok": "ok", "fail": "fail", "blow": "blow", "muted": "muted", "small": "small"}


def e(x) -> str:
    return html.escape(str(x), quote=True)


def _span(s: Span) -> str:
    if s.style == "br":
        return "<br>"
    if s.style in _TAGS:
        return f"<{_TAGS[s.style]}>{e(s.text)}</{_TAGS[s.style]}>"
    if s.style == "cid":
        return f'<span class="cid" id="claim-{e(s.text)}">{e(s.text)}</span>'
    if s.style == "verdict":
        if not s.text:
            return "—"
        return f'<span class="pill {VERDICT_CLASS.get(s.text, "notchk")}">{e(s.text)}</span>'
    return f'<span class="{_CLASSES[s.style]}">{e(s.text)}</span>'


def inline(content: Rich) -> str:
    """Rich text as escaped HTML."""
    return "".join(e(p) if isinstance(p, str) else _span(p) for p in content)


def _table(t: Table) -> str:
    col = {k: "num" for k in t.numeric} | dict(t.column_kinds)

    def cell(tag: str, k: int, c: Rich) -> str:
        attr = f' class="{col[k]}"' if k in col else ""
        return f"<{tag}{attr}>{inline(c)}</{tag}>"

    def row(r: tuple[Rich, ...], fold: Rich | None) -> str:
        cells = [cell("td", k, c) for k, c in enumerate(r)]
        if fold is not None:  # the first cell becomes the summary line of its details
            attr = f' class="{col[0]}"' if 0 in col else ""
            cells[0] = (f"<td{attr}><details><summary>{inline(r[0])}</summary>"
                        f'<div class="fold">{inline(fold)}</div></details></td>')  # fmt: skip
        return "<tr>" + "".join(cells) + "</tr>"

    th = "".join(cell("th", k, h) for k, h in enumerate(t.head))
    folds = t.folded or (None,) * len(t.rows)
    body = "".join(row(r, f) for r, f in zip(t.rows, folds, strict=True))
    cap = f"<div class='small'>{inline(t.caption)}</div>" if t.caption else ""
    return (
        f'{cap}<table class="{e(t.kind)}"><thead><tr>{th}</tr></thead><tbody>{body}</tbody></table>'
    )


def mathml(latex: str) -> str:
    """Math-mode LaTeX as a display MathML element (``latex2mathml``; no script needed)."""
    from latex2mathml.converter import convert

    return convert(latex, display="block")


def _figure(f: Figure) -> str:
    data = base64.b64encode(f.png).decode("ascii")
    return (f'<figure id="fig-{e(f.stem)}"><img alt="{e(f.title)}" '
            f'src="data:image/png;base64,{data}"><figcaption><b>{e(f.title)}.</b> '
            f"{e(f.caption)}</figcaption></figure>")  # fmt: skip


def _cards(c: Cards) -> str:
    out = []
    for card in c.cards:
        kind = VERDICT_CLASS.get(card.kind, "")
        if card.kind in ("ok", "fail"):
            out.append(
                f'<div class="card"><div class="l">{e(card.label)}</div><div class="n '
                f'{card.kind}" style="font-size:18px">{e(card.value)}</div></div>'
            )
        elif card.value and card.label:
            out.append(
                f'<div class="card {kind}"><div class="n">{e(card.value)}</div>'
                f'<div class="l">{e(card.label)}</div></div>'
            )
        else:
            out.append(
                f'<div class="card"><div class="small">{e(card.value or card.label)}</div></div>'
            )
    return f'<div class="cards">{"".join(out)}</div>'


def block(x) -> str:
    """One block of the document model as HTML."""
    if isinstance(x, Paragraph):
        return (
            f"<p class='small muted'>{inline(x.content)}</p>"
            if x.note
            else f"<p>{inline(x.content)}</p>"
        )
    if isinstance(x, Table):
        return _table(x)
    if isinstance(x, Figure):
        return _figure(x)
    if isinstance(x, Callout):
        kind = {"bad": " bad", "good": " good"}.get(x.kind, "")
        return f'<div class="callout{kind}">{inline(x.content)}</div>'
    if isinstance(x, Code):
        label = f'<span class="eqlabel">{e(x.label)}</span>' if x.label else ""
        return f'<div class="eq">{label}<pre>{e(x.text)}</pre></div>'
    if isinstance(x, Math):
        label = f'<span class="eqlabel">{e(x.label)}</span>' if x.label else ""
        return f'<div class="eq">{label}<div class="math">{mathml(x.latex)}</div></div>'
    if isinstance(x, Bullets):
        return "<ul class='small'>" + "".join(f"<li>{inline(i)}</li>" for i in x.items) + "</ul>"
    if isinstance(x, Cards):
        return _cards(x)
    if isinstance(x, Subsection):
        body = "".join(block(b) for b in x.blocks)
        if x.collapsible is None:
            return f"<h3>{inline(x.title)}</h3>{body}"
        opened = " open" if x.collapsible == "open" else ""
        return f"<details{opened}><summary>{inline(x.title)}</summary>{body}</details>"
    raise TypeError(f"block: expected a document block, got {type(x).__name__}")


def _section(s: Section) -> str:
    head = f'<h2 id="{e(s.id)}">{e(s.title)}</h2>' if s.title else ""
    return head + "".join(block(b) for b in s.blocks)


def html_table(title: str, rows: list[tuple[str, object]]) -> str:
    """A small two-column table (every text escaped): the ``_repr_html_`` of fodesign's
    objects in a notebook (Scenario, CheckResult, Campaign, Trajectory)."""
    cell = "style='text-align:left'"
    body = "".join(f"<tr><th {cell}>{e(k)}</th><td {cell}>{e(v)}</td></tr>" for k, v in rows)
    return f"<table><caption {cell}><b>{e(title)}</b></caption>{body}</table>"


def render_html(doc: Document) -> str:
    """The whole document as one HTML page (string)."""
    nav = "".join(f'<a href="#{e(s.id)}">{e(s.toc)}</a>' for s in doc.sections if s.toc)
    lead = [s for s in doc.sections if not s.title]
    rest = [s for s in doc.sections if s.title]
    header = ('<header class="top"><div class="inner">'
              f"<h1>{e(doc.title)}</h1>" + "".join(f"<p>{inline(r)}</p>" for r in doc.header)
              + "</div></header>")  # fmt: skip
    body = ("".join(_section(s) for s in lead) + f'<nav class="toc">{nav}</nav>'
            + "".join(_section(s) for s in rest)
            + (f"<footer>{inline(doc.footer)}</footer>" if doc.footer else ""))  # fmt: skip
    return ("<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">"
            "<meta name=\"viewport\" content=\"width=device-width, initial-scale=1\">"
            f"<title>{e(doc.title)}</title><style>{CSS}</style></head>"
            f"<body>{header}<main>{body}</main></body></html>\n")  # fmt: skip
