"""A document as Markdown (figures linked from ``figures/``, equations as ``$$`` blocks).

A thin renderer: it walks a :class:`fodesign.document.Document`, like
:mod:`fodesign.document.html`, and knows nothing about claims, checks, scenarios or campaigns.
A table's folded rows are listed below it, one item per row.
"""

from __future__ import annotations

from fodesign.document.model import (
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

_MARK = {"b": "**", "verdict": "**", "i": "*", "code": "`", "cid": "`"}


def _span(s: Span, *, in_table: bool) -> str:
    if s.style == "br":
        return "<br>" if in_table else "  \n"
    mark = _MARK.get(s.style, "")
    if not s.text:
        return "—" if s.style == "verdict" else ""
    return f"{mark}{s.text}{mark}"


def inline(content: Rich, *, in_table: bool = False) -> str:
    """Rich text as Markdown."""
    return "".join(p if isinstance(p, str) else _span(p, in_table=in_table) for p in content)


def _cell(c: Rich) -> str:
    return inline(c, in_table=True).replace("|", "\\|").replace("\n", " ")


def _table(t: Table) -> str:
    out = [f"{inline(t.caption)}\n"] if t.caption else []
    out += [
        "| " + " | ".join(_cell(h) for h in t.head) + " |",
        "|" + "|".join("---:" if k in t.numeric else "---" for k in range(len(t.head))) + "|",
    ]
    out += ["| " + " | ".join(_cell(c) for c in r) + " |" for r in t.rows]
    text = "\n".join(out) + "\n"
    if t.folded:  # the folded details below the table, one item per row
        text += "\n" + "".join(f"- {inline(r[0])}: {inline(f)}\n"
                               for r, f in zip(t.rows, t.folded, strict=True))  # fmt: skip
    return text


def block(x, level: int = 3) -> str:
    """One block of the document model as Markdown."""
    if isinstance(x, Paragraph):
        return inline(x.content) + "\n"
    if isinstance(x, Table):
        return _table(x)
    if isinstance(x, Figure):
        return f"![{x.title}](figures/{x.stem}.png)\n\n*{x.title}.* {x.caption}\n"
    if isinstance(x, Callout):
        return "> " + inline(x.content).replace("\n", "\n> ") + "\n"
    if isinstance(x, Code):
        label = f"**{x.label}**\n\n" if x.label else ""
        return f"{label}```{x.language}\n{x.text}\n```\n"
    if isinstance(x, Math):
        label = f"**{x.label}**\n\n" if x.label else ""
        return f"{label}$$\n{x.latex}\n$$\n"
    if isinstance(x, Bullets):
        return "".join(f"- {inline(i)}\n" for i in x.items)
    if isinstance(x, Cards):
        return "".join(f"- **{c.value}** {c.label}\n" if c.value and c.label else
                       f"- {c.value or c.label}\n" for c in x.cards)  # fmt: skip
    if isinstance(x, Subsection):
        head = f"{'#' * level} {inline(x.title)}\n"
        return "\n".join([head, *(block(b, level + 1) for b in x.blocks)])
    raise TypeError(f"block: expected a document block, got {type(x).__name__}")


def _section(s: Section) -> str:
    parts = [f"## {s.title}\n"] if s.title else []
    return "\n".join(parts + [block(b) for b in s.blocks])


def render_markdown(doc: Document) -> str:
    """The whole document as Markdown (string)."""
    parts = [f"# {doc.title}\n", *(inline(r) + "\n" for r in doc.header)]
    parts += [_section(s) for s in doc.sections]
    if doc.footer:
        parts.append(inline(doc.footer) + "\n")
    return "\n".join(parts)
