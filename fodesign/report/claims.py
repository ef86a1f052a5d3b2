"""Every numerical claim of the paper, with our measurement and a verdict.

Verdicts
--------
``holds``
    The measurement supports the claim (rule per claim below).
``refuted``
    A measurement contradicts the claim itself: a certified bound or a concrete witness
    (e.g. a Lipschitz *lower* bound above the claimed constant, a delay that is negative).
``not reproduced``
    Our runs do not show it: the faithful scenario blows up, or our value is worse than the
    paper's. Simulation results depend on choices the paper does not give (initial states,
    adaptation gains: NOTATION 9-10), so a worse number is never called ``refuted``.
``not checkable``
    The report has nothing to measure it on (e.g. the horizon ends before the fault, or
    Assumption 1 fails so P is not computable); or the verdict moves with a choice (the
    settling band, the window, the initial states the paper does not give) and differs across
    the stated range; or a parameter of the scenario was tuned on the claim's number
    (:data:`fodesign.report.evaluators_runs.TUNED_ON`).

Performance numbers (RMSE, settling, overshoot, rejection and convergence times) are read as
levels attained: ``holds`` iff our value <= the paper's x (1 + :data:`TOLERANCE`).
Each claim is a :class:`ClaimSpec` (what the paper says, and the evaluator that measures it);
:func:`evaluate_claims` turns the specs into :class:`Claim` results. Where the report has a fair
comparison (``ClaimInputs.fair_comparison``, issue 13), ``outperforms_baselines`` and the
``pid_*``/``type1_*`` rows of Table 3 on the scenarios it covers are judged from its held-out
tests and medians (:mod:`fodesign.report.evaluators_fair`).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

from fodesign.check import CheckResult
from fodesign.compare.result import FairComparison
from fodesign.controller_names import BASELINES, PROPOSED
from fodesign.report import evaluators as ev
from fodesign.report import evaluators_fair as ef
from fodesign.report import evaluators_runs as er
from fodesign.report import evaluators_theory as et
from fodesign.report import paper
from fodesign.report.evaluators import (
    MIN_R2,
    SUPERLINEAR,
    TOLERANCE,
    VERDICTS,
    Outcome,
    at_most,
)
from fodesign.report.timing import RuntimeScaling, UpdateTiming
from fodesign.scenario.model import Scenario

__all__ = ["CLAIM_IDS", "MIN_R2", "SUPERLINEAR", "TOLERANCE", "VERDICTS", "Claim",
           "ClaimInputs", "ClaimSpec", "Outcome", "ScenarioOutcome", "at_most", "claim_specs",
           "evaluate_claims"]  # fmt: skip

#: Key of a run: (scenario name, canonical controller id, faults on).
RunKey = tuple[str, str, bool]


@dataclass(frozen=True, eq=False)
class ClaimInputs:
    """Everything the claims are measured on (typed results, runs by canonical ids)."""

    subject: Scenario
    companions: tuple[Scenario, ...]
    checks: dict[str, CheckResult]  # scenario name -> run_check result
    runs: dict[RunKey, dict]  # (scenario, controller id, faults) -> run record
    chaos: dict  # scenario name -> {"fractional": DivergenceResult, "integer": ... | None}
    per_update: UpdateTiming | None
    scaling: RuntimeScaling | None
    step_time: dict = field(default_factory=dict)  # scenario name -> solver s per step
    bias_runs: dict = field(default_factory=dict)  # scenario name -> run record, u_s = cos 2.5t
    fair_comparison: FairComparison | None = None  # issue 13's held-out comparison, if run


@dataclass(frozen=True)
class ClaimSpec:
    """One claim of the paper: where it is stated, what it says, and how it is measured.

    ``per_scenario``: measured on every scenario of the report (subject and companions), not
    only once (timings are measured once).
    """

    id: str
    section: str
    statement: str
    paper: float | str
    unit: str
    rule: str
    evaluate: Callable[[Scenario, ClaimInputs], Outcome] = field(repr=False)
    per_scenario: bool = True


@dataclass(frozen=True)
class ScenarioOutcome:
    """The outcome of a claim measured on one companion scenario."""

    scenario: str
    outcome: Outcome

    def as_dict(self) -> dict:
        o = self.outcome
        return {"scenario": self.scenario, "measured": o.measured, "verdict": o.verdict,
                "evidence": o.evidence}  # fmt: skip


@dataclass(frozen=True)
class Claim:
    """One claim: the paper's statement and value, our measurement on the subject (and on each
    companion scenario), the verdicts."""

    spec: ClaimSpec
    scenario: str
    outcome: Outcome
    companions: tuple[ScenarioOutcome, ...] = ()

    @property
    def id(self) -> str:
        return self.spec.id

    @property
    def section(self) -> str:
        return self.spec.section

    @property
    def claim(self) -> str:
        return self.spec.statement

    @property
    def paper(self) -> float | str:
        return self.spec.paper

    @property
    def unit(self) -> str:
        return self.spec.unit

    @property
    def rule(self) -> str:
        return self.spec.rule

    @property
    def measured(self) -> float | str | None:
        return self.outcome.measured

    @property
    def verdict(self) -> str:
        return self.outcome.verdict

    @property
    def evidence(self) -> str:
        return self.outcome.evidence

    def on(self, scenario: str) -> Outcome | None:
        """The outcome on ``scenario`` (the subject or a companion), None if not measured."""
        if scenario == self.scenario:
            return self.outcome
        return next((c.outcome for c in self.companions if c.scenario == scenario), None)

    def as_dict(self) -> dict:
        return {
            "id": self.id, "section": self.section, "claim": self.claim, "paper": self.paper,
            "unit": self.unit, "rule": self.rule, "measured": self.measured,
            "verdict": self.verdict, "evidence": self.evidence, "scenario": self.scenario,
            "companions": [c.as_dict() for c in self.companions],
        }  # fmt: skip


# ----------------------------------------------------------------------------- the claim list
def _certificate_specs() -> list[ClaimSpec]:
    return [
        ClaimSpec("lemma6", "Assumption 1, Lemma 6",
                  "every follower is reached from a leader; Ω₁ is nonsingular and ξ = −Ω₁⁻¹Ω₂ "
                  "is non-negative with unit row sums", "holds", "",
                  "refuted by an unreachable follower or a deviation > 1e-9", et.lemma6),
        ClaimSpec("P_positive", "Theorem 1, 5.1", "the Lyapunov matrix P is positive definite",
                  "P ≻ 0", "", "min eigenvalue > 0 (printed and ours)", et.p_positive),
        ClaimSpec("assumption2", "Assumption 2", "g_i1, g_i2 are Lipschitz on the state box",
                  "Lipschitz", "", "rigorous interval upper bounds finite", et.assumption2),
        ClaimSpec("ideal_gains", "Theorem 1, eq. (18)",
                  "the control gains satisfy (18) (β_i, μ_i from ρ, κ, γ, Ω_M)", "(18) holds", "",
                  "β̂_i(T) >= β_i with ρ on the region the run visits", et.ideal_gains),
        ClaimSpec("P", "5.1", "P solves PΩ₁ + Ω₁ᵀP = I (printed to 4 decimals)",
                  "printed 5x5 P", "", "max |P_paper - P| <= 5e-5", ev.p_claim),
        ClaimSpec("rho1", "5.1", "Lipschitz constant of g_i1 on [−65, 65]³: ρ₁ ≈ 122.4",
                  paper.RHO1, "", "refuted if a lower bound > claim",
                  ev.rho_claim("g_delayed", paper.RHO1)),
        ClaimSpec("rho2", "5.1", "Lipschitz constant of g_i2 on [−65, 65]³: ρ₂ ≈ 148.7",
                  paper.RHO2, "", "refuted if a lower bound > claim",
                  ev.rho_claim("g_distributed", paper.RHO2)),
        ClaimSpec("delay_rate_lower", "3, eq. (5)", "0 < ḋᵢ(t): the discrete delays increase",
                  "> 0", "1", "refuted if a sampled value <= 0", ev.rate_lower("delay_rate", "ḋᵢ")),
        ClaimSpec("delay_rate_upper", "3, eq. (5)", "ḋᵢ(t) ≤ d̄ᵢ < 1", "< 1", "1",
                  "holds if sup < 1", ev.rate_upper("delay_rate", "ḋᵢ", "d̄")),
        ClaimSpec("window_rate_lower", "3, eq. (5)",
                  "0 < τ̇ᵢ(t): the distributed-delay windows grow", "> 0", "1",
                  "refuted if a sampled value <= 0", ev.rate_lower("window_rate", "τ̇ᵢ")),
        ClaimSpec("window_rate_upper", "3, eq. (5)", "τ̇ᵢ(t) ≤ τ̄ᵢ < 1", "< 1", "1",
                  "holds if sup < 1", ev.rate_upper("window_rate", "τ̇ᵢ", "τ̄")),
        ClaimSpec("window_positive", "3, eq. (5)", "0 < τᵢ(t) ≤ τ̄ᵢ", "> 0", "s",
                  "refuted if tau < 0 somewhere", ev.window_positive),
        ClaimSpec("leaders_chaotic", "5.1, eq. (40)",
                  "the fractional Lorenz leaders at order 0.85 are chaotic", "chaotic", "1/s",
                  "holds if largest exponent > 0.01 and a separation grows >= 10x, refuted if "
                  "< 0", ev.chaos_claim),
        ClaimSpec("table2_ranges", "5.1, Table 2",
                  "ranges [a − 3σ, a + 3σ] of the sets, within [−65, 65]", "Table 2", "",
                  "exact arithmetic, sets as in section 5.1", ev.table2_claim),
    ]  # fmt: skip


#: The proposed method's level claims: (id, section, statement, faults, metric, source).
_PERFORMANCE = (
    ("rmse_fault_free", "5.2", "fault-free RMSE", False, "rmse", paper.FAULT_FREE),
    ("overshoot_fault_free", "5.2", "fault-free peak overshoot", False, "overshoot_percent",
     paper.FAULT_FREE),
    ("rmse_faulty", "5.2", "RMSE under faults, delays, nonlinearities", True, "rmse",
     paper.FAULTY),
    ("overshoot_faulty", "5.2", "peak overshoot under faults", True, "overshoot_percent",
     paper.FAULTY),
)  # fmt: skip
_UNITS = {"rmse": "", "overshoot_percent": "%"}
#: Table 3 columns of the baselines: (metric, label in the statement, unit, id suffix).
_BASELINE_METRICS = (
    ("rmse", "RMSE", "", "rmse"), ("settling_time", "settling time", "s", "settling"),
    ("overshoot_percent", "overshoot", "%", "overshoot"),
    ("rejection_onset", "rejection time", "s", "rejection"),
)  # fmt: skip
_BAND_RULE = "at most x1.1 at every band 0.02, 0.05, 0.1 (mixed: not checkable)"


def _performance_specs() -> list[ClaimSpec]:
    out = [ClaimSpec("containment", "Theorem 1",
                     "the followers converge to the leaders' convex hull (containment)",
                     "converges", "", "max dist on the last 20 % of the faulty record <= band, "
                     "every band", er.containment)]  # fmt: skip
    for cid, section, text, faults, metric, source in _PERFORMANCE:
        value, unit = source[metric], _UNITS.get(metric, "s")
        if metric == "rmse":  # read on two windows: the whole record depends on the start
            rule, how = "at most x1.1, whole record and after 5 s", er.rmse_claim(faults, value)
        else:
            rule, how = "at most x1.1 (whole record)", ev.perf(PROPOSED, faults, metric, value,
                                                                ev.HOW[metric])  # fmt: skip
        out.append(ClaimSpec(cid, section, f"{text} {value:g}{unit and ' ' + unit}", value, unit,
                             rule, how))  # fmt: skip
    for cid, faults, src in (("settling_fault_free", False, paper.FAULT_FREE),
                             ("settling_faulty", True, paper.FAULTY)):  # fmt: skip
        v = src["settling_time"]
        what = "under faults" if faults else "fault-free"
        out.append(ClaimSpec(cid, "5.2", f"settling time {what} {v:g} s", v, "s", _BAND_RULE,
                             er.band_claim(faults, "settling_band_sensitivity", v,
                                           "last exit of max_i dist from the band")))  # fmt: skip
    r = paper.TABLE3[PROPOSED]["rejection_onset"]
    out += [
        ClaimSpec("rejection_time", "abstract, Table 3", f"disturbance rejection within {r:g} s",
                  r, "s", _BAND_RULE + "; not checkable where tuned on", er.rejection_time),
        ClaimSpec("recovery_time", "abstract, 5.2",
                  f"back in the containment region within {r:g} s of the fault onset", r, "s",
                  _BAND_RULE + "; not checkable where tuned on",
                  er.recovery_claim("recovery_time", bias=False)),
        ClaimSpec("bias_fault_rejection", "5.1",
                  f"the bias fault u_s = cos(2.5t) (β^F = 0.55) is rejected within {r:g} s", r,
                  "s", _BAND_RULE, er.recovery_claim("bias_fault_rejection", bias=True)),
        ClaimSpec("observer_convergence", "5.2, Fig. 14",
                  f"observer error converges within ≈ {paper.OBSERVER_CONVERGENCE:g} s",
                  paper.OBSERVER_CONVERGENCE, "s",
                  _BAND_RULE + ", for Y~ and the true error", er.observer_convergence),
        ClaimSpec("observer_exponential", "5.2, Fig. 14",
                  "the observer error decays practically exponentially", "exponential", "",
                  "exponential fit beats the power law, R² >= 0.9", er.observer_exponential),
        ClaimSpec("smooth_control", "6, Table 4", "the control signals are smooth", "Smooth", "",
                  "chatter index <= 0.5 on the whole record and after the transient",
                  er.smooth_control),
        ClaimSpec("fault_degradation", "5.2",
                  "faults raise RMSE, settling time and overshoot", "3 of 3 increase", "",
                  "all three increase (whole record)", er.degradation),
    ]  # fmt: skip
    for ctrl in BASELINES:
        label = paper.ROW_LABELS[ctrl]
        for metric, what, unit, short in _BASELINE_METRICS:
            value = paper.TABLE3[ctrl][metric]
            single = ev.perf(ctrl, True, metric, value, ev.HOW[metric])
            out.append(ClaimSpec(f"{ctrl}_{short}", "5.2, Table 3",
                                 f"{label} {what} {value:g}{unit and ' ' + unit}", value, unit,
                                 ef.BASELINE_RULE,
                                 ef.fair_baseline(ctrl, metric, value, single)))  # fmt: skip
    return out


def claim_specs() -> list[ClaimSpec]:
    """Every claim of the paper, in report order."""
    return [
        *_certificate_specs(),
        *_performance_specs(),
        ClaimSpec("outperforms_baselines", "5.2, Table 3",
                  "the proposed method beats PID and type-1 on every metric", "better on 4/4", "",
                  ef.RULE, ef.outperforms),
        ClaimSpec("per_update_time", "6", "computation time per update < 1 ms (MATLAB)",
                  paper.PER_UPDATE, "s", "< 1 ms", ev.per_update, per_scenario=False),
        ClaimSpec("runtime_linear", "5.2, Fig. 12",
                  "total runtime grows nearly linearly with agents (measured: R² of the linear "
                  "fit)", "near-linear", "", f"R^2 >= {MIN_R2}, log-log exponent <= "
                  f"{SUPERLINEAR}", ev.linear, per_scenario=False),
    ]  # fmt: skip


CLAIM_IDS = tuple(s.id for s in claim_specs())


def evaluate_claims(inp: ClaimInputs) -> list[Claim]:
    """Measure every claim on the subject scenario (and on each companion, per scenario)."""
    out = []
    for spec in claim_specs():
        comps = tuple(ScenarioOutcome(c.name, spec.evaluate(c, inp))
                      for c in inp.companions if spec.per_scenario)  # fmt: skip
        out.append(Claim(spec, inp.subject.name, spec.evaluate(inp.subject, inp), comps))
    return out
