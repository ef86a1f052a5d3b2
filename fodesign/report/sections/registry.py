"""The section registry: one entry per report section, in page order.

An entry's value builds the section from a :class:`fodesign.report.build.Report` (or returns
None when the section does not apply); its display name is the label in the table of contents.
A new section is one registration::

    @SECTIONS.decorator("sensitivity", display="Sensitivity")
    def sensitivity(report):
        return Section("sensitivity", "Sensitivity", (Paragraph(("...",)),))

and appears in both report.html and report.md.
"""

from __future__ import annotations

from collections.abc import Callable

from fodesign.document import Section
from fodesign.registry import Registry

SectionBuilder = Callable[[object], Section | None]

#: Report sections, in page order.
SECTIONS: Registry[SectionBuilder] = Registry("report section", "section")
