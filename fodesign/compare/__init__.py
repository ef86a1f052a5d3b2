"""A fair comparison of the proposed controller against tuned baselines (issue 13).

- :mod:`~fodesign.compare.stats`: :func:`summary` (mean, median, a distribution-free 95 %
  interval of the median, blow-up rate) and :func:`paired_test` (Wilcoxon signed-rank over the
  evaluation seeds, a blow-up ranked worst, the matched-pairs rank-biserial effect) and
  :func:`holm` (Holm--Bonferroni adjustment within a family of tests, issue 21);
- :mod:`~fodesign.compare.fair`: the orchestration (tuned baselines, held-out evaluation,
  ablations), returning the frozen :class:`~fodesign.compare.result.FairComparison` the report
  renders (its ``to_json()`` is metrics.json's ``fair_comparison``).

Names are loaded on first use (PEP 562), so ``import fodesign.compare`` imports neither scipy nor
the simulator.
"""

from __future__ import annotations

import importlib

#: Public name -> submodule that defines it.
_EXPORTS = {
    "paired_test": "stats",
    "PairedTest": "stats",
    "Summary": "stats",
    "summary": "stats",
    "blowup_fill": "stats",
    "rank_biserial": "stats",
    "hodges_lehmann": "stats",
    "median_interval": "stats",
    "holm": "stats",
    "verdict": "stats",
    "FairComparison": "result",
}

__all__ = sorted(_EXPORTS)


def __getattr__(name: str) -> object:
    """Import the submodule that defines ``name`` on first access (PEP 562)."""
    module = _EXPORTS.get(name)
    if module is None:
        raise AttributeError(f"module 'fodesign.compare' has no attribute {name!r}")
    value = getattr(importlib.import_module(f"fodesign.compare.{module}"), name)
    globals()[name] = value  # later lookups skip __getattr__
    return value


def __dir__() -> list[str]:
    return sorted({*globals(), *__all__})
