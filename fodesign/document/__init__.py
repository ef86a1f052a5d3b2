"""A small document model with two thin renderers (self-contained HTML and Markdown).

The foundation of every page fodesign writes: the report (:mod:`fodesign.report`) and the
campaign summary (:mod:`fodesign.sweep.summary`) build a :class:`Document` and hand it to
:func:`render_html` / :func:`render_markdown`, which know nothing about claims, checks,
scenarios or campaigns. It imports nothing of fodesign, so every layer may use it.

- :mod:`~fodesign.document.model`: sections and blocks (paragraphs, tables with folded
  per-row details, figures, call-outs, code, equations, bullets, cards, subsections);
- :mod:`~fodesign.document.html`: one HTML page, figures as data URIs, equations as MathML
  (no script, no external resource: it opens offline);
- :mod:`~fodesign.document.markdown`: Markdown, figures linked from ``figures/``.
"""

from __future__ import annotations

from fodesign.document.model import (
    BR,
    STYLES,
    Block,
    Bullets,
    Callout,
    Card,
    Cards,
    Code,
    Document,
    Figure,
    Inline,
    Math,
    Paragraph,
    Rich,
    Section,
    Span,
    Subsection,
    Table,
    b,
    code,
    muted,
    rich,
    status,
)


def render_html(doc: Document) -> str:
    """``doc`` as one self-contained HTML page (see :mod:`fodesign.document.html`)."""
    from fodesign.document.html import render_html as _render

    return _render(doc)


def render_markdown(doc: Document) -> str:
    """``doc`` as Markdown (see :mod:`fodesign.document.markdown`)."""
    from fodesign.document.markdown import render_markdown as _render

    return _render(doc)


__all__ = ["BR", "STYLES", "Block", "Bullets", "Callout", "Card", "Cards", "Code", "Document",
           "Figure", "Inline", "Math", "Paragraph", "Rich", "Section", "Span", "Subsection",
           "Table", "b", "code", "muted", "render_html", "render_markdown", "rich",
           "status"]  # fmt: skip
