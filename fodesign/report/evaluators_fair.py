"""Table 3 claims judged from a held-out fair comparison (issue 13), when the report has one.

``fair_comparison`` (metrics.json key of the same name, built by :mod:`fodesign.compare.fair`)
holds per-metric Wilcoxon signed-rank tests of the proposed controller against the *tuned*
baselines on evaluation seeds disjoint from the tuning seeds (:func:`fodesign.compare.stats.
paired_test`). Where it covers the scenario a claim is measured on:

- ``outperforms_baselines`` holds only where every compared metric's test says
  ``outperforms`` (Holm-adjusted p < alpha over the family of Table 3's four metrics x both
  baselines, proposed lower) against both tuned baselines; it is refuted where a
  baseline is significantly better (``worse``), and not reproduced where the difference is not
  significant (a tie: :data:`TIE_VERDICT`), with the numbers in the evidence;
- the Table 3 baseline rows (``pid_*``, ``type1_*``) read the tuned baseline's held-out median,
  a blow-up counted as +inf (so a baseline blowing up on half the seeds or more has an infinite
  median), against the paper's value by the usual level rule
  (:func:`fodesign.report.evaluators.at_most`).

A claim depending on a controller whose tuning did not converge (:attr:`fodesign.compare.result.
TunedArm.converged`: the stopping rule stopped it at its maximum budget, or the file is
provisional) is "not checkable" with :data:`NOT_CONVERGED` as its measurement (issue 21).

Elsewhere (no fair comparison, or a scenario it does not cover) the single-run evaluators of
:mod:`fodesign.report.evaluators` decide, as before.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import TYPE_CHECKING

import numpy as np

from fodesign.compare.fair import TABLE3_METRICS
from fodesign.compare.result import ComparisonTest, FairComparison
from fodesign.controller_names import BASELINES, PROPOSED
from fodesign.report import paper
from fodesign.report.evaluators import Outcome, _f, at_most
from fodesign.scenario.model import Scenario

if TYPE_CHECKING:  # pragma: no cover
    from fodesign.report.claims import ClaimInputs

#: The verdict of "outperforms" where a test finds no significant difference: a tie does not
#: beat the baseline, but it does not contradict the claim either (our runs do not show it).
TIE_VERDICT = "not reproduced"
#: A Table 3 metric without a column of its own in the fair comparison reads this one instead.
METRIC_FALLBACK = {"rmse": "rmse_after_transient"}
#: What a claim depending on a controller whose tuning did not converge measures (issue 21).
NOT_CONVERGED = "tuning not converged"
RULE = (
    "held-out evaluation seeds: Wilcoxon p < alpha, Holm-Bonferroni adjusted over the family of "
    "Table 3's four metrics x both tuned baselines, in the proposed method's favour on each (a "
    "blow-up ranks worst); not checkable unless every controller's tuning converged; without a "
    "fair comparison: proposed <= baseline on all four in one run (a blow-up counts as worse)"
)
BASELINE_RULE = "at most x1.1 (held-out median of the tuned baseline when a fair comparison ran)"


def as_float(v) -> float | None:
    """A sample as a float: None (a blow-up) stays None; metrics.json's "inf"/"nan" strings
    become floats."""
    return None if v is None else float(v)


def fair_of(inp: ClaimInputs, scenario: str) -> FairComparison | None:
    """The fair comparison when it covers ``scenario`` (else None: the old evaluators decide)."""
    fc = getattr(inp, "fair_comparison", None)
    if fc is None or scenario not in fc.scenarios:
        return None
    return fc


def _seeds_note(fc: FairComparison) -> str:
    ev, tu = fc.evaluation_seeds, fc.tuning_seeds
    return (f"held-out: {len(ev)} evaluation seeds disjoint from {len(tu)} tuning seeds, "
            f"horizon {_f(fc.horizon)} s")  # fmt: skip


def _test_text(t: ComparisonTest) -> str:
    return (f"{t.metric} {t.verdict} (p = {_f(t.p_value)}, p_holm = {_f(t.p_holm)}, "
            f"r = {_f(t.effect)}, Δ = {_f(t.median_difference)})")  # fmt: skip


def unconverged(fc: FairComparison, scenario: str, controllers) -> Outcome | None:
    """ "not checkable (tuning not converged)" when one of ``controllers`` did not converge."""
    per = fc.tuned.get(scenario, {})
    bad = [(c, per[c].result) for c in controllers if c in per and not per[c].converged]
    if not bad:
        return None
    why = "; ".join(
        f"{'proposed' if c == PROPOSED else paper.ROW_LABELS.get(c, c)}: "
        f"{'provisional file, ' if t.provenance is not None and t.provenance.provisional else ''}"
        f"stopped by {t.stop_reason} after {t.simulations} simulations"
        for c, t in bad
    )
    return Outcome(NOT_CONVERGED, "not checkable",
                   f"{_seeds_note(fc)}; not checkable ({NOT_CONVERGED}): {why}")  # fmt: skip


def fair_outperforms(sc: Scenario, inp: ClaimInputs, fc: FairComparison) -> Outcome:
    """``outperforms_baselines`` from the paired tests of the fair comparison on ``sc``."""
    stop = unconverged(fc, sc.name, (PROPOSED, *BASELINES))
    if stop is not None:
        return stop
    tests = [t for t in fc.tests if t.scenario == sc.name and t.controller == PROPOSED
             and t.metric in TABLE3_METRICS]  # fmt: skip
    parts, counts, verdicts = [], [], set()
    for ctrl in BASELINES:
        label = paper.ROW_LABELS[ctrl]
        mine = [t for t in tests if t.against == ctrl]
        if not mine:
            return Outcome(None, "not checkable", f"{_seeds_note(fc)}; no test against the tuned "
                           f"{label}")  # fmt: skip
        wins = sum(t.verdict == "outperforms" for t in mine)
        verdicts.update(t.verdict for t in mine)
        counts.append(f"{wins}/{len(mine)} vs tuned {label}")
        parts.append(f"vs tuned {label}: " + ", ".join(_test_text(t) for t in mine))
    alpha = next((t.alpha for t in tests if t.alpha is not None), fc.alpha)
    ev = (f"{_seeds_note(fc)}; Wilcoxon signed-rank, two-sided, alpha = {alpha:g} on "
          f"Holm-Bonferroni adjusted p over the {len(tests)} tests, effect = "
          f"matched-pairs rank-biserial (> 0: proposed lower), Δ = Hodges-Lehmann median "
          f"difference proposed − baseline; " + "; ".join(parts))  # fmt: skip
    if verdicts == {"outperforms"}:
        verdict = "holds"
    elif "worse" in verdicts:
        verdict = "refuted"
        ev += "; a tuned baseline is significantly better on at least one metric"
    elif verdicts - {"outperforms", "no significant difference"}:
        verdict = "not checkable"
        ev += "; a test is undefined (too few pairs with a value)"
    else:
        verdict = TIE_VERDICT
        ev += "; no significant difference on at least one metric (a tie is not a win)"
    return Outcome("; ".join(counts), verdict, ev)


def _samples_median(fc: FairComparison, scenario: str, ctrl: str, metric: str) -> float | None:
    """Median over every evaluation seed with a blow-up (null) counted as +inf."""
    vals = fc.samples.get(scenario, {}).get(ctrl, {}).get(metric)
    if not vals:
        return None
    return float(np.median([math.inf if v is None else as_float(v) for v in vals]))


def fair_baseline(
    ctrl: str, metric: str, claimed: float, fallback: Callable[[Scenario, ClaimInputs], Outcome]
) -> Callable[[Scenario, ClaimInputs], Outcome]:
    """A Table 3 baseline row from the tuned baseline's held-out median (else ``fallback``)."""
    label = paper.ROW_LABELS[ctrl]

    def evaluate(sc: Scenario, inp: ClaimInputs) -> Outcome:
        fc = fair_of(inp, sc.name)
        if fc is None:
            return fallback(sc, inp)
        stop = unconverged(fc, sc.name, (ctrl,))
        if stop is not None:
            return stop
        key = metric if metric in fc.metrics else METRIC_FALLBACK.get(metric, metric)
        row = next((r.summary for r in fc.table if r.scenario == sc.name
                    and r.controller == ctrl and r.metric == key), None)  # fmt: skip
        if row is None:
            return Outcome(None, "not checkable", f"{_seeds_note(fc)}; no {key} of the tuned "
                           f"{label}")  # fmt: skip
        med = _samples_median(fc, sc.name, ctrl, key)
        rate = float(row.blowup_rate)
        how = "over every evaluation seed, a blow-up counted as +inf"
        if med is None:  # no per-seed samples: the table's (non-blow-up) median
            med = math.inf if rate >= 0.5 else row.median
            how = "of the runs that did not blow up (no per-seed samples)"
        lo, hi = row.interval or (None, None)
        ev = (f"{_seeds_note(fc)}; tuned {label}, {key}"
              + (f" (the fair comparison's stand-in for {metric})" if key != metric else "")
              + f": median {_f(med)} {how}; non-blow-up median {_f(row.median)} "
              f"[95 % interval {_f(lo)}, {_f(hi)}], mean {_f(row.mean)}, blow-up rate "
              f"{rate:.0%}")  # fmt: skip
        if med is None or not math.isfinite(med):
            return Outcome(
                "inf" if med is not None else None,
                "not reproduced",
                ev + "; blows up or never meets the band on half the seeds or more",
            )
        return Outcome(med, "holds" if at_most(med, claimed) else "not reproduced", ev)

    return evaluate


def outperforms(sc: Scenario, inp: ClaimInputs) -> Outcome:
    """``outperforms_baselines``: from the fair comparison's tests where it covers ``sc``, else
    from the single runs (:func:`fodesign.report.evaluators.outperforms`)."""
    from fodesign.report.evaluators import outperforms as single_run

    fc = fair_of(inp, sc.name)
    return single_run(sc, inp) if fc is None else fair_outperforms(sc, inp, fc)
