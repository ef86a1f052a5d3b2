"""Model summary for ``fodesign model``: sizes, layout, rules, instruction counts, basis rank.

:func:`model_summary` returns plain JSON-ready values (``fodesign model --json``);
:func:`format_summary` prints them as tables for a reader.
"""

from __future__ import annotations

from fodesign.scenario.model import Scenario
from fodesign.scenario.plants import plant_type, value_key
from fodesign.symbolic.agents import plant_function
from fodesign.symbolic.controller import controller_law, follower_controller, in_neighbors
from fodesign.symbolic.fuzzy import basis_conditioning, basis_function, footprint_violations
from fodesign.symbolic.layout import layout_of
from fodesign.symbolic.network import _follower_key


def _instruction_counts(scenario: Scenario, law, faults: bool) -> tuple[dict, dict]:
    """``n_instructions()`` of each follower's controller and plant Function, each distinct
    Function built once."""
    ctrl_cache: dict[tuple, int] = {}
    plant_cache: dict[tuple, int] = {}
    ctrl, plant = {}, {}
    for i, f in enumerate(scenario.followers):
        nb = in_neighbors(scenario, i)
        # the count depends only on the neighbour counts and the constants folded in
        key = (len(nb.followers), len(nb.leaders), nb.follower_weights, nb.leader_weights,
               tuple(scenario.controller.gamma[i]))  # fmt: skip
        if key not in ctrl_cache:
            ctrl_cache[key] = follower_controller(scenario, i, law=law).n_instructions()
        ctrl[f.name] = ctrl_cache[key]
        pkey = (_follower_key(f, faults), value_key(f.faults) if faults else ())  # with numbers
        if pkey not in plant_cache:
            plant_cache[pkey] = plant_function(f, scenario.n_state, faults=faults).n_instructions()
        plant[f.name] = plant_cache[pkey]
    return ctrl, plant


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
        ``dynamics`` (each follower's plant type), ``states`` (per agent: plant/leader,
        observer, adaptive, total), ``total_states``,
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
    ctrl, plant = _instruction_counts(scenario, law, faults)
    neighbours, dynamics = {}, {}
    for i, f in enumerate(scenario.followers):
        nb = in_neighbors(scenario, i)
        neighbours[f.name] = {
            "followers": [scenario.followers[j].name for j in nb.followers],
            "leaders": [scenario.leaders[k].name for k in nb.leaders],
        }
        dynamics[f.name] = plant_type(f.plant)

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
        "dynamics": dynamics,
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


def _table(header: list[str], rows: list[list[object]]) -> list[str]:
    cells = [header, *[[str(c) for c in r] for r in rows]]
    widths = [max(len(r[k]) for r in cells) for k in range(len(header))]
    return ["  ".join(c.ljust(w) for c, w in zip(r, widths, strict=True)).rstrip() for r in cells]


def format_summary(summary: dict) -> str:
    """:func:`model_summary`'s result as readable text: totals, the state layout, and one row per
    agent (dynamics, in-neighbours, states, CasADi instruction counts)."""
    s, ins, fz = summary, summary["instructions"], summary["fuzzy"]
    lines = [
        f"scenario {s['scenario']} (sha256 {s['hash'][:12]}): {s['n_followers']} followers, "
        f"{s['n_leaders']} leaders, {s['n_state']} states each; faults "
        + ("on" if s["faults"] else "off"),
        f"fuzzy system: {s['rule_base']} rule base, {s['n_sets']} sets per component, "
        f"{s['n_rules']} rules; footprint violations: "
        + (", ".join(map(str, fz["footprint_violations"])) or "none"),
        f"fuzzy basis (lower / upper) on {fz['samples']} samples of the state box: rank "
        f"{fz['rank_lower']} / {fz['rank_upper']} of {s['n_rules']}, condition "
        f"{fz['cond_lower']:.3g} / {fz['cond_upper']:.3g}",
        f"closed loop: {s['total_states']} states ({s['states_per_follower']} per follower, "
        f"{s['adaptive_per_follower']} of them adaptive); shared law {ins['controller_law']} "
        f"instructions, fuzzy basis {ins['fuzzy_basis']}",
        "",
    ]
    lines += _table(["block", "start", "stop"],
                    [[k, a, b] for k, (a, b) in s["layout"].items()])  # fmt: skip
    lines.append("")
    rows = []
    for name, st in s["states"].items():
        if name in s["dynamics"]:
            nb = s["in_neighbors"][name]
            rows.append(
                [
                    name,
                    s["dynamics"][name],
                    ", ".join(nb["followers"] + nb["leaders"]) or "-",
                    st["total"],
                    ins["controller"][name],
                    ins["plant"][name],
                ]
            )
        else:
            rows.append([name, "leader", "-", st["total"], "-", "-"])
    lines += _table(["agent", "dynamics", "in-neighbours", "states", "controller instr.",
                     "plant instr."], rows)  # fmt: skip
    return "\n".join(lines)
