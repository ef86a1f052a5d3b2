"""Statistics of a held-out comparison: per-controller summaries and paired tests (issue 13).

Plain functions over per-seed arrays (one value per evaluation seed, paired by seed across
controllers). Every metric is *lower is better* (RMSE, ITAE, settling time, overshoot,
rejection time, control effort of section 5.2 and Table 3). A run that blows up has no value;
it is passed as a mask (``blowup``) and:

- in :func:`summary` it is left out of mean, median and interval and reported as a rate;
- in :func:`paired_test` it counts as the **worst rank**: its value is replaced by
  ``W = hi + 2 max(hi - lo, |hi|, 1)`` (``hi``, ``lo``: the largest and smallest finite,
  non-blown-up value of that metric in *both* arms), so a pair with exactly one blow-up has a
  difference larger in magnitude than any pair without one, and the signed-rank test ranks it
  worst for the arm that blew up; both arms blown up gives ``W - W = 0``, a tie (dropped by
  ``zero_method="wilcox"``). A non-blown-up value of ``+inf`` (e.g. a settling time when the
  run never enters the band in the record) is replaced by the same ``W``.

Choices a reviewer would ask for, stated once:

- interval: the distribution-free order-statistic interval of the median,
  ``[x_(k), x_(n-k+1)]`` with the largest k whose binomial coverage
  ``1 - 2 P(Bin(n, 1/2) <= k - 1)`` is at least ``confidence`` (Conover 1999, section 3.2).
  Exact for any continuous distribution, deterministic (no resampling seed), and valid with
  ``+inf`` entries; for n <= 5 no such k exists at 95 % and ``[min, max]`` is returned with its
  (lower) attained coverage in ``coverage``;
- test: :func:`scipy.stats.wilcoxon` on ``d = a - b``, two-sided, ``zero_method="wilcox"``
  (zero differences dropped), ``method="auto"`` (scipy's rule: the exact null distribution for
  <= 50 differences without ties or zeros; with ties or zeros, exhaustive permutations for
  <= 13, else the normal approximation with the tie correction);
- effect: the matched-pairs rank-biserial correlation (Kerby 2014)
  ``r = (T- - T+) / (T+ + T-)`` over the non-zero differences, where ``T+``/``T-`` are the rank
  sums of the positive/negative ``d``: ``r > 0`` means a is lower (better), ``r = 1`` means a is
  lower in every untied pair;
- median_difference: the Hodges-Lehmann estimate of ``a - b`` (median of the Walsh averages
  ``(d_i + d_j) / 2``, i <= j) over the pairs where neither arm blew up or is infinite, in the
  metric's units (the replaced value ``W`` is a rank device, not a measurement).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

#: The verdicts of :func:`paired_test` ("a outperforms b" needs p < alpha and a lower).
VERDICTS = ("outperforms", "worse", "no significant difference")
EFFECT_NAME = "rank-biserial"
INTERVAL_METHOD = ("distribution-free order-statistic interval of the median (binomial "
                   "coverage >= the stated level; Conover 1999, 3.2)")  # fmt: skip
MEDIAN_DIFFERENCE = ("Hodges-Lehmann estimate of a - b (median of Walsh averages) over the "
                     "pairs with no blow-up")  # fmt: skip
ZERO_METHOD = "wilcox"


def _values(values, field: str) -> np.ndarray:
    """A 1-D float array (None -> nan)."""
    if np.ndim(values) != 1:
        raise ValueError(f"{field}: expected a 1-D sequence of numbers, got shape "
                         f"{np.shape(values)}")  # fmt: skip
    try:
        return np.array([np.nan if v is None else v for v in values], dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f"{field}: expected numbers or None, got {list(values)[:5]!r}") from None


def _mask(blowup, values: np.ndarray, field: str) -> np.ndarray:
    """The blow-up mask: given, or (None) the entries of ``values`` that are None/nan."""
    if blowup is None:
        return np.isnan(values)
    m = np.asarray(blowup)
    if m.shape != values.shape or not (m.dtype == bool or np.isin(m, (0, 1)).all()):
        raise ValueError(f"{field}: expected {values.size} booleans (one per seed), got "
                         f"{m.dtype} of shape {m.shape}")  # fmt: skip
    return m.astype(bool)


def _checked(values, blowup, field: str) -> tuple[np.ndarray, np.ndarray]:
    x = _values(values, field)
    m = _mask(blowup, x, f"blowup_{field}" if field in ("a", "b") else "blowup")
    bad = np.flatnonzero(~m & (np.isnan(x) | (x == -np.inf)))
    if bad.size:
        raise ValueError(f"{field}: expected a number or +inf where no blow-up is marked, got "
                         f"{x[bad[0]]} at index {int(bad[0])}")  # fmt: skip
    return x, m


def median_interval(x: np.ndarray, *, confidence: float = 0.95) -> tuple[list, float]:
    """Order-statistic interval ``[x_(k), x_(n-k+1)]`` of the median and its exact coverage.

    ``k`` is the largest rank with ``1 - 2 P(Bin(n, 1/2) <= k - 1) >= confidence``
    (distribution-free); when none exists (small n) ``k = 1`` and the coverage returned is the
    attained one, below ``confidence``.
    """
    s = np.sort(np.asarray(x, dtype=float))
    n = s.size
    if n == 0:
        return [None, None], 0.0

    def coverage(k: int) -> float:
        tail = sum(math.comb(n, j) for j in range(k)) / 2.0**n
        return 1.0 - 2.0 * tail

    k = 1
    while k + 1 <= (n + 1) // 2 and coverage(k + 1) >= confidence:
        k += 1
    return [float(s[k - 1]), float(s[n - k])], coverage(k)


@dataclass(frozen=True)
class Summary:
    """One arm's values of one metric over the evaluation seeds (:func:`summary`).

    ``mean``, ``median`` and ``interval`` ``[lo, hi]`` of the median (None when every run
    blew up) over the ``n`` runs that did not blow up of ``n_total``; ``coverage`` attained at
    the requested ``confidence``; ``blowup_rate``; ``interval_method`` (:data:`INTERVAL_METHOD`).
    """

    mean: float | None
    median: float | None
    interval: list | None
    coverage: float
    confidence: float
    n: int
    n_total: int
    blowup_rate: float
    interval_method: str = INTERVAL_METHOD

    def as_dict(self) -> dict:
        """The JSON record (a ``fair_comparison`` table row's numbers)."""
        return dataclasses.asdict(self)


@dataclass(frozen=True)
class PairedTest:
    """A paired test of arm a against arm b on one metric (:func:`paired_test`).

    ``p_value`` (two-sided), ``statistic`` (scipy's min(T+, T-)), ``effect`` (rank-biserial,
    > 0: a lower) and ``effect_name``, ``median_difference`` (Hodges-Lehmann of a - b over the
    pairs without blow-up, None without such pairs) and ``median_difference_name``,
    ``verdict`` (one of :data:`VERDICTS`), ``n`` pairs, ``n_nonzero``, ``n_finite`` (pairs in
    the median difference), ``blowups_a``, ``blowups_b``, ``alpha``, ``zero_method``,
    ``method``.
    """

    p_value: float
    statistic: float
    effect: float
    effect_name: str
    median_difference: float | None
    median_difference_name: str
    verdict: str
    n: int
    n_nonzero: int
    n_finite: int
    blowups_a: int
    blowups_b: int
    alpha: float
    zero_method: str
    method: str

    def as_dict(self) -> dict:
        """The JSON record (the numbers of a ``fair_comparison`` test)."""
        return dataclasses.asdict(self)


def summary(values: Sequence, *, blowup, confidence: float = 0.95) -> Summary:
    """Mean, median and interval over the runs that did not blow up; blow-ups as a rate.

    Parameters
    ----------
    values : sequence of float or None
        One value per evaluation seed (lower is better); entries where ``blowup`` is True are
        ignored (may be None).
    blowup : sequence of bool or None
        True where the run blew up; None: the None/nan entries of ``values`` are the blow-ups
        (the ``samples`` format of ``fair_comparison``).
    confidence : float
        Coverage of the interval of the median (default 0.95).

    Returns
    -------
    Summary
        ``mean``, ``median``, ``interval`` ``[lo, hi]`` (None when every run blew up),
        ``coverage`` (attained), ``n`` (runs summarised), ``n_total``, ``blowup_rate``,
        ``interval_method``.
    """
    if not 0.0 < confidence < 1.0:
        raise ValueError(f"confidence: expected a number in (0, 1), got {confidence!r}")
    x, m = _checked(values, blowup, "values")
    kept = x[~m]
    interval, cov = median_interval(kept, confidence=confidence)
    return Summary(
        mean=float(np.mean(kept)) if kept.size else None,
        median=float(np.median(kept)) if kept.size else None,
        interval=interval, coverage=cov, confidence=confidence,
        n=int(kept.size), n_total=int(x.size),
        blowup_rate=float(m.mean()) if x.size else 0.0,
    )  # fmt: skip


def _pair(a, b, blowup_a, blowup_b) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    x, mx = _checked(a, blowup_a, "a")
    y, my = _checked(b, blowup_b, "b")
    if x.shape != y.shape:
        raise ValueError(f"b: expected {x.size} values paired with a, got {y.size}")
    return x, y, mx, my


def _fill(x, y, mx, my) -> tuple[np.ndarray, np.ndarray, float]:
    bad_x, bad_y = mx | np.isinf(x), my | np.isinf(y)
    finite = np.concatenate([x[~bad_x], y[~bad_y]])
    hi, lo = (float(finite.max()), float(finite.min())) if finite.size else (0.0, 0.0)
    worst = hi + 2.0 * max(hi - lo, abs(hi), 1.0)
    return np.where(bad_x, worst, x), np.where(bad_y, worst, y), worst


def blowup_fill(a, b, *, blowup_a, blowup_b) -> tuple[np.ndarray, np.ndarray, float]:
    """``a`` and ``b`` with every blow-up (and +inf) replaced by the worst value ``W``.

    ``W = hi + 2 max(hi - lo, |hi|, 1)`` over the finite non-blown-up values of both arms, so
    ``W - y > hi - lo >= |a_j - b_j|`` for every finite y and every pair j without a blow-up.
    Returns ``(a_filled, b_filled, W)``.
    """
    return _fill(*_pair(a, b, blowup_a, blowup_b))


def rank_biserial(d: np.ndarray) -> tuple[float, float, float]:
    """Matched-pairs rank-biserial correlation of differences ``d = a - b`` (zeros dropped).

    Returns ``(r, T+, T-)`` with ``r = (T- - T+) / (T+ + T-)``: positive when a is lower;
    average ranks for tied ``|d|`` (as :func:`scipy.stats.wilcoxon` ranks them).
    """
    from scipy.stats import rankdata

    d = np.asarray(d, dtype=float)
    d = d[d != 0]
    if d.size == 0:
        return 0.0, 0.0, 0.0
    r = rankdata(np.abs(d))
    tp, tm = float(r[d > 0].sum()), float(r[d < 0].sum())
    return (tm - tp) / (tp + tm), tp, tm


def hodges_lehmann(d: np.ndarray) -> float | None:
    """Median of the Walsh averages ``(d_i + d_j) / 2``, ``i <= j`` (None for no pairs)."""
    d = np.asarray(d, dtype=float)
    if d.size == 0:
        return None
    i, j = np.triu_indices(d.size)
    return float(np.median((d[i] + d[j]) / 2.0))


def paired_test(a: Sequence, b: Sequence, *, blowup_a, blowup_b,
                alpha: float = 0.05) -> PairedTest:  # fmt: skip
    """Wilcoxon signed-rank test of a against b, paired by seed, a blow-up ranked worst.

    Parameters
    ----------
    a, b : sequence of float or None
        Per-seed values of one metric (lower is better) for the two arms, same seed order.
    blowup_a, blowup_b : sequence of bool or None
        True where that arm's run blew up (None: its None/nan entries are the blow-ups).
    alpha : float
        Significance level of the verdict.

    Returns
    -------
    PairedTest
        ``p_value`` (two-sided), ``statistic`` (scipy's min(T+, T-)), ``effect`` (rank-biserial,
        > 0: a lower), ``effect_name``, ``median_difference`` (Hodges-Lehmann of a - b over the
        pairs without blow-up) and its ``median_difference_name``, ``verdict`` (one of
        :data:`VERDICTS`: ``outperforms`` iff p < alpha and a is lower), ``n`` (pairs),
        ``n_nonzero``, ``n_finite`` (pairs in the median difference), ``blowups_a``,
        ``blowups_b``, ``alpha``, ``zero_method``, ``method``.
    """
    from scipy.stats import wilcoxon

    if not 0.0 < alpha < 1.0:
        raise ValueError(f"alpha: expected a number in (0, 1), got {alpha!r}")
    x0, y0, mx, my = _pair(a, b, blowup_a, blowup_b)
    x, y, _ = _fill(x0, y0, mx, my)
    d = x - y
    effect, _, _ = rank_biserial(d)
    nonzero = int(np.count_nonzero(d))
    if nonzero == 0:  # every pair tied: no evidence either way (scipy would return nan)
        p, stat = 1.0, 0.0
    else:
        res = wilcoxon(d, zero_method=ZERO_METHOD, alternative="two-sided", method="auto")
        p, stat = float(res.pvalue), float(res.statistic)
    clean = ~(mx | my | np.isinf(x0) | np.isinf(y0))
    if p < alpha and effect > 0:
        verdict = "outperforms"
    elif p < alpha and effect < 0:
        verdict = "worse"
    else:
        verdict = "no significant difference"
    return PairedTest(
        p_value=p, statistic=stat, effect=float(effect), effect_name=EFFECT_NAME,
        median_difference=hodges_lehmann(d[clean]), median_difference_name=MEDIAN_DIFFERENCE,
        verdict=verdict, n=int(d.size), n_nonzero=nonzero, n_finite=int(clean.sum()),
        blowups_a=int(mx.sum()), blowups_b=int(my.sum()), alpha=alpha,
        zero_method=ZERO_METHOD, method="scipy.stats.wilcoxon, two-sided, method='auto'",
    )  # fmt: skip


HOLM = ("Holm-Bonferroni step-down adjustment within each family of tests behind one claim "
        "(Holm 1979): p_holm of the i-th smallest of m p-values = max over j <= i of "
        "min(1, (m - j + 1) p_(j))")  # fmt: skip


def holm(p_values: Sequence) -> list:
    """Holm--Bonferroni adjusted p-values of one family, in the input order.

    With the defined p-values sorted, ``p_(1) <= ... <= p_(m)``,
    ``p_holm_(i) = max_{j <= i} min(1, (m - j + 1) p_(j))``; rejecting where ``p_holm < alpha``
    keeps the family-wise error rate at most alpha (Holm 1979). Tied p-values get the same
    adjusted value; ``None`` (an undefined test) stays None and does not count in ``m``.

    Parameters
    ----------
    p_values : sequence of float or None
        The raw p-values of one family, each in [0, 1].

    Returns
    -------
    list of float or None
        The adjusted p-values, same order.
    """
    ps = [None if p is None else float(p) for p in p_values]
    for k, p in enumerate(ps):
        if p is not None and not 0.0 <= p <= 1.0:
            raise ValueError(f"p_values[{k}]: expected a number in [0, 1], got {p!r}")
    order = sorted((i for i, p in enumerate(ps) if p is not None), key=lambda i: ps[i])
    m, running, out = len(order), 0.0, [None] * len(ps)
    for rank, i in enumerate(order):
        running = max(running, min(1.0, (m - rank) * ps[i]))
        out[i] = running
    return out


def verdict(p: float | None, effect: float | None, *, alpha: float = 0.05) -> str:
    """The verdict of a (possibly adjusted) p-value: ``outperforms`` iff p < alpha and a lower
    (effect > 0), ``worse`` iff p < alpha and a higher, else no significant difference;
    ``undefined`` without a p-value."""
    if p is None or effect is None:
        return "undefined"
    if p < alpha and effect > 0:
        return "outperforms"
    if p < alpha and effect < 0:
        return "worse"
    return "no significant difference"
