"""Case drawing: SeedSequence(seed).spawn by draw index, grids crossed with the draws."""

from __future__ import annotations

import numpy as np
import pytest

from fodesign.sweep import load_campaign
from fodesign.sweep.draw import apply, base_data, case_at, seed_sequence
from fodesign.sweep.spec import get_at


def test_seed_sequence_is_the_spawned_child():
    for seed, m in ((0, 0), (5, 3), (2**40 + 7, 11)):
        child = np.random.SeedSequence(seed).spawn(m + 4)[m]
        assert (seed_sequence(seed, m).generate_state(8) == child.generate_state(8)).all()


def test_a_case_does_not_depend_on_the_others(tiny):
    camp = load_campaign(tiny)
    forward = [case_at(camp, i).parameters for i in range(camp.n_cases)]
    backward = [case_at(camp, i).parameters for i in reversed(range(camp.n_cases))][::-1]
    assert forward == backward


def test_grid_is_full_factorial_with_common_draws(tiny):
    camp = load_campaign(tiny)  # 2 gamma values x 2 draws
    cases = [case_at(camp, i) for i in range(camp.n_cases)]
    assert [c.draw for c in cases] == [0, 1, 0, 1]
    assert [c.parameters["controller.gamma[3-8]"] for c in cases] == [30, 30, 100, 100]
    # the same draw in every grid cell (common random numbers), different draws differ
    drawn = [
        {k: v for k, v in c.parameters.items() if not k.startswith("controller.gamma")}
        for c in cases
    ]
    assert drawn[0] == drawn[2] and drawn[1] == drawn[3] and drawn[0] != drawn[1]
    with pytest.raises(ValueError, match="index: expected an integer in \\[0, 4\\)"):
        case_at(camp, 4)


def test_draws_follow_their_distributions(tiny):
    camp = load_campaign(tiny)
    c = case_at(camp, 1)
    data = apply(base_data(camp), c.assignments)
    for i in range(5):
        s0 = get_at(data, ("followers", i, "initial"))
        assert len(s0) == 3 and -2 <= s0[0] <= 2 and 0 <= s0[2] <= 10
        assert s0 == [c.parameters[f"followers.{i}.initial.{k}"] for k in range(3)]
        fault = get_at(data, ("followers", i, "faults", 0))
        assert 0.05 <= fault["start"] <= 0.1 and 0.15 <= fault["end"] <= 0.2
        # a choice of forms is written as its options and a pick (one formulation for all
        # cases); the table keeps the form drawn
        forms = [0.2, "cos(2.5*t)"]
        assert fault["bias"] == {"one_of": forms, "pick": fault["bias"]["pick"]}
        assert forms[fault["bias"]["pick"]] == c.parameters[f"followers.{i}.faults.0.bias"]
        assert all(get_at(data, ("controller", f"gamma{k}")) == 30 for k in range(3, 9))
    # gamma1, gamma2 are not matched by gamma[3-8]
    assert get_at(data, ("controller", "gamma1")) == 1.0
    # shared: one draw, one column; per follower: independent draws, one column each
    assert "controller.sign_k" in c.parameters
    starts = {c.parameters[f"followers.{i}.faults.0.start"] for i in range(5)}
    assert len(starts) == 5


def test_draws_match_numpy_directly(tiny):
    """Case 1's first numbers are rng.uniform on the spawned child, in file order."""
    camp = load_campaign(tiny)
    rng = np.random.default_rng(np.random.SeedSequence(5).spawn(2)[1])
    first = rng.uniform([-2, -2, 0], [2, 2, 10], 3)
    got = [case_at(camp, 1).parameters[f"followers.0.initial.{k}"] for k in range(3)]
    assert got == [float(x) for x in first]
