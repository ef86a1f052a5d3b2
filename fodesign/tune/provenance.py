"""Where a tune file comes from: its :func:`provenance` record and the
:func:`formulation_sha256` of what it was tuned on (the shipped files' hash check)."""

from __future__ import annotations

import copy
import math
from collections.abc import Sequence

import numpy as np

from fodesign.tune.draws import draws_campaign
from fodesign.tune.optimiser import OPTIMISER, StoppingRule
from fodesign.tune.parameters import TUNABLES, controller_id

__all__ = ["formulation_sha256", "json_ready", "provenance", "scenario_data"]


def json_ready(x: object) -> object:
    """``x`` with numpy scalars as Python numbers and non-finite floats as None (JSON)."""
    if isinstance(x, dict):
        return {k: json_ready(v) for k, v in x.items()}
    if isinstance(x, list | tuple):
        return [json_ready(v) for v in x]
    if isinstance(x, np.floating | np.integer):
        x = x.item()
    if isinstance(x, float) and not math.isfinite(x):
        return None
    return x


def scenario_data(scenario: str) -> dict:
    """The scenario's data as the tuner reads it (the parsed base of its draws campaign)."""
    from fodesign.sweep.draw import parsed_base

    return copy.deepcopy(parsed_base(draws_campaign(scenario).base_text))


def _delete(data: dict, path: str) -> None:
    parts = path.split(".")
    trail, node = [], data
    for seg in parts[:-1]:
        if not isinstance(node, dict) or seg not in node:
            return
        trail.append((node, seg))
        node = node[seg]
    if isinstance(node, dict):
        node.pop(parts[-1], None)
    for parent, seg in reversed(trail):  # prune what the deletion emptied
        if parent[seg] == {}:
            del parent[seg]


def formulation_sha256(scenario: str, controller: str) -> str:
    """SHA-256 of what a tune file was tuned on: the scenario's data with the controller's
    tuned paths (:data:`TUNABLES`) removed, and the controller id.

    Retuning changes only the removed values, so a tuned file keeps its hash; any other edit
    of the scenario (plant, graph, faults, another controller's settings) or another
    controller changes it. Canonical JSON (sorted keys) of ``{"scenario", "controller"}``.
    """
    import hashlib
    import json

    ctrl = controller_id(controller)
    data = scenario_data(scenario)
    n = int(data.get("n_state", len(data["followers"][0]["initial"])))
    for p in TUNABLES.get(ctrl)(n):
        for path in p.paths:
            _delete(data, path)
    text = json.dumps({"scenario": data, "controller": ctrl}, sort_keys=True,
                      separators=(",", ":"), default=str)  # fmt: skip
    return hashlib.sha256(text.encode("utf-8")).hexdigest()


def provenance(scenario: str, controller: str, *, command: str | None, rule: StoppingRule,
               seeds: Sequence[int], seed: int, provisional: bool = False) -> dict:  # fmt: skip
    """Where a tune file comes from: command, budget, seeds, optimiser, versions, hash."""
    import datetime as _dt

    from fodesign.versions import package_versions

    v = package_versions(("fodesign", "casadi", "numpy", "scipy"))
    return {
        "command": command or f"fodesign.tune.tune({scenario!r}, controller={controller!r})",
        "budget": rule.as_dict(), "tuning_seeds": list(seeds), "optimiser": OPTIMISER,
        "optimiser_seed": int(seed), "versions": v,
        "formulation_sha256": formulation_sha256(scenario, controller),
        "provisional": bool(provisional),
        "created": _dt.datetime.now(_dt.UTC).isoformat(timespec="seconds"),
    }  # fmt: skip
