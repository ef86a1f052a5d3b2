"""The fair comparison's result (issues 13, 22): frozen types from
:func:`fodesign.compare.fair.fair_comparison` to the report, JSON only at the edge.

:meth:`FairComparison.to_json` is the ``fair_comparison`` key of metrics.json, its keys in the
order they have always been written (``tests/compare/test_fair_result.py`` checks it byte for
byte against the record the dict-returning code made); :meth:`FairComparison.from_json` reads
such a record back (a parsed metrics.json, a test's synthetic record).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

from fodesign.compare.stats import PairedTest, Summary
from fodesign.tune import StoppingRule, TuneResult, json_ready

__all__ = ["Ablation", "ComparisonTest", "FairComparison", "It2Verdict", "LeaderSpeed",
           "TableRow", "TunedArm"]  # fmt: skip


def _fields(cls: type, doc: Mapping[str, Any]) -> dict[str, Any]:
    return {f.name: doc[f.name] for f in dataclasses.fields(cls) if f.name in doc}


@dataclass(frozen=True)
class TunedArm:
    """One controller's tuned gains as the comparison evaluated them: the tune ``result``, its
    ``source`` (``"tuned"``, ``"shipped"`` or ``"tuned files"``) and the ``file`` it cites."""

    result: TuneResult
    source: str
    file: str

    @property
    def converged(self) -> bool:
        """Converged by the stopping rule and not from a provisional file (issue 21)."""
        prov = self.result.provenance
        return self.result.converged is True and not (prov is not None and prov.provisional)

    def to_json(self) -> dict[str, Any]:
        """The tune file's content with ``source`` and ``file``."""
        return self.result.as_dict() | {"source": self.source, "file": self.file}

    @classmethod
    def from_json(cls, doc: Mapping[str, Any]) -> TunedArm:
        rest = {k: v for k, v in doc.items() if k not in ("source", "file")}
        return cls(TuneResult.from_dict(rest), doc["source"], doc["file"])


@dataclass(frozen=True)
class TableRow:
    """One arm's :class:`~fodesign.compare.stats.Summary` of one metric on one scenario."""

    scenario: str
    controller: str
    display: str
    metric: str
    summary: Summary

    def to_json(self) -> dict[str, Any]:
        head = {"scenario": self.scenario, "controller": self.controller,
                "display": self.display, "metric": self.metric}  # fmt: skip
        return head | self.summary.as_dict()

    @classmethod
    def from_json(cls, doc: Mapping[str, Any]) -> TableRow:
        return cls(doc["scenario"], doc["controller"], doc["display"], doc["metric"],
                   Summary(**_fields(Summary, doc)))  # fmt: skip


@dataclass(frozen=True)
class ComparisonTest:
    """A paired test of arm ``controller`` against ``against`` on ``metric``, adjusted within
    its ``family`` (Holm--Bonferroni: ``p_holm``; ``verdict`` read from it, the raw one in
    ``verdict_raw``). ``paired`` is None when fewer than two pairs had a value (``n``), then
    the verdict is ``"undefined"``; ``relative_difference``: the Hodges--Lehmann difference as a
    share of the ``against`` arm's median."""

    scenario: str
    controller: str
    against: str
    metric: str
    paired: PairedTest | None
    n: int
    relative_difference: float | None
    family: str
    p_holm: float | None
    verdict: str
    verdict_raw: str

    @property
    def p_value(self) -> float | None:
        return None if self.paired is None else self.paired.p_value

    @property
    def effect(self) -> float | None:
        return None if self.paired is None else self.paired.effect

    @property
    def median_difference(self) -> float | None:
        return None if self.paired is None else self.paired.median_difference

    @property
    def alpha(self) -> float | None:
        return None if self.paired is None else self.paired.alpha

    def to_json(self) -> dict[str, Any]:
        head = {"scenario": self.scenario, "controller": self.controller,
                "against": self.against, "metric": self.metric}  # fmt: skip
        if self.paired is None:
            body = {"p_value": None, "effect": None, "verdict": self.verdict, "n": self.n}
        else:  # the adjusted verdict where the paired test's own stood
            body = self.paired.as_dict() | {
                "verdict": self.verdict,
                "relative_difference": self.relative_difference,
            }
        return head | body | {"family": self.family, "p_holm": self.p_holm,
                              "verdict_raw": self.verdict_raw}  # fmt: skip

    @classmethod
    def from_json(cls, doc: Mapping[str, Any]) -> ComparisonTest:
        raw = doc.get("verdict_raw", doc["verdict"])  # not adjusted yet: the raw one
        paired = None
        if "statistic" in doc:
            paired = PairedTest(**(_fields(PairedTest, doc) | {"verdict": raw}))
        return cls(doc["scenario"], doc["controller"], doc["against"], doc["metric"], paired,
                   int(doc["n"]), doc.get("relative_difference"), doc["family"],
                   doc.get("p_holm"), doc["verdict"], raw)  # fmt: skip


@dataclass(frozen=True)
class Ablation:
    """One variant of the proposed law (:data:`fodesign.compare.protocol.VARIANTS`): its
    summaries per metric and its tests against the full law (none for ``"full"``)."""

    scenario: str
    variant: str
    description: str
    metrics: Mapping[str, Summary]
    tests: tuple[ComparisonTest, ...]

    def to_json(self) -> dict[str, Any]:
        return {"scenario": self.scenario, "variant": self.variant,
                "description": self.description,
                "metrics": {m: s.as_dict() for m, s in self.metrics.items()},
                "tests": [t.to_json() for t in self.tests]}  # fmt: skip

    @classmethod
    def from_json(cls, doc: Mapping[str, Any]) -> Ablation:
        return cls(doc["scenario"], doc["variant"], doc["description"],
                   {m: Summary(**s) for m, s in doc["metrics"].items()},
                   tuple(ComparisonTest.from_json(t) for t in doc["tests"]))  # fmt: skip


@dataclass(frozen=True)
class It2Verdict:
    """Does the IT2 basis measurably help (:func:`fodesign.compare.judge.it2_verdict`)."""

    verdict: str
    detail: str

    def to_json(self) -> dict[str, Any]:
        return {"verdict": self.verdict, "detail": self.detail}


@dataclass(frozen=True)
class LeaderSpeed:
    """How fast the hull moves on ``window`` (:func:`fodesign.metrics.leader_speed`)."""

    window: tuple[float, float]
    speed_min: float
    speed_mean: float
    speed_max: float
    displacement: float

    def to_json(self) -> dict[str, Any]:
        return {"window": list(self.window), "speed_min": self.speed_min,
                "speed_mean": self.speed_mean, "speed_max": self.speed_max,
                "displacement": self.displacement}  # fmt: skip

    @classmethod
    def from_json(cls, doc: Mapping[str, Any]) -> LeaderSpeed:
        return cls(**(_fields(cls, doc) | {"window": tuple(doc["window"])}))


@dataclass(frozen=True)
class FairComparison:
    """Tuned controllers and ablations judged on held-out seeds (:mod:`fodesign.compare.fair`).

    Attributes
    ----------
    scenarios : tuple of str
        Scenario stems, the keys of the per-scenario mappings.
    horizon, step : float
        Of every simulation.
    rule : StoppingRule
        The tuner's stopping rule and limits (``budget``: its maximum).
    quick : bool
        The ``--quick`` protocol.
    objective, optimiser : str
        The tuning objective and optimiser (:mod:`fodesign.tune`).
    tuning_seeds, evaluation_seeds : tuple of int
        Disjoint draw indices.
    source : str
        ``"shipped"``, ``"tuned files"`` or ``"tuned"``.
    metrics : tuple of str
        Compared metrics, all lower-is-better.
    alpha : float
        Significance level; ``multiplicity`` says how p-values are adjusted.
    tuned : mapping
        ``{scenario: {controller: TunedArm}}``.
    table : tuple of TableRow
    tests : tuple of ComparisonTest
        The proposed controller against each tuned baseline.
    ablations : tuple of Ablation
    it2_verdict, leader_speed : mapping
        ``{scenario: It2Verdict}``, ``{scenario: LeaderSpeed}``.
    samples : mapping
        ``{scenario: {arm: {metric: per-seed values}}}`` (None: a blow-up; ``"inf"``: never in
        the band).
    blowups : mapping
        ``{scenario: {arm: blow-up rate}}``.
    stability : mapping or None
        What ``benchmarks/fair_stability.py`` found (its own record).
    solver_sensitivity : mapping or None
        What ``benchmarks/bench_fair.py --ship`` found: the verdicts that change between two
        solver paths on these tune files (its own record; None: not measured).
    wall_time_s : float
    """

    scenarios: tuple[str, ...]
    horizon: float
    step: float
    rule: StoppingRule
    quick: bool
    objective: str
    optimiser: str
    tuning_seeds: tuple[int, ...]
    evaluation_seeds: tuple[int, ...]
    source: str
    metrics: tuple[str, ...]
    alpha: float
    multiplicity: str
    tuned: Mapping[str, Mapping[str, TunedArm]]
    table: tuple[TableRow, ...]
    tests: tuple[ComparisonTest, ...]
    ablations: tuple[Ablation, ...]
    it2_verdict: Mapping[str, It2Verdict]
    leader_speed: Mapping[str, LeaderSpeed]
    samples: Mapping[str, Mapping[str, Mapping[str, list]]]
    blowups: Mapping[str, Mapping[str, float]]
    stability: Mapping[str, Any] | None
    wall_time_s: float
    solver_sensitivity: Mapping[str, Any] | None = None

    @property
    def budget(self) -> int:
        """The rule's maximum, in simulations per tuned controller."""
        return self.rule.max_budget

    def to_json(self) -> dict[str, Any]:
        """The ``fair_comparison`` record of metrics.json (JSON-ready)."""
        return json_ready({
            "scenarios": list(self.scenarios), "horizon": self.horizon, "step": self.step,
            "budget": self.budget, "rule": self.rule.as_dict(), "quick": self.quick,
            "objective": self.objective, "optimiser": self.optimiser,
            "tuning_seeds": list(self.tuning_seeds),
            "evaluation_seeds": list(self.evaluation_seeds), "source": self.source,
            "metrics": list(self.metrics), "alpha": self.alpha,
            "multiplicity": self.multiplicity,
            "tuned": {sc: {c: a.to_json() for c, a in per.items()}
                      for sc, per in self.tuned.items()},
            "table": [r.to_json() for r in self.table],
            "tests": [t.to_json() for t in self.tests],
            "ablations": [a.to_json() for a in self.ablations],
            "it2_verdict": {sc: v.to_json() for sc, v in self.it2_verdict.items()},
            "leader_speed": {sc: v.to_json() for sc, v in self.leader_speed.items()},
            "samples": self.samples, "blowups": self.blowups, "stability": self.stability,
            "wall_time_s": self.wall_time_s, "solver_sensitivity": self.solver_sensitivity,
        })  # fmt: skip

    @classmethod
    def from_json(cls, doc: Mapping[str, Any]) -> FairComparison:
        """A ``fair_comparison`` record (:meth:`to_json`, or metrics.json parsed) as typed."""
        r = doc["rule"]
        return cls(
            scenarios=tuple(doc["scenarios"]), horizon=doc["horizon"], step=doc["step"],
            rule=StoppingRule(int(r["min_budget"]), int(r["max_budget"]), rtol=r["rtol"],
                              window=r["window"]),
            quick=bool(doc["quick"]), objective=doc["objective"], optimiser=doc["optimiser"],
            tuning_seeds=tuple(doc["tuning_seeds"]),
            evaluation_seeds=tuple(doc["evaluation_seeds"]), source=doc["source"],
            metrics=tuple(doc["metrics"]), alpha=doc["alpha"], multiplicity=doc["multiplicity"],
            tuned={sc: {c: TunedArm.from_json(a) for c, a in per.items()}
                   for sc, per in doc["tuned"].items()},
            table=tuple(TableRow.from_json(x) for x in doc["table"]),
            tests=tuple(ComparisonTest.from_json(x) for x in doc["tests"]),
            ablations=tuple(Ablation.from_json(x) for x in doc["ablations"]),
            it2_verdict={sc: It2Verdict(**v) for sc, v in doc["it2_verdict"].items()},
            leader_speed={sc: LeaderSpeed.from_json(v) for sc, v in doc["leader_speed"].items()},
            samples=doc["samples"], blowups=doc["blowups"], stability=doc["stability"],
            wall_time_s=doc["wall_time_s"], solver_sensitivity=doc.get("solver_sensitivity"),
        )  # fmt: skip
