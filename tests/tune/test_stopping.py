"""The tuner's stopping rule (issue 21) on synthetic objectives with known behaviour, and the
command line's refusal of bad limits (exit 2 naming the option, nothing written)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from fodesign.cli import main
from fodesign.errors import ScenarioError
from fodesign.tune import BLOWUP_PENALTY, MIN_CANDIDATES, StoppingRule, budget_rule, minimise

OPT = np.array([0.3, 0.7, 0.55])


def _quadratic(xs):
    return [1.0 + 10.0 * float(np.sum((x - OPT) ** 2)) for x in xs]


def test_rule_reads_the_last_window_of_the_best_so_far_curve():
    rule = StoppingRule(1, 100, rtol=0.01, window=0.3)
    # 10 candidates: k = 3, compares b[6] with b[9]
    flat = [5.0, 4.0, 3.0, 2.0, 1.5, 1.2, 1.0, 1.0, 0.999, 0.995]
    assert rule.satisfied(flat)  # 0.5 % < 1 %
    steep = [*flat[:-1], 0.98]
    assert not rule.satisfied(steep)  # 2 % >= 1 %
    assert not rule.satisfied([1.0])  # no window to look back over
    blow = StoppingRule(1, 100, ceiling=BLOWUP_PENALTY)
    assert not blow.satisfied([BLOWUP_PENALTY * 1.5] * 20)  # a flat blow-up is not converged


def test_known_optimum_stops_converged_within_rtol():
    # min_budget: the protocol's default of 30 candidates (one per simulation here)
    rule = StoppingRule(min_budget=MIN_CANDIDATES, max_budget=2000, rtol=0.01, window=0.3)
    opt = minimise(_quadratic, np.array([0.9, 0.1, 0.1]), rule=rule, seed=3)
    assert opt.converged and opt.stop_reason == "converged"
    assert opt.simulations < 2000 and opt.candidates == opt.simulations
    assert (opt.value - 1.0) / 1.0 < rule.rtol  # the optimum is 1 at OPT
    c, k = opt.candidates, max(math.ceil(0.3 * opt.candidates), OPT.size + 1)
    b = opt.best_so_far
    assert b[c - 1 - k] - b[-1] < 0.01 * b[c - 1 - k]  # the rule, as recorded
    assert list(b) == list(np.minimum.accumulate(opt.history))


def test_an_ever_improving_objective_stops_at_max_budget_unconverged():
    calls = {"n": 0}

    def improving(xs):  # every new candidate 5 % better than the last, wherever it is
        out = []
        for _ in xs:
            calls["n"] += 1
            out.append(0.95 ** calls["n"])
        return out

    rule = StoppingRule(min_budget=6, max_budget=3 * 40, rtol=0.01, window=0.3)
    opt = minimise(improving, np.array([0.5, 0.5]), rule=rule, per_candidate=3)
    assert not opt.converged and opt.stop_reason == "max_budget"
    assert opt.simulations == 120 and opt.candidates == 40


def test_budget_alias_and_defaults():
    fixed = budget_rule(budget=12, n_seeds=3)
    assert (fixed.min_budget, fixed.max_budget) == (12, 12)
    d = budget_rule(n_seeds=8)
    assert (d.min_budget, d.max_budget) == (240, 1200) and d.rtol == 0.01 and d.window == 0.3
    assert budget_rule(max_budget=30, n_seeds=3).min_budget == 30


@pytest.mark.parametrize(
    "kw, field",
    [({"min_budget": 20, "max_budget": 10}, "--min-budget"), ({"rtol": 0.0}, "--rtol"),
     ({"rtol": -1.0}, "--rtol"), ({"window": 1.0}, "--window"),
     ({"budget": 9, "max_budget": 9}, "--budget"), ({"max_budget": 2}, "--max-budget")],
)  # fmt: skip
def test_rule_refuses_bad_limits_naming_the_option(kw, field):
    with pytest.raises(ScenarioError) as err:
        budget_rule(n_seeds=3, **kw)
    assert err.value.field == field


@pytest.mark.parametrize(
    "argv, field",
    [(["--min-budget", "20", "--max-budget", "10"], "--min-budget"),
     (["--rtol", "0"], "--rtol"), (["--rtol", "-0.5"], "--rtol")],
)  # fmt: skip
def test_cli_refuses_bad_limits_before_any_work(argv, field, tmp_path, capsys):
    out = tmp_path / "t.json"
    code = main(["tune", "repaired", "--controller", "pid", "--out", str(out), *argv])
    err = capsys.readouterr().err
    assert code == 2 and field in err and len(err.strip().splitlines()) == 1
    assert not out.exists() and not any(tmp_path.iterdir())
