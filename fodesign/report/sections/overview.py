"""Summary, claims and scenario sections."""

from __future__ import annotations

from fodesign.controller_names import PROPOSED
from fodesign.document import (
    BR,
    Callout,
    Card,
    Cards,
    Paragraph,
    Section,
    Span,
    Subsection,
    Table,
    b,
    muted,
    rich,
)
from fodesign.report.evaluators_theory import ACTUATOR_LIMIT
from fodesign.report.fmt import paper_value, verdict_counts, with_unit
from fodesign.report.sections.registry import SECTIONS


def _cards(report) -> Cards:
    subj = report.subject.name
    cards = [
        Card(str(n), f"{v} ({subj})", v)
        for v, n in verdict_counts(c.verdict for c in report.claims).items()
    ]
    for comp in report.companions:
        counts = verdict_counts(o.verdict for c in report.claims if (o := c.on(comp.name)))
        text = ", ".join(f"{n} {v}" for v, n in counts.items() if n)
        cards.append(Card(f"on {comp.name}: {text}", ""))
    for name, chk in report.checks.items():
        v = chk.verdict
        gains = [f.conditions.beta for f in chk.followers if f.conditions is not None]
        big = max(gains, default=0.0)
        text = f"{len(v.failures)} failures" if not v.ok else "certificates pass"
        if v.ok and big > ACTUATOR_LIMIT:  # never "all hold" beside gains no actuator gives
            text += f"; ideal gains (18) up to {big:.2g}, beyond any actuator"
        cards.append(Card(text, f"check {name}", "ok" if v.ok else "fail"))
    done = sum(r.record["completed"] for r in report.runs)
    cards.append(Card(f"{done}/{len(report.runs)}", "runs completed"))
    return Cards(tuple(cards))


def banner(report) -> Callout | None:
    """The modified-problem banner: every report not on the paper's own example opens with it,
    listing the changes (``metrics.json`` ``framing``)."""
    fr = report.metrics.get("framing") or {}
    if fr.get("paper_example", True):
        return None
    txt = rich(
        b("Modified problem."),
        f" This report's verdicts concern {report.subject.name}, "
        "not the paper's own example; changed: ",
        ", ".join(fr.get("changes", [])),
        ".",
    )
    if fr.get("static_hull"):
        w = fr.get("leader_window") or [0, 0]
        txt = rich(txt, f" The leaders' hull is static on [{w[0]:g}, {w[1]:g}] s (max leader "
                   f"speed {fr['leader_speed_max']:.2g}/s): containment there is of a fixed "
                   "set, not tracking.")  # fmt: skip
    return Callout(txt, "bad")


def _callouts(report) -> list[Callout]:
    subj = report.subject.name
    blown = [r for r in report.runs if r.spec.scenario is report.subject
             and r.spec.controller == PROPOSED and not r.record["completed"]]  # fmt: skip
    out = []
    if blown:
        r = blown[0]
        txt = rich(
            "The faithful ",
            b(subj),
            f" scenario blows up: {r.record['blowup']['message']}"
            f" (proposed controller, {'with' if r.spec.faults else 'without'} faults).",
        )
        if report.companions:
            names = ", ".join(c.name for c in report.companions)
            txt = rich(txt, " Every simulation is therefore also run on ", b(names),
                       " (declared as companion in the scenario's data; a modified problem, "
                       "whose verdicts concern that problem, not the paper's: see the change "
                       "list), "
                       "and every scenario-dependent claim is measured on each: the claims table "
                       "has one column per scenario.")  # fmt: skip
        out.append(Callout(txt, "bad"))
    unreachable = [n for n, c in report.checks.items() if c.part.unreachable]
    for name in unreachable:
        chk = report.checks[name]
        out.append(Callout(rich(
            b(f"Assumption 1 fails on {name}: "),
            f"followers {', '.join(chk.part.unreachable)} are reached from no leader; ",
            "not computable (Assumption 1 fails): ",
            ", ".join(n.item for n in chk.verdict.not_computable), "."), "bad"))  # fmt: skip
    if report.quick:
        out.append(
            Callout(
                (
                    "Quick mode: short horizons and few agents (a test build); the "
                    "numbers are not the full report's.",
                )
            )
        )
    return out


@SECTIONS.decorator("summary", display="Summary")
def summary(report) -> Section:
    """Verdict counts, check status, completed runs; blow-up and Assumption 1 call-outs."""
    head = banner(report)
    return Section("summary", None, (*((head,) if head else ()), _cards(report),
                                     *_callouts(report)))  # fmt: skip


_LEGEND = rich(
    Span("holds", "verdict"), " the measurement supports the claim · ",
    Span("refuted", "verdict"), " a certified bound or a concrete witness contradicts it · ",
    Span("not reproduced", "verdict"), " our runs do not show it (blow-up, or a worse value; "
    "simulation numbers depend on choices the paper leaves open, so they are never called "
    "refuted) · ", Span("not checkable", "verdict"), " nothing to measure it on, or the verdict "
    "moves with a choice (band 0.02/0.05/0.1, window, the unknown initial states), or a "
    "parameter of the scenario was tuned on that number. Performance numbers are read as "
    "levels attained: holds iff ours ≤ paper × 1.1 at every band and window stated. Metrics are "
    "taken on the solver's full grid; each claim's evidence states its window, band and rule.",
)  # fmt: skip


def _evidence(claim, subject: str, companions) -> tuple:
    """The claim in full, the evidence per scenario (one entry where they agree) and the rule:
    the text folded under the claim's line."""
    same = [c.name for c in companions if (o := claim.on(c.name)) is not None
            and o.evidence == claim.evidence]  # fmt: skip
    ev = rich(claim.claim, " ", muted(f"(§{claim.section})"), BR,
              b(", ".join([subject, *same]) + ":"), " ", claim.evidence)  # fmt: skip
    for c in companions:
        o = claim.on(c.name)
        if o is not None and c.name not in same:
            ev = rich(ev, BR, b(f"{c.name}:"), " ", o.evidence)
    return rich(ev, BR, muted(f"rule: {claim.rule}"))


@SECTIONS.decorator("claims", display="Claims")
def claims(report) -> Section:
    """Every claim of the paper, one line each (claim, paper, ours per scenario, verdicts),
    with its statement, evidence and rule folded under it."""
    subj, comps = report.subject.name, report.companions
    head = [("claim",), ("paper",), (f"measured ({subj})",), ("verdict",)]
    for c in comps:
        head += [(f"measured ({c.name})",), ("verdict",)]
    rows, folded = [], []
    for c in report.claims:
        row = [rich(Span(c.id, "cid"), " ", c.claim),
               (paper_value(c.paper, c.unit),), (with_unit(c.measured, c.unit),),
               (Span(c.verdict, "verdict"),)]  # fmt: skip
        for comp in comps:
            o = c.on(comp.name)
            row += (
                [(muted("same"),), (muted("—"),)]
                if o is None
                else [(with_unit(o.measured, c.unit),), (Span(o.verdict, "verdict"),)]
            )
        rows.append(tuple(row))
        folded.append(_evidence(c, subj, comps))
    kinds = ((0, "claim"), *((k, "verdict") for k in range(3, len(head), 2)))
    table = Table(tuple(head), tuple(rows), kind="claims", column_kinds=kinds,
                  folded=tuple(folded))  # fmt: skip
    note = Paragraph(
        rich(
            "One line per claim; open a claim (▸) for its statement in full, the "
            "evidence on each scenario and the rule of its verdict."
        ),
        note=True,
    )
    # the table first, so the first screen shows what was checked; the legend below it
    return Section("claims", "Claims of the paper", (note, table, Paragraph(_LEGEND, note=True)))


@SECTIONS.decorator("scenario", display="Scenario")
def scenario(report) -> Section:
    """The key facts of every scenario of the report."""
    subs = tuple(
        Subsection((name,), (Table((("",), ("",)), tuple(((k,), (v,)) for k, v in facts)),))
        for name, facts in report.facts.items()
    )
    return Section("scenario", "Scenario", subs)
