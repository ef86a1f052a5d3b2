"""fodesign.compare.stats: the paired test reproduces scipy's published reference case, a
blow-up ranks worst, the effect equals its closed form, the median interval covers."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from scipy.stats import wilcoxon

from fodesign.compare.stats import blowup_fill, median_interval, paired_test, rank_biserial, summary

ROOT = Path(__file__).resolve().parents[2]
#: scipy.stats.wilcoxon's docstring example (Wilcoxon 1945 via Conover): the height differences
#: of cross- and self-fertilised corn, with its published exact two-sided p-value and statistic.
CORN = [6, 8, 14, 16, 23, 24, 28, 29, 41, -48, 49, 56, 60, -67, 75]
CORN_P, CORN_T = 0.041259765625, 24.0


def _exact_two_sided(n: int, t: int) -> float:
    """2 P(T+ <= t) under H0 for n untied non-zero differences, by counting sign patterns."""
    counts = np.zeros(n * (n + 1) // 2 + 1)
    counts[0] = 1.0
    for r in range(1, n + 1):  # each rank r is positive or not: shift-and-add
        counts[r:] = counts[r:] + counts[:-r].copy()
    return min(1.0, 2.0 * counts[: t + 1].sum() / 2.0**n)


def test_paired_test_reproduces_scipys_reference_p_value():
    base = 100 + np.arange(15)  # integers: a - b is exactly CORN (no round-off ties)
    a, b = base + np.array(CORN), base
    worse = paired_test(a, b, blowup_a=[False] * 15, blowup_b=[False] * 15)
    assert worse.p_value == pytest.approx(CORN_P, rel=1e-12)
    assert worse.p_value == pytest.approx(_exact_two_sided(15, 24), rel=1e-12)
    assert worse.statistic == CORN_T
    assert worse.verdict == "worse" and worse.n == 15  # a is higher: lower is better
    better = paired_test(b, a, blowup_a=None, blowup_b=None)
    assert better.p_value == pytest.approx(CORN_P, rel=1e-12)
    assert better.verdict == "outperforms" and better.effect == -worse.effect
    strict = paired_test(b, a, blowup_a=None, blowup_b=None, alpha=0.01)
    assert strict.verdict == "no significant difference"  # 0.041 is not significant at 1 %


def test_a_blow_up_ranks_worst_and_changes_the_verdict():
    rng = np.random.default_rng(3)
    b = rng.uniform(1.0, 2.0, 10)
    a = b - rng.uniform(0.01, 0.2, 10)  # a better on every seed
    none = [False] * 10
    clean = paired_test(a, b, blowup_a=none, blowup_b=none)
    assert clean.verdict == "outperforms" and clean.effect == 1.0
    assert clean.p_value == pytest.approx(2 / 2**10)
    blown = [False] * 10
    blown[4] = True
    a_nan = a.copy()
    a_nan[4] = np.nan
    res = paired_test(a_nan, b, blowup_a=blown, blowup_b=none)
    # the blown-up pair gets the largest rank, 10, against a: T+ = 10 of 55
    xa, xb, worst = blowup_fill(a_nan, b, blowup_a=blown, blowup_b=none)
    d = xa - xb
    assert worst > max(a.max(), b.max()) and np.argmax(np.abs(d)) == 4 and d[4] > 0
    r, tp, tm = rank_biserial(d)
    assert (tp, tm) == (10.0, 45.0) and r == pytest.approx(35 / 55)
    assert res.verdict == "no significant difference"
    assert res.p_value == pytest.approx(_exact_two_sided(10, 10))
    assert res.blowups_a == 1 and res.n == 10 and res.n_finite == 9
    # dropping the blown-up seed instead would have kept "outperforms": it is not dropped
    keep = np.arange(10) != 4
    assert paired_test(a[keep], b[keep], blowup_a=None, blowup_b=None).verdict == (
        "outperforms")  # fmt: skip
    # a blow-up of b is a win of a; both blown up is a tie (dropped by zero_method="wilcox")
    win = paired_test(a, np.where(keep, b, np.nan), blowup_a=None, blowup_b=None)
    assert win.verdict == "outperforms" and win.effect == 1.0
    tie = paired_test(a_nan, np.where(keep, b, np.nan), blowup_a=None, blowup_b=None)
    assert tie.n_nonzero == 9 and tie.effect == 1.0
    # a value that never meets the band (+inf) is as bad as a blow-up
    a_inf = np.where(keep, a, np.inf)
    assert paired_test(a_inf, b, blowup_a=none, blowup_b=none).p_value == res.p_value


def test_rank_biserial_equals_its_closed_form():
    d = np.array([-1.0, 2.0, -4.0, 5.0, -0.5, -3.0])  # |d| ranks: 2, 3, 5, 6, 1, 4
    a = 10.0 + d
    res = paired_test(a, np.full(6, 10.0), blowup_a=None, blowup_b=None)
    t_plus, s = 3 + 6, 21  # by hand; S = n (n + 1) / 2
    assert res.effect == pytest.approx(1 - 2 * t_plus / s) == pytest.approx(1 / 7)
    scipy_t_plus = wilcoxon(d, alternative="greater").statistic  # T+ by another path
    assert res.effect == pytest.approx(1 - 2 * scipy_t_plus / s)
    assert res.effect_name == "rank-biserial"
    walsh = sorted((d[i] + d[j]) / 2 for i in range(6) for j in range(i, 6))
    assert res.median_difference == pytest.approx(np.median(walsh))
    assert res.verdict == "no significant difference"


def test_summary_interval_contains_the_median_is_reproducible_and_covers():
    rng = np.random.default_rng(11)
    x = rng.exponential(size=25).tolist()
    blow = [False] * 25
    blow[3] = blow[17] = True
    s = summary(x, blowup=blow)
    kept = np.delete(np.asarray(x), [3, 17])
    assert s.n == 23 and s.blowup_rate == pytest.approx(2 / 25)
    assert s.median == pytest.approx(np.median(kept)) and s.mean == pytest.approx(
        kept.mean())  # fmt: skip
    lo, hi = s.interval
    assert lo <= s.median <= hi and s.coverage >= 0.95
    perm = rng.permutation(25)
    again = summary([x[i] for i in perm], blowup=[blow[i] for i in perm])
    assert summary(x, blowup=blow) == s  # reproducible: no resampling seed at all
    assert again.interval == s.interval and again.median == s.median  # any order
    assert again.mean == pytest.approx(s.mean, rel=1e-14)
    # Conover's table: n = 10 gives [x_(2), x_(9)] at 95 % (coverage 1 - 22/1024)
    y = np.arange(10.0)
    assert median_interval(y) == ([1.0, 8.0], pytest.approx(1 - 22 / 1024))
    # coverage of the true median ln 2 of Exp(1), n = 20, over 2000 draws
    draws = rng.exponential(size=(2000, 20))
    hits = [median_interval(row)[0] for row in draws]
    cover = np.mean([a <= np.log(2) <= b for a, b in hits])
    assert 0.93 <= cover <= 0.99, cover


def test_summary_of_all_blow_ups_and_small_n():
    s = summary([None, None], blowup=None)
    assert s.n == 0 and s.blowup_rate == 1.0 and s.median is None
    small = summary([3.0, 1.0, 2.0], blowup=[False] * 3)
    assert small.interval == [1.0, 3.0] and small.coverage == pytest.approx(0.75)


def test_bad_input_names_the_field_and_unknown_keywords_are_rejected():
    with pytest.raises(ValueError, match="^b: expected 3 values"):
        paired_test([1, 2, 3], [1, 2], blowup_a=None, blowup_b=None)
    with pytest.raises(ValueError, match="^a: expected a number or \\+inf"):
        paired_test([1, np.nan], [1, 2], blowup_a=[False, False], blowup_b=None)
    with pytest.raises(ValueError, match="^blowup_b: expected 2 booleans"):
        paired_test([1, 2], [1, 2], blowup_a=None, blowup_b=[True])
    with pytest.raises(ValueError, match="^alpha: expected"):
        paired_test([1, 2], [1, 2], blowup_a=None, blowup_b=None, alpha=1.5)
    with pytest.raises(TypeError):
        paired_test([1, 2], [1, 2], blowup_a=None, blowup_b=None, zero_method="pratt")
    with pytest.raises(TypeError):
        summary([1.0], blowup=None, seed=1)
    tied = paired_test([1, 2], [1, 2], blowup_a=None, blowup_b=None)
    assert tied.p_value == 1.0 and tied.verdict == "no significant difference"


def test_import_is_light():
    code = ("import sys, fodesign.compare as c; assert 'scipy' not in sys.modules; "
            "c.summary; assert 'fodesign.compare.stats' in sys.modules")  # fmt: skip
    res = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True,
                         text=True, timeout=120)  # fmt: skip
    assert res.returncode == 0, res.stderr


def test_holm_against_hand_computed_values():
    from fodesign.compare.stats import holm

    # m = 4: sorted 0.01, 0.02, 0.03, 0.04 -> 4*0.01, max(., 3*0.02), max(., 2*0.03), 1*0.04
    assert holm([0.03, 0.01, 0.04, 0.02]) == pytest.approx([0.06, 0.04, 0.06, 0.06])
    # ties: 0.01, 0.01, 0.2 -> 0.03, max(0.03, 0.02) = 0.03, max(0.03, 0.2) = 0.2
    assert holm([0.01, 0.2, 0.01]) == pytest.approx([0.03, 0.2, 0.03])
    # p = 1 stays 1, and a large multiple is capped at 1
    assert holm([1.0, 0.5, 0.001]) == pytest.approx([1.0, 1.0, 0.003])
    # None (an undefined test) stays None and is not counted in m
    assert holm([None, 0.02, 0.03]) == pytest.approx([None, 0.04, 0.04])
    assert holm([]) == [] and holm([0.0]) == [0.0]
    with pytest.raises(ValueError, match=r"p_values\[1\]"):
        holm([0.1, 1.5])


def test_verdict_reads_the_adjusted_p_value():
    from fodesign.compare.stats import verdict

    assert verdict(0.04, 0.5) == "outperforms" and verdict(0.06, 0.5) == (
        "no significant difference")  # fmt: skip
    assert verdict(0.001, -0.3) == "worse" and verdict(None, 0.2) == "undefined"


def test_results_are_frozen_and_keep_their_json_records():
    import dataclasses

    s = summary([3.0, 1.0, 2.0], blowup=None)
    t = paired_test([1.0, 2.0, 3.0], [2.0, 3.0, 5.0], blowup_a=None, blowup_b=None)
    assert list(s.as_dict()) == ["mean", "median", "interval", "coverage", "confidence", "n",
                                 "n_total", "blowup_rate", "interval_method"]  # fmt: skip
    assert list(t.as_dict())[:3] == ["p_value", "statistic", "effect"] and len(t.as_dict()) == 15
    assert t.as_dict()["verdict"] == t.verdict and s.as_dict()["median"] == s.median == 2.0
    with pytest.raises(dataclasses.FrozenInstanceError):
        t.verdict = "outperforms"  # type: ignore[misc]
