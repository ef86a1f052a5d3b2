"""The report's sections (one registry, :data:`SECTIONS`) and the document they make.

:func:`build_document` asks every registered section, in registration order, for its
:class:`~fodesign.document.Section` and returns the :class:`Document` that both
renderers walk.
"""

from __future__ import annotations

import importlib
from dataclasses import replace

from fodesign.document import Document, Section, b, rich
from fodesign.report.fmt import seconds
from fodesign.report.sections.registry import SECTIONS

#: The built-in section modules, imported in page order (each registers its sections).
_BUILTIN = ("overview", "certificates", "runs", "fair", "switching", "reference")
for _name in _BUILTIN:
    importlib.import_module(f"fodesign.report.sections.{_name}")

__all__ = ["SECTIONS", "build_document"]


def build_document(report) -> Document:
    """The report as one document model (sections in :data:`SECTIONS` order)."""
    sections: list[Section] = []
    for entry in SECTIONS.entries():
        sec = entry.value(report)
        if sec is not None:
            sections.append(replace(sec, id=entry.id, toc=entry.display if sec.title else ""))
    subj, rp = report.subject, report.reproducibility
    comps = ", ".join(c.name for c in report.companions)
    header = (
        rich(subj.description),
        rich("Hu & Niazi, fault-tolerant containment control of fractional-order multi-agent "
             "systems", [" · companion ", b(comps)] if comps else None,
             f" · generated {rp.get('started')} · computed in {seconds(rp.get('wall_time'))}"),
    )  # fmt: skip
    footer = rich(f"fodesign {rp.get('versions', {}).get('fodesign')} · metrics.json carries "
                  "every number of this page.")  # fmt: skip
    return Document(title=f"fodesign verification report — {subj.name}", header=header,
                    sections=tuple(sections), footer=footer)  # fmt: skip
