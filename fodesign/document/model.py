"""The document model: a page as frozen dataclasses, rendered by two thin renderers.

A :class:`Document` is a title and a list of :class:`Section` objects; a section holds blocks
(:class:`Paragraph`, :class:`Table`, :class:`Figure`, :class:`Callout`, :class:`Code`,
:class:`Math`, :class:`Bullets`, :class:`Cards`, :class:`Subsection`). Text inside a block is
*rich*: a tuple of plain strings and :class:`Span` objects with a style (bold, code, a
verdict, ok/fail...). :mod:`fodesign.document.html` and :mod:`fodesign.document.markdown` each
walk this model and know nothing about claims, checks, scenarios or campaigns, so a section
written once (e.g. in :mod:`fodesign.report.sections`) appears in both.
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass, field

#: Inline styles a renderer must know: emphasis, code, the claim id anchor, a verdict pill,
#: status colours, de-emphasis, a line break.
STYLES = ("b", "i", "code", "cid", "verdict", "ok", "fail", "blow", "muted", "small", "br")

#: The verdict words a ``verdict`` span or a card may carry, with their style class (in the
#: order counts are shown); any other word is styled as the last.
VERDICT_CLASS = {"holds": "holds", "refuted": "refuted", "not reproduced": "notrep",
                 "not checkable": "notchk"}  # fmt: skip


@dataclass(frozen=True)
class Span:
    """Styled inline text; ``style`` is one of :data:`STYLES` (``br``: a line break)."""

    text: str
    style: str

    def __post_init__(self) -> None:
        if self.style not in STYLES:
            raise ValueError(f"style: expected one of {STYLES}, got {self.style!r}")


Inline = str | Span
Rich = tuple[Inline, ...]


def rich(*parts: Inline | Iterable[Inline] | None) -> Rich:
    """Flatten strings, spans and sequences of them into a :data:`Rich` tuple (None skipped)."""
    out: list[Inline] = []
    for p in parts:
        if p is None:
            continue
        if isinstance(p, str | Span):
            out.append(p)
        else:
            out.extend(rich(*p))
    return tuple(out)


def b(text: object) -> Span:
    return Span(str(text), "b")


def code(text: object) -> Span:
    return Span(str(text), "code")


def muted(text: object) -> Span:
    return Span(str(text), "muted")


def status(text: object, good: bool) -> Span:
    """``text`` coloured as a pass (``ok``) or a failure (``fail``)."""
    return Span(str(text), "ok" if good else "fail")


BR = Span("", "br")


@dataclass(frozen=True)
class Paragraph:
    """A paragraph; ``note`` paragraphs are small and de-emphasised (method notes, legends)."""

    content: Rich
    note: bool = False


@dataclass(frozen=True)
class Table:
    """Rows of rich cells under a header; ``numeric`` columns are right-aligned.

    ``kind`` is a hint for styling (``"claims"``); ``column_kinds`` maps a column to a CSS
    class (``"claim"``, ``"ev"``). ``folded``, when given, holds one rich text per row, shown
    folded under the row's first cell (HTML: ``<details>``, so the row stays one line until
    opened; Markdown: a list below the table, one item per row).
    """

    head: tuple[Rich, ...]
    rows: tuple[tuple[Rich, ...], ...]
    numeric: frozenset[int] = frozenset()
    caption: Rich = ()
    kind: str = ""
    column_kinds: tuple[tuple[int, str], ...] = ()
    folded: tuple[Rich, ...] = ()

    def __post_init__(self) -> None:
        if self.folded and len(self.folded) != len(self.rows):
            raise ValueError(f"folded: expected one entry per row ({len(self.rows)}), got "
                             f"{len(self.folded)}")  # fmt: skip


@dataclass(frozen=True)
class Figure:
    """A rendered figure (PNG and SVG bytes) with its title and caption."""

    stem: str
    title: str
    caption: str
    png: bytes = field(repr=False)
    svg: bytes = field(repr=False)


@dataclass(frozen=True)
class Callout:
    """A highlighted box: ``kind`` ``"warn"`` (default), ``"bad"`` or ``"good"``."""

    content: Rich
    kind: str = "warn"


@dataclass(frozen=True)
class Code:
    """Preformatted text (a matrix, a command); ``label`` is shown above it."""

    text: str
    language: str = ""
    label: str = ""


@dataclass(frozen=True)
class Math:
    """A displayed equation: math-mode LaTeX without delimiters (HTML: MathML; Markdown: a
    ``$$`` block); ``label`` is shown above it (e.g. the paper's equation number)."""

    latex: str
    label: str = ""


@dataclass(frozen=True)
class Bullets:
    """A bulleted list."""

    items: tuple[Rich, ...]


@dataclass(frozen=True)
class Card:
    """One summary number: ``value`` above ``label``; ``kind`` a verdict or ``ok``/``fail``."""

    value: str
    label: str
    kind: str = ""


@dataclass(frozen=True)
class Cards:
    """A row of summary cards (Markdown: one bold line each)."""

    cards: tuple[Card, ...]


@dataclass(frozen=True)
class Subsection:
    """A titled group of blocks; ``collapsible``: None (always shown), ``"open"``, ``"closed"``."""

    title: Rich
    blocks: tuple[Block, ...]
    collapsible: str | None = None


Block = Paragraph | Table | Figure | Callout | Code | Math | Bullets | Cards | Subsection


@dataclass(frozen=True)
class Section:
    """A top-level section: ``id`` (anchor), ``title`` (None: untitled, e.g. the summary),
    ``toc`` (the label in the table of contents; empty: not listed), its blocks."""

    id: str
    title: str | None
    blocks: tuple[Block, ...]
    toc: str = ""


@dataclass(frozen=True)
class Document:
    """A whole page: title, header lines, sections in order, footer."""

    title: str
    header: tuple[Rich, ...]
    sections: tuple[Section, ...]
    footer: Rich = ()
