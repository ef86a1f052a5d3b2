"""Synthetic scenarios of any size, for scaling benchmarks and the runtime-vs-agents figure.

:func:`scaled_scenario` cycles the base scenario's follower models (``A``, nonlinearities,
delays, uncertainty, faults) over ``n_followers`` followers, keeps its leaders, fuzzy sets and
controller constants, and draws a random topology in which every follower is reachable from a
leader (Assumption 1, so ``Omega_1`` of Lemma 6 is invertible). The result goes through the
same validation as a scenario file (:func:`fodesign.scenario.load.scenario_from_data`), and its
``source`` is the YAML of the generated data, so ``Scenario.hash`` identifies it.
"""

from __future__ import annotations

import copy
from collections.abc import Sequence
from pathlib import Path

import numpy as np
import yaml

from fodesign.scenario.load import parse_yaml, scenario_from_data, scenario_text
from fodesign.scenario.model import Scenario

#: Initial states of the copies (not of the first cycle) are moved by up to this much per
#: component, so copies of one model do not start on top of each other.
INITIAL_JITTER = 0.25
#: Largest follower count generated (``fodesign scenario scale``): ~4 MB of YAML, ~400 000
#: states, far beyond what one machine simulates over the paper's horizon.
MAX_FOLLOWERS = 10_000

_PER_FOLLOWER_KEYS = (
    *(f"gamma{k}" for k in range(1, 9)), *(f"kappa{k}" for k in range(1, 6)), "eps1", "eps2",
)  # fmt: skip


def random_topology(
    followers: Sequence[str], leaders: Sequence[str], *, rng: np.random.Generator
) -> list[dict]:
    """Random weighted edges in which every follower is reachable from a leader.

    Each leader feeds one of the first followers of a random order (all leaders matter for the
    hull), every later follower receives from a uniformly chosen earlier one (a random
    recursive tree, depth ~ log Q), and ``Q // 2`` extra follower-to-follower edges add cycles.
    Weights are uniform in [0.5, 1.5].
    """
    q = len(followers)
    order = [followers[int(j)] for j in rng.permutation(q)]
    edges: list[dict] = []
    seen: set[tuple[str, str]] = set()

    def add(src: str, dst: str) -> None:
        seen.add((src, dst))
        edges.append(
            {"source": src, "target": dst, "weight": round(float(rng.uniform(0.5, 1.5)), 3)}
        )

    for k, name in enumerate(leaders):
        add(name, order[k % q])
    for m in range(min(len(leaders), q), q):
        add(order[int(rng.integers(m))], order[m])
    extra, tries = q // 2, 0
    while extra > 0 and q > 1 and tries < 20 * q:
        tries += 1
        a, b = (followers[int(j)] for j in rng.choice(q, size=2, replace=False))
        if (a, b) not in seen:
            add(a, b)
            extra -= 1
    return edges


def scaled_scenario(n_followers: int, *, seed: int = 0, base: str | Path = "paper") -> Scenario:
    """A validated scenario with ``n_followers`` followers cycling ``base``'s follower models.

    Parameters
    ----------
    n_followers : int
        Number of followers ``Q >= 1``; followers are named ``F1..FQ`` and the leaders
        ``L(Q+1)..L(Q+R)`` (the paper numbers leaders after the followers).
    seed : int
        Seed of the topology, the edge weights and the initial-state jitter.
    base : str or Path
        Built-in scenario name or scenario file whose models are cycled.

    Returns
    -------
    Scenario
        Follower ``i`` (0-based) uses base follower ``i mod Q0``'s model; the first ``Q0`` keep
        their initial states, later copies are moved by up to :data:`INITIAL_JITTER`.
        Per-follower controller constants given as lists are cycled the same way. Its
        ``simulation.history`` is the base's, else ``auto`` (the full history when it fits the
        memory, else the short-memory ``soe``, so a large network runs as generated).
    """
    if (
        isinstance(n_followers, bool)
        or not isinstance(n_followers, int)
        or not 1 <= n_followers <= MAX_FOLLOWERS
    ):
        raise ValueError(f"n_followers: expected an integer in [1, {MAX_FOLLOWERS}], "
                         f"got {n_followers!r}")  # fmt: skip
    text, origin = scenario_text(base)
    data = parse_yaml(text, origin)
    if not isinstance(data, dict) or not data.get("followers") or not data.get("leaders"):
        raise ValueError(f"base: expected a scenario with followers and leaders, got {origin}")
    rng = np.random.default_rng(seed)
    base_followers = data["followers"]
    q0 = len(base_followers)

    followers = []
    for i in range(n_followers):
        f = copy.deepcopy(base_followers[i % q0])
        f["name"] = f"F{i + 1}"
        if i >= q0:
            f["initial"] = [
                float(x) + float(rng.uniform(-INITIAL_JITTER, INITIAL_JITTER)) for x in f["initial"]
            ]
        followers.append(f)
    leaders = []
    for k, ld in enumerate(data["leaders"]):
        ld = copy.deepcopy(ld)
        ld["name"] = f"L{n_followers + k + 1}"
        leaders.append(ld)

    controller = copy.deepcopy(data.get("controller", {}))
    for key in _PER_FOLLOWER_KEYS:
        val = controller.get(key)
        if isinstance(val, list):
            controller[key] = [val[i % len(val)] for i in range(n_followers)]
    initial = controller.get("initial")
    if isinstance(initial, dict):  # per-follower initial adaptive states cycle like the gains
        for key, val in initial.items():
            if isinstance(val, list) and val:
                initial[key] = [val[i % len(val)] for i in range(n_followers)]

    out = dict(data)
    out["name"] = f"{data.get('name', 'base')}_x{n_followers}"
    out["description"] = (
        f"Synthetic: {n_followers} followers cycling the models of {origin!s}, random topology "
        f"(seed {seed})."
    )
    out["followers"] = followers
    out["leaders"] = leaders
    out["controller"] = controller
    # a large copy must run as generated: the full history when it fits, else short memory
    simulation = dict(data.get("simulation") or {})
    simulation.setdefault("history", "auto")
    out["simulation"] = simulation
    out["topology"] = {
        "edges": random_topology(
            [f["name"] for f in followers], [ld["name"] for ld in leaders], rng=rng
        )
    }
    source = yaml.safe_dump(out, sort_keys=False)
    return scenario_from_data(out, source=source)
