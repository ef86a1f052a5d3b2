"""The fair comparison's protocol (issues 13, 21): the controllers and metrics compared, the
ablation variants, the seed counts and tuning limits (:class:`FairOptions`, :data:`QUICK`,
:data:`FULL`) and the disjoint tuning and evaluation seeds."""

from __future__ import annotations

from dataclasses import dataclass

from fodesign.controller_names import BASELINES, PROPOSED
from fodesign.options import integer
from fodesign.tune import (
    EVALUATION_OFFSET,
    HORIZON,
    RTOL,
    STEP,
    TUNABLES,
    WINDOW,
    StoppingRule,
    budget_rule,
)

__all__ = [
    "COMPARED", "FULL", "METRICS", "MIN_RELATIVE", "PRIMARY", "QUICK", "TABLE3_METRICS",
    "VARIANTS", "FairOptions", "check_protocol", "compared", "fair_scenarios", "seed_sets",
]  # fmt: skip

#: Controllers compared (registry ids); the first is the method under test.
COMPARED = (PROPOSED, *BASELINES)


def compared() -> tuple[str, ...]:
    """The proposed controller first, then every other tunable controller
    (:data:`fodesign.tune.TUNABLES`, read now: a baseline registered later takes part)."""
    return (PROPOSED, *(c for c in TUNABLES.names() if c != PROPOSED))


#: Metrics compared, all lower-is-better: Table 3's RMSE (after the transient, so the random
#: start does not dominate), settling time, overshoot and rejection time, plus the tuning
#: objective's ITAE and the control effort.
METRICS = ("rmse_after_transient", "itae", "settling_time", "overshoot_percent",
           "rejection_onset", "control_effort")  # fmt: skip
#: Table 3's four columns: the metrics ``outperforms_baselines`` claims (ITAE and effort are in
#: the tables, but the paper does not claim them); with both baselines, one family of tests.
TABLE3_METRICS = ("rmse_after_transient", "settling_time", "overshoot_percent", "rejection_onset")
#: The ablation variants of the proposed law: name -> description.
VARIANTS = {
    "full": "the tuned proposed law (IT2 basis, observers, adaptive gains, sign terms)",
    "type1_basis": "type-1 basis of the principal membership functions instead of IT2",
    "no_fuzzy": "no fuzzy term: gamma5 = gamma6 = 0 and Xi = 0",
    "ideal_leaders": "ideal leader information r_i = sum_k xi_ik v_k instead of observers",
    "frozen_gains": "adaptive gains frozen at their final tuned values (gamma3..gamma8 = 0)",
    "no_sign": "no sign terms: gamma3 = gamma4 = 0 and N = M = 0",
}
#: Ablation verdict on the IT2 basis reads these metrics.
PRIMARY = ("rmse_after_transient", "itae")
#: Smallest difference (share of the median) the IT2 verdict calls measurable.
MIN_RELATIVE = 0.01


@dataclass(frozen=True)
class FairOptions:
    """A fair comparison's protocol: seed counts, the tuner's stopping rule and limits
    (simulations per tuned controller; ``budget`` = a fixed budget), horizon and step."""

    tuning_seeds: int
    evaluation_seeds: int
    min_budget: int | None = None
    max_budget: int | None = None
    budget: int | None = None
    rtol: float = RTOL
    window: float = WINDOW
    horizon: float = HORIZON
    step: float = STEP

    def rule(self) -> StoppingRule:
        """The stopping rule every controller is tuned with (:func:`fodesign.tune.budget_rule`)."""
        return budget_rule(budget=self.budget, min_budget=self.min_budget,
                           max_budget=self.max_budget, n_seeds=self.tuning_seeds,
                           rtol=self.rtol, window=self.window)  # fmt: skip


#: ``fodesign report --quick``: >= 3 tuning seeds, >= 10 evaluation seeds, 10..30 candidates.
QUICK = FairOptions(tuning_seeds=3, evaluation_seeds=10, min_budget=3 * 10, max_budget=3 * 30)
#: The full report: >= 8 tuning seeds, >= 30 evaluation seeds, 30..150 candidates.
FULL = FairOptions(tuning_seeds=8, evaluation_seeds=30)


def check_protocol(quick: FairOptions = QUICK, full: FairOptions = FULL) -> None:
    """The issue-21 seed counts: >= 8 tuning seeds in the full comparison and >= 3 with
    ``--quick``, >= 30 and >= 10 held-out seeds (disjointness: :func:`seed_sets`)."""
    if full.tuning_seeds < 8 or quick.tuning_seeds < 3:
        raise AssertionError(f"tuning seeds: expected >= 8 (full) and >= 3 (quick), got "
                             f"{full.tuning_seeds} and {quick.tuning_seeds}")  # fmt: skip
    if full.evaluation_seeds < 30 or quick.evaluation_seeds < 10:
        raise AssertionError(f"evaluation seeds: expected >= 30 (full) and >= 10 (quick), got "
                             f"{full.evaluation_seeds} and {quick.evaluation_seeds}")  # fmt: skip


check_protocol()


def seed_sets(opts: FairOptions) -> tuple[list[int], list[int]]:
    """``(tuning, evaluation)`` draw indices; disjoint by construction, and asserted."""
    tuning = list(range(integer(opts.tuning_seeds, "tuning_seeds", lo=1,
                                hi=EVALUATION_OFFSET)))  # fmt: skip
    evaluation = list(range(EVALUATION_OFFSET, EVALUATION_OFFSET
                            + integer(opts.evaluation_seeds, "evaluation_seeds", lo=2,
                                      hi=EVALUATION_OFFSET)))  # fmt: skip
    if set(tuning) & set(evaluation):  # the protocol's one invariant: never tune on a verdict
        raise AssertionError("tuning and evaluation seeds overlap")
    return tuning, evaluation


def fair_scenarios(scenario: str) -> list[str]:
    """The scenarios of a report's fair comparison: its file's ``report.fair``, else the
    scenario itself and its companions."""
    from fodesign.scenario import load_scenario

    spec = load_scenario(scenario).report
    return list(spec.fair) if spec.fair is not None else [scenario, *spec.companions]
