"""Change list of derived scenarios, model equations and reproducibility sections."""

from __future__ import annotations

import json

from fodesign.document import BR, Math, Paragraph, Section, Subsection, Table, code, rich
from fodesign.report.fmt import seconds
from fodesign.report.sections.registry import SECTIONS


@SECTIONS.decorator("changes", display="Changes")
def changes(report) -> Section | None:
    """What a derived scenario (``report.derived_from``) changes, from its change markers."""
    if not report.changes:
        return None
    subs = []
    for name, ch in report.changes.items():
        base = ch["derived_from"]
        rows = []
        for row in ch["rows"]:
            vals: list = []
            for k, v in enumerate(row["values"]):
                vals += [BR] if k else []
                vals += [code(v["key"]), f": {json.dumps(v['base'])} → {json.dumps(v['derived'])}"]
            rows.append((tuple(vals), (row["text"],), (str(row["line"]),)))
        subs.append(Subsection((f"{name}, against {base}",), (
            Paragraph(rich("Parsed from the ", code("# repaired:"), f" comments of {name}'s "
                           f"file; the values are read from {base} and {name}."), note=True),
            Table(((f"key: {base} → {name}",), ("what and why (measured)",), ("line",)),
                  tuple(rows), frozenset({2})))))  # fmt: skip
    title = (
        f"The {next(iter(report.changes))} scenario: what changed and why"
        if len(report.changes) == 1
        else "Derived scenarios: what changed and why"
    )
    return Section("changes", title, tuple(subs))


@SECTIONS.decorator("equations", display="Equations")
def equations(report) -> Section:
    """The model equations of every scenario, rendered by sympy (LaTeX, shown as MathML)."""
    note = rich(
        "Rendered by sympy from the scenario (",
        code("fodesign.symbolic.latex_equations"),
        "), shown as MathML (report.md keeps the LaTeX); numbers in parentheses are the "
        "paper's equations.",
    )
    subs = tuple(
        Subsection(
            (f"{name}: {len(eqs)} equations",),
            tuple(Math(tex, label) for label, tex in eqs),
            "open" if k == 0 else "closed",
        )
        for k, (name, eqs) in enumerate(report.equations.items())
    )
    return Section("equations", "Model equations", (Paragraph(note, note=True), *subs))


@SECTIONS.decorator("repro", display="Reproducibility")
def repro(report) -> Section:
    """Command, hashes, versions, machine and wall time."""
    r = report.reproducibility
    rows = [
        (("command",), (code(r.get("command")),)),
        (("scenario hash",), (code(report.subject.hash),)),
    ]
    rows += [((f"companion hash ({c.name})",), (code(c.hash),)) for c in report.companions]
    rows += [
        (("versions",), (", ".join(f"{k} {v}" for k, v in r.get("versions", {}).items()),)),
        (("machine",), (", ".join(f"{k} {v}" for k, v in r.get("machine", {}).items()),)),
        (("started (UTC)",), (str(r.get("started")),)),
        (("wall time of the report",), (f"{seconds(r.get('wall_time'))} (the whole command: "
                                         "fair comparison, computation and figures, before "
                                         "writing)",)),
    ]  # fmt: skip
    return Section("repro", "Reproducibility", (Table((("",), ("",)), tuple(rows)),))
