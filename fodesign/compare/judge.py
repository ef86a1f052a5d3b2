"""Judging the fair comparison's rows: per-seed values, summaries and paired tests of
:mod:`fodesign.compare.stats`, Holm--Bonferroni within each family of tests behind one claim
(:func:`family_of`, issue 21), and the verdict on the IT2 basis (:func:`it2_verdict`)."""

from __future__ import annotations

import math

import numpy as np

from fodesign.compare.protocol import MIN_RELATIVE, PRIMARY, TABLE3_METRICS
from fodesign.compare.stats import Summary, holm, paired_test, summary, verdict

__all__ = ["families", "family_of", "it2_verdict", "per_seed", "samples", "summaries",
           "test_pair"]  # fmt: skip


def per_seed(rows, metric: str) -> tuple[list, list]:
    """``(values, blowup)`` in evaluation-seed order; an error row is a bug, not a result.

    A metric that is undefined because the run never entered the band (the overshoot of an
    error that never settles) is ``+inf``: worse than any value, like the settling time.
    """
    vals, blow = [], []
    for r in rows:
        if r["status"] == "error":
            raise RuntimeError(f"evaluation case {r['case']} failed: {r['message']}")
        b = r["status"] != "ok"
        v = r.get(metric)
        if not b and (v is None or math.isnan(float(v))) and _never_settled(r):
            v = math.inf
        vals.append(None if b or v is None or math.isnan(float(v)) else float(v))
        blow.append(b)
    return vals, blow


def samples(rows, metric: str) -> list:
    """Per-seed values for the figures: null = blow-up, ``"inf"`` = never in the band."""
    return ["inf" if v is not None and math.isinf(v) else v for v in per_seed(rows, metric)[0]]


def _never_settled(row: dict) -> bool:
    s = row.get("settling_time")
    return s is not None and math.isinf(float(s))


def test_pair(a_rows, b_rows, metric: str) -> dict:
    """Paired test of a against b on ``metric``, pairs where a value is undefined dropped."""
    a, ba = per_seed(a_rows, metric)
    b, bb = per_seed(b_rows, metric)
    keep = [i for i in range(len(a)) if (a[i] is not None or ba[i])
            and (b[i] is not None or bb[i])]  # fmt: skip
    if len(keep) < 2:
        return {"metric": metric, "p_value": None, "effect": None, "verdict": "undefined",
                "n": len(keep)}  # fmt: skip
    res = paired_test([a[i] for i in keep], [b[i] for i in keep],
                      blowup_a=[ba[i] for i in keep], blowup_b=[bb[i] for i in keep])  # fmt: skip
    ref = [b[i] for i in keep if b[i] is not None and math.isfinite(b[i])]
    hl, med = res.median_difference, float(np.median(ref)) if ref else None
    rel = hl / abs(med) if hl is not None and med not in (None, 0.0) else None
    return {"metric": metric, **res.as_dict(), "relative_difference": rel}


def summaries(rows, metrics) -> dict[str, Summary]:
    """``{metric: Summary}`` of one arm's rows (:func:`~fodesign.compare.stats.summary`)."""
    out = {}
    for m in metrics:
        vals, blow = per_seed(rows, m)
        defined = [v is not None or b for v, b in zip(vals, blow, strict=True)]
        out[m] = summary(
            [v for v, d in zip(vals, defined, strict=True) if d],
            blowup=[b for b, d in zip(blow, defined, strict=True) if d],
        )
    return out


def _material(t: dict) -> bool:
    """A significant difference that is also at least :data:`MIN_RELATIVE` of the median."""
    r = t.get("relative_difference")
    return r is not None and abs(r) >= MIN_RELATIVE


def it2_verdict(tests: list[dict]) -> dict:
    """Does the IT2 basis measurably help? From the full law's tests against the type-1 basis
    and no-fuzzy variants on :data:`PRIMARY` metrics: "measurably" means significant (p < 0.05)
    *and* a Hodges--Lehmann difference of at least :data:`MIN_RELATIVE` of the variant's median
    (a consistent 1e-5 difference is significant on 10 seeds but helps nobody)."""
    rel = [t for t in tests if t["against"] in ("type1_basis", "no_fuzzy")
           and t["metric"] in PRIMARY]  # fmt: skip
    better = [t for t in rel if t["verdict"] == "outperforms" and _material(t)]
    worse = [t for t in rel if t["verdict"] == "worse" and _material(t)]

    def size(t: dict) -> str:
        r = t.get("relative_difference")
        return "" if r is None else f", difference {100 * r:+.2g} % of the variant's median"

    detail = "; ".join(f"{t['metric']} vs {t['against']}: p = {t['p_value']:.3g}, effect "
                       f"{t['effect']:+.2f}{size(t)} ({t['verdict']})"
                       for t in rel if t.get("p_value") is not None)  # fmt: skip
    if worse:
        verdict = "the IT2 term measurably hurts"
    elif any(t["against"] == "type1_basis" for t in better):
        verdict = "the IT2 basis measurably helps"
    elif better:
        verdict = "a fuzzy term helps, but IT2 is not measurably better than type-1"
    else:
        verdict = "no measurable benefit of the IT2 term"
    return {"verdict": verdict, "detail": detail}


def families(tests: list[dict], alpha: float) -> None:
    """Holm--Bonferroni within each ``family`` (in place): ``p_holm`` beside ``p_value``, the
    raw verdict kept as ``verdict_raw`` and ``verdict`` read from ``p_holm`` (issue 21)."""
    groups: dict[str, list[dict]] = {}
    for t in tests:
        groups.setdefault(t["family"], []).append(t)
    for members in groups.values():
        for t, adj in zip(members, holm([t.get("p_value") for t in members]), strict=True):
            t["p_holm"] = adj
            t["verdict_raw"] = t.get("verdict")
            t["verdict"] = "undefined" if adj is None else verdict(adj, t.get("effect"),
                                                                    alpha=alpha)  # fmt: skip


def family_of(test: dict) -> str:
    """The family of tests a test belongs to (one claim each): ``outperforms_baselines:<sc>``
    (Table 3's four metrics x the baselines), ``secondary:<sc>`` (the other metrics against the
    baselines, no claim), ``ablation:<sc>:<variant>`` (every metric of one ablation)."""
    sc, against = test["scenario"], test["against"]
    if test.get("controller") == "full":
        return f"ablation:{sc}:{against}"
    return f"{'outperforms_baselines' if test['metric'] in TABLE3_METRICS else 'secondary'}:{sc}"
