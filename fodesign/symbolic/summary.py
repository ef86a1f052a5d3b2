"""Model summary for ``fodesign model``: sizes, layout, rules, instruction counts, basis rank."""

from __future__ import annotations

from fodesign.scenario.model import Scenario
from fodesign.symbolic.agents import plant_function
from fodesign.symbolic.controller import controller_law, follower_controller, in_neighbors
from fodesign.symbolic.fuzzy import basis_conditioning, basis_function, footprint_violations
from fodesign.symbolic.network import _follower_key, layout_of


def model_summary(scenario: Scenario, *, faults: bool = True, samples: int = 2000) -> dict:
    """Sizes and costs of the symbolic model, as plain JSON-ready values.

    Parameters
    ----------
    scenario : Scenario
    faults : bool
        Count the plant instructions with the fault windows built in.
    samples : int
        Samples of the state box for the fuzzy-basis rank and condition
        (:func:`~fodesign.symbolic.fuzzy.basis_conditioning`).

    Returns
    -------
    dict
        ``states`` (per agent: plant/leader, observer, adaptive, total), ``total_states``,
        ``layout`` (``[start, stop)`` of each block), ``n_rules``, ``rule_base``,
        ``instructions`` (``Function.n_instructions()`` of each follower's controller and plant,
        the shared law and the fuzzy basis), ``in_neighbors``, ``fuzzy`` (rank, condition and
        footprint check of the bases on ``scenario.state_box``).
    """
    lay = layout_of(scenario)
    n = scenario.n_state
    states: dict[str, dict[str, int]] = {}
    for f in scenario.followers:
        states[f.name] = {
            "plant": n, "observer": n, "adaptive": lay.n_adaptive, "total": 2 * n + lay.n_adaptive,
        }  # fmt: skip
    for ld in scenario.leaders:
        states[ld.name] = {"leader": n, "total": n}

    law = controller_law(scenario)
    ctrl_cache: dict[tuple, int] = {}
    plant_cache: dict[tuple, int] = {}
    ctrl, plant, neighbours = {}, {}, {}
    for i, f in enumerate(scenario.followers):
        nb = in_neighbors(scenario, i)
        # the count depends only on the neighbour counts and the constants folded in
        key = (len(nb.followers), len(nb.leaders), nb.follower_weights, nb.leader_weights,
               tuple(scenario.controller.gamma[i]))  # fmt: skip
        if key not in ctrl_cache:
            ctrl_cache[key] = follower_controller(scenario, i, law=law).n_instructions()
        ctrl[f.name] = ctrl_cache[key]
        pkey = _follower_key(f, faults)
        if pkey not in plant_cache:
            plant_cache[pkey] = plant_function(f, n, faults=faults).n_instructions()
        plant[f.name] = plant_cache[pkey]
        neighbours[f.name] = {
            "followers": [scenario.followers[j].name for j in nb.followers],
            "leaders": [scenario.leaders[k].name for k in nb.leaders],
        }

    cond = basis_conditioning(scenario.fuzzy, scenario.state_box, samples=samples)
    return {
        "scenario": scenario.name,
        "hash": scenario.hash,
        "n_followers": scenario.n_followers,
        "n_leaders": scenario.n_leaders,
        "n_state": n,
        "rule_base": scenario.fuzzy.rule_base,
        "n_sets": scenario.fuzzy.n_sets,
        "n_rules": scenario.fuzzy.n_rules,
        "states": states,
        "states_per_follower": 2 * n + lay.n_adaptive,
        "adaptive_per_follower": lay.n_adaptive,
        "total_states": lay.size,
        "layout": {
            "plants": [0, lay.leader_offset],
            "leaders": [lay.leader_offset, lay.observer_offset],
            "observers": [lay.observer_offset, lay.adaptive_offset],
            "adaptive": [lay.adaptive_offset, lay.size],
        },
        "instructions": {
            "controller": ctrl,
            "plant": plant,
            "controller_law": law.n_instructions(),
            "fuzzy_basis": basis_function(scenario.fuzzy).n_instructions(),
        },
        "in_neighbors": neighbours,
        "fuzzy": {
            "samples": cond.samples,
            "rtol": cond.rtol,
            "rank_lower": cond.rank_lower,
            "rank_upper": cond.rank_upper,
            "cond_lower": cond.cond_lower,
            "cond_upper": cond.cond_upper,
            "footprint_violations": [list(v) for v in footprint_violations(scenario.fuzzy)],
        },
        "faults": faults,
    }
