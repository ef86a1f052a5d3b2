"""The "Fair comparison" section (issue 13): tuned baselines, held-out seeds, paired tests,
ablations of the adaptive law, the moving hull, per-seed distributions.

It renders ``report.fair_comparison`` (a :class:`~fodesign.compare.result.FairComparison`, built
by :mod:`fodesign.compare.fair`) and is omitted when the report has none. Statistics are those of
:mod:`fodesign.compare.stats`; the Table 3 claims it decides are
:mod:`fodesign.report.evaluators_fair`.
"""

from __future__ import annotations

from collections.abc import Mapping

from fodesign.compare import stats
from fodesign.compare.fair import GATE_ASIDE
from fodesign.compare.result import ComparisonTest, FairComparison, TableRow, TunedArm
from fodesign.controller_names import BASELINES, PROPOSED
from fodesign.document import (
    Callout,
    Paragraph,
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
from fodesign.report.figures.fair import SECTION_PREFIX, label
from fodesign.report.fmt import num, seconds
from fodesign.report.sections.registry import SECTIONS

_ORDER = (PROPOSED, *BASELINES)


def _verdict(v: str) -> Span | str:
    if v == "outperforms":
        return status(v, True)
    if v == "worse":
        return status(v, False)
    return muted(v)


def _interval(iv, coverage=None, confidence: float = 0.95) -> tuple:
    """``[lo, hi]``, with the attained coverage when it is below the stated level (small n)."""
    lo, hi = iv if iv else (None, None)
    low = coverage is not None and lo is not None and float(coverage) < confidence - 1e-12
    return (f"[{num(lo)}, {num(hi)}]", muted(f" coverage {float(coverage):.0%}") if low else "")


def _rate(x) -> str:
    return "—" if x is None else f"{float(x):.0%}"


def _rule(fc: FairComparison) -> str:
    r = fc.rule
    return (f"until the best-so-far objective improved by less than {100 * r.rtol:g} % over "
            f"the last {100 * r.window:g} % of the candidates (at least one simplex), after "
            f"at least {r.min_budget} and at most {r.max_budget} simulations (candidates × "
            f"tuning seeds); stopping at the maximum is “not converged”")  # fmt: skip


def _method(fc: FairComparison) -> list:
    tu, ev = list(fc.tuning_seeds), list(fc.evaluation_seeds)
    text = rich(
        b("Method."), " Every controller's free parameters (the baselines' gains and scalings, "
        "the proposed method's adaptation rates γ₃..γ₈ and sign slope; ε₁, ε₂ of (18) do not "
        "enter the simulated law) are tuned by the same optimiser on the same "
        "objective with the same stopping rule and limits, on tuning seeds only; every verdict "
        "below is computed on evaluation seeds never seen by the tuner. Objective: ",
        fc.objective or "—", ". Optimiser: ", fc.optimiser or "—", ". Stopping: ",
        _rule(fc), ". Seeds: ",
        f"{len(tu)} tuning, {len(ev)} evaluation. Horizon {num(fc.horizon)} s, step "
        f"h = {num(fc.step)} s", " (quick)" if fc.quick else "",
        f"; the comparison took {seconds(fc.wall_time_s)}." if fc.wall_time_s else ".",
    )  # fmt: skip
    stat = rich(
        "Statistics: per controller and metric, mean and median over the runs that did not blow "
        "up, with the ", stats.INTERVAL_METHOD, "; blow-ups as a rate. Paired test per metric: "
        "Wilcoxon signed-rank over the evaluation seeds (two-sided, zero_method = ",
        code(stats.ZERO_METHOD), "), a blow-up ranked worst (replaced by a value above every "
        "finite value of both arms; both blown up = a tie). Multiplicity: ", stats.HOLM,
        "; the families are Table 3's four metrics × both baselines (the claim "
        "outperforms_baselines), the other metrics × both baselines, and the metrics of each "
        "ablation. “outperforms” needs p_holm < α and the proposed method lower. "
        "Effect: matched-pairs rank-biserial correlation r (> 0: the proposed method lower). Δ: ",
        stats.MEDIAN_DIFFERENCE, ". All metrics: lower is better.",
    )  # fmt: skip
    out = [Paragraph(text), Paragraph(stat, note=True)]
    common = sorted(set(tu) & set(ev))
    if common:
        out.append(Callout(rich(b("Tuning and evaluation seeds overlap: "),
                                ", ".join(map(str, common)), "."), "bad"))  # fmt: skip
    else:
        out.append(Paragraph(rich(status("tuning and evaluation seeds are disjoint", True),
                                  f": tuning {_seeds(tu)}; evaluation {_seeds(ev)}."),
                             note=True))  # fmt: skip
    return out


def _seeds(seeds: list) -> str:
    if len(seeds) > 12:
        return ", ".join(map(str, seeds[:10])) + f", … ({len(seeds)} in metrics.json)"
    return ", ".join(map(str, seeds)) or "—"


def _gains(g) -> str:
    if isinstance(g, dict):
        return "; ".join(f"{k} = {num(v)}" for k, v in g.items())
    return num(g)


def _state(arm: TunedArm) -> str:
    t = arm.result
    if t.provenance is not None and t.provenance.provisional:
        return "provisional (not converged)"
    if t.converged is True:
        return "converged"
    return f"not converged ({t.stop_reason or 'unknown'})"


def _sources(per: Mapping[str, TunedArm]) -> list:
    """ "tuned gains from <file>, made by <command>" per controller (issue 21)."""
    out = []
    for ctrl in sorted(per, key=lambda c: (_ORDER + (c,)).index(c)):
        arm = per[ctrl]
        t, prov = arm.result, arm.result.provenance
        how = {"shipped": "shipped", "tuned": "tuned in this run"}.get(arm.source, "reused")
        made = None if prov is None else prov.command
        sha = None if prov is None else prov.formulation_sha256
        out.append(Paragraph(rich(label(ctrl), f" ({how}): tuned gains from ",
                                  code(arm.file or "—"), ", made by ",
                                  code(made) if made else "an unrecorded command",
                                  f"; formulation {str(sha)[:12]}, {_state(arm)}"
                                  + (", blows up on tuning seeds "
                                     + ", ".join(map(str, t.blowups_on_tuning_seeds))
                                     if t.blowups_on_tuning_seeds else "")
                                  + "."), note=True))  # fmt: skip
    return out


def _tuned(fc: FairComparison, sc: str) -> list:
    per = fc.tuned.get(sc, {})
    if not per:
        return [Paragraph(("No tuned gains recorded for this scenario.",), note=True)]
    rows = []
    for ctrl in sorted(per, key=lambda c: (_ORDER + (c,)).index(c)):
        arm = per[ctrl]
        t, st = arm.result, _state(arm)
        rows.append(((label(ctrl),), (_gains(t.variant),),
                     (f"{num(t.objective_initial)} → {num(t.objective_final)}",),
                     (num(t.candidates),), (num(t.simulations),), (str(len(t.tuning_seeds)),),
                     (status(st, True) if st == "converged" else status(st, False),),
                     (code(arm.file) if arm.file else "—",)))  # fmt: skip
    return [
        Table(
            (
                ("controller",),
                ("tuned gains",),
                ("objective initial → final",),
                ("candidates",),
                ("simulations",),
                ("tuning seeds",),
                ("tuning",),
                ("tune file",),
            ),
            tuple(rows),
            frozenset({3, 4, 5}),
            ("Tuned parameters (the file each row cites holds them)",),
        ),
        *_sources(per),
    ]


def _sort_key(fc: FairComparison, metric: str, controller: str) -> tuple:
    metrics = fc.metrics
    return (metrics.index(metric) if metric in metrics else len(metrics),
            _ORDER.index(controller) if controller in _ORDER else len(_ORDER))  # fmt: skip


def _table(fc: FairComparison, sc: str) -> Table:
    rows: list[TableRow] = sorted((r for r in fc.table if r.scenario == sc),
                                  key=lambda r: _sort_key(fc, r.metric, r.controller))  # fmt: skip
    out = tuple(
        (
            (r.metric,),
            (label(r.controller),),
            (num(r.summary.mean),),
            (num(r.summary.median),),
            _interval(r.summary.interval, r.summary.coverage),
            (str(r.summary.n),),
            (_rate(r.summary.blowup_rate),),
        )
        for r in rows
    )
    return Table(
        (
            ("metric",),
            ("controller",),
            ("mean",),
            ("median",),
            ("95 % interval",),
            ("n",),
            ("blow-up rate",),
        ),
        out,
        frozenset({2, 3, 4, 5, 6}),
        ("Held-out evaluation: per controller and metric (runs without blow-up)",),
    )


def _test_rows(tests: list[ComparisonTest], fc: FairComparison) -> tuple:
    tests = sorted(tests, key=lambda t: _sort_key(fc, t.metric, t.against))
    return tuple(((t.metric,), (label(t.against),), (num(t.p_value),), (num(t.p_holm),),
                  (muted(t.family.split(":")[0]),), (num(t.effect),),
                  (num(t.median_difference),), (_verdict(t.verdict),), (str(t.n),))
                 for t in tests)  # fmt: skip


def _tests(fc: FairComparison, sc: str) -> Table:
    tests = [t for t in fc.tests if t.scenario == sc]
    return Table((("metric",), ("proposed vs",), ("p (Wilcoxon)",), ("p_holm",), ("family",),
                  ("effect r",), ("Δ median",), ("verdict (p_holm)",), ("n",)),
                 _test_rows(tests, fc), frozenset({2, 3, 5, 6, 8}),
                 ("Paired tests, proposed against each tuned baseline",))  # fmt: skip


def _stability(fc: FairComparison) -> list:
    st = fc.stability  # benchmarks/fair_stability.py's own record
    if not st:
        return [Paragraph(rich(b("Verdict stability: "), "not measured for these tune files "
                               "(python benchmarks/fair_stability.py measures it)."),
                          note=True)]  # fmt: skip
    aside = st.get("gate_aside") or {}
    # a fixed 2B is not "converged" by the stopping rule, so the claim itself is "not
    # checkable" there; what its tests say is the gate-aside verdict, stated first
    changed = [c for c in st.get("changed") or []
               if not (aside and str(c.get("what", "")).endswith(": outperforms_baselines"))
               and GATE_ASIDE not in str(c.get("what", ""))]  # fmt: skip
    head = ""
    if aside:
        head = ("outperforms_baselines read from its tests (the claim itself needs converged "
                "tuning, which a fixed 2B is not): " + "; ".join(
                    f"{sc} {v.get('at_b')} → {v.get('at_2b')}" for sc, v in aside.items())
                + ". ")  # fmt: skip
    what = ("no other verdict changes" if not changed else f"{len(changed)} other verdicts "
            "change: " + "; ".join(f"{c.get('what')}: {c.get('at_b')} → {c.get('at_2b')}"
                                   for c in changed))  # fmt: skip
    return [Paragraph(rich(b("Verdict stability"), f" ({st.get('how', 'B vs 2B')}): ", head,
                           what, f" ({st.get('compared', '?')} verdicts compared)."),
                      note=True)]  # fmt: skip


def _solver(fc: FairComparison) -> list:
    """The verdicts that move between two solver paths (the shipped record of
    ``benchmarks/bench_fair.py --ship``, measured on these tune files)."""
    rec = fc.solver_sensitivity
    if not rec:
        return [Paragraph(rich(b("Solver sensitivity: "), "not measured for these tune files "
                               "(python benchmarks/bench_fair.py --ship measures it)."),
                          note=True)]  # fmt: skip
    changed = list(rec["changed"])
    paths = " against ".join(rec["paths"])
    what = ("no verdict changes" if not changed else f"{len(changed)} of {rec['compared']} "
            "Holm-adjusted verdicts change: " + "; ".join(
                f"{c['what']}: {c['at_first']} → {c['at_second']}" for c in changed))  # fmt: skip
    return [Paragraph(rich(b("Solver sensitivity"), f" ({paths}, on "
                           f"{', '.join(rec['scenarios'])}): ", what,
                           f" (measured by {rec['command']})", "." if not changed else
                           ": a verdict listed here depends on the solver, not only on the "
                           "problem (python benchmarks/solver_divergence.py shows two paths "
                           "drifting apart on one seed)."),
                      note=True)]  # fmt: skip


def _arm(t: ComparisonTest | None) -> tuple:
    """A test's verdict naming its first arm (``full: outperforms``): the orientation is data."""
    if t is None:
        return ("—",)
    return (f"{label(t.controller)}: ", _verdict(t.verdict))


def _ablations(fc: FairComparison, sc: str) -> list:
    abl = [a for a in fc.ablations if a.scenario == sc]
    if not abl:
        return []
    rows = []
    for a in abl:
        tests = {t.metric: t for t in a.tests}
        for k, (m, s) in enumerate(a.metrics.items()):
            t = tests.get(m)
            rows.append(((b(a.variant) if k == 0 else "",),
                         (a.description if k == 0 else "",), (m,),
                         (num(s.median),), _interval(s.interval, s.coverage),
                         (_rate(s.blowup_rate),), (num(None if t is None else t.p_value),),
                         (num(None if t is None else t.p_holm),),
                         (num(None if t is None else t.effect),), _arm(t)))  # fmt: skip
    table = Table((("variant",), ("what changes",), ("metric",), ("median",), ("95 % interval",),
                   ("blow-up rate",), ("p",), ("p_holm",), ("effect r",),
                   ("verdict of the full law",)),
                  tuple(rows), frozenset({3, 4, 5, 6, 7, 8}),
                  ("Ablations inside the same adaptive law, on the same seeds, each tested "
                   "against the full law (the cell names the arm the verdict is about: "
                   "full: outperforms = the part the variant removes or changes measurably "
                   "helps; effect r > 0: that arm lower)",))  # fmt: skip
    return [Subsection(("Ablations",), (table,), collapsible="open")]


def _it2(fc: FairComparison, sc: str) -> list:
    v = fc.it2_verdict.get(sc)
    if v is None:
        return []
    return [Callout(rich(b("Does the IT2 part help?"), " ", b(v.verdict), ". ", v.detail),
                    "warn")]  # fmt: skip


def _leaders(fc: FairComparison, sc: str) -> list:
    ls = fc.leader_speed.get(sc)
    if ls is None:
        return []
    a, z = ls.window
    return [Paragraph((f"Leaders over the measuring window [{num(a)}, {num(z)}] s: speed min "
                       f"{num(ls.speed_min)}, mean {num(ls.speed_mean)} per s, "
                       f"hull displacement {num(ls.displacement)}.",))]  # fmt: skip


def _claims(report, sc: str) -> list:
    claims = [c for c in getattr(report, "claims", ()) if c.id == "outperforms_baselines"]
    o = claims[0].on(sc) if claims else None
    if o is None:
        return []
    return [Paragraph(rich("Claim ", code("outperforms_baselines"), " on this scenario: ",
                           Span(o.verdict, "verdict"), f" ({o.measured})."))]  # fmt: skip


@SECTIONS.decorator("fair", display="Fair comparison")
def fair(report) -> Section | None:
    """Tuned gains, held-out table, paired tests, ablations, IT2 verdict, distributions."""
    fc: FairComparison | None = getattr(report, "fair_comparison", None)
    if fc is None:
        return None
    subs = []
    for sc in fc.scenarios:
        figs = tuple(f for sec, f in getattr(report, "figures", ()) if sec == SECTION_PREFIX + sc)
        blocks = [*_leaders(fc, sc), *_tuned(fc, sc), _table(fc, sc), _tests(fc, sc),
                  *_claims(report, sc), *_ablations(fc, sc), *_it2(fc, sc), *figs]  # fmt: skip
        subs.append(Subsection((sc,), tuple(blocks)))
    return Section("fair", "Fair comparison: tuned baselines, held-out seeds, ablations",
                   (*_method(fc), *_stability(fc), *_solver(fc), *subs))  # fmt: skip
