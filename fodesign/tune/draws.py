"""The fair comparison's draws and objective: the campaign whose draws are the tuning seeds
(below :data:`EVALUATION_OFFSET`) and the evaluation seeds, the objective ``J`` of one run, and
the protocol's constants (module docstring of :mod:`fodesign.tune`)."""

from __future__ import annotations

import copy
import math
from collections.abc import Sequence

import numpy as np

from fodesign.controller_names import PROPOSED
from fodesign.errors import ScenarioError, echo
from fodesign.options import integer, positive

__all__ = [
    "BLOWUP_PENALTY", "DRAWS_SEED", "EFFORT_WEIGHT", "EVALUATION_OFFSET", "EXPLORE_SHARE",
    "HORIZON", "LEADER_SPREAD", "OBJECTIVE", "OPTIMISER_SEED", "STEP", "case_objective",
    "check_seeds", "draws_campaign",
]  # fmt: skip

#: lambda of the objective: the proposed controller's effort at the shipped gains of
#: ``repaired`` (1.7e4 over 10 s) then weighs about 1/8 of its ITAE (1.35).
EFFORT_WEIGHT = 1e-5
#: Score of a blow-up at t = 0 is twice this; at t = T, once (module docstring).
BLOWUP_PENALTY = 1e6
#: Draw indices from here on are evaluation seeds; tuning seeds lie below.
EVALUATION_OFFSET = 1000
#: Campaign seed of the fair comparison's draws (the date the protocol was fixed).
DRAWS_SEED = 20261215
#: Seed of the optimiser's Latin hypercube (a second seed measures the verdicts' stability).
OPTIMISER_SEED = DRAWS_SEED
#: Share of the minimum budget's candidates spent on the Latin-hypercube start.
EXPLORE_SHARE = 0.4
#: Standard deviation of the leaders' random starts (state units).
LEADER_SPREAD = 0.1
#: Horizon and step of the tuning and evaluation runs (s).
HORIZON, STEP = 10.0, 1e-3
OBJECTIVE = (
    "mean over the tuning seeds of ITAE(max_i dist(s_i, Co{v_k})) + "
    f"{EFFORT_WEIGHT:g} * int sum_i ||u_i||^2 dt; a blow-up at t_b scores "
    f"{BLOWUP_PENALTY:g} * (2 - t_b / T)"
)


# ----------------------------------------------------------------------------- the draws
def draws_campaign(scenario: str, *, controller: str = PROPOSED, t_end: float = HORIZON,
                   step: float = STEP, data: dict | None = None):  # fmt: skip
    """The campaign whose draws are the tuning and evaluation seeds (module docstring).

    ``scenario`` is a built-in name or a file; ``data`` (its parsed YAML, possibly with
    :func:`explicit_defaults` written in) replaces the base text when given. Every saved sample
    is kept (``samples`` = steps + 1): the metrics are taken on the solver's full grid.
    """
    from fodesign.sweep.draw import parsed_base
    from fodesign.sweep.spec import campaign_from_data

    t_end, step = positive(t_end, "--horizon"), positive(step, "--step")
    probe = campaign_from_data({"name": "fair-draws", "base": scenario, "t_end": t_end,
                                "step": step})  # fmt: skip
    base = copy.deepcopy(parsed_base(probe.base_text)) if data is None else data
    vary: dict[str, object] = {}
    starts = np.array([f["initial"] for f in base["followers"]], dtype=float)
    lo, hi = starts.min(axis=0) - 1.0, starts.max(axis=0) + 1.0
    vary["followers.*.initial"] = {"uniform": [lo.tolist(), hi.tolist()]}
    for k, ld in enumerate(base["leaders"]):
        if "initial" in ld:
            vary[f"leaders.{k}.initial"] = {"normal": [list(map(float, ld["initial"])),
                                                       LEADER_SPREAD]}  # fmt: skip
    if all(f.get("faults") for f in base["followers"]):
        draws = {
            "start": {"uniform": [0.3 * t_end, 0.5 * t_end]},
            "end": {"uniform": [0.65 * t_end, 0.85 * t_end]},
            "effectiveness": {"uniform": [0.3, 1.0]},
            "bias": {"choice": [0.2, "cos(2.5*t)"]},
        }
        # only what every first fault writes: a campaign varies no key its base leaves to the
        # default (a fault without ``end`` never clears, and keeps doing so in the draws)
        firsts = [f["faults"][0] for f in base["followers"]]
        vary.update({f"followers.*.faults.0.{k}": v for k, v in draws.items()
                     if all(isinstance(w, dict) and k in w for w in firsts)})  # fmt: skip
    camp = campaign_from_data({
        "name": "fair-draws", "base": scenario, "t_end": t_end, "step": step,
        "method": "pece", "controller": controller, "faults": True, "seed": DRAWS_SEED,
        "cases": 2 * EVALUATION_OFFSET, "vary": vary,
        "samples": int(math.ceil(t_end / step)) + 1,
    })  # fmt: skip
    if data is not None:
        import yaml

        camp = camp.with_run(base_text=yaml.safe_dump(data, sort_keys=False))
    return camp


# ----------------------------------------------------------------------------- objective
def case_objective(row: dict, t_end: float) -> float:
    """``J`` of one campaign row (module docstring): ITAE + lambda effort, or the penalty."""
    status = row.get("status")
    if status == "ok":
        j = float(row["itae"]) + EFFORT_WEIGHT * float(row["control_effort"])
        return min(j, BLOWUP_PENALTY) if math.isfinite(j) else BLOWUP_PENALTY
    tb = row.get("blowup_time")
    tb = float(tb) if status == "blowup" and tb is not None and math.isfinite(tb) else 0.0
    return BLOWUP_PENALTY * (2.0 - min(max(tb / t_end, 0.0), 1.0))


def check_seeds(seeds: object) -> list[int]:
    """Tuning seeds (a count ``k``: ``0 .. k-1``), distinct draw indices below
    :data:`EVALUATION_OFFSET`."""
    if isinstance(seeds, int | np.integer):
        seeds = list(range(int(seeds)))
    if not isinstance(seeds, Sequence) or not seeds:
        raise ScenarioError("--tuning-seeds", f"expected a count or a list of draw indices, "
                                              f"got {echo(seeds)}")  # fmt: skip
    out = [integer(s, f"tuning_seeds[{k}]", lo=0, hi=EVALUATION_OFFSET - 1)
           for k, s in enumerate(seeds)]  # fmt: skip
    if len(set(out)) != len(out):
        raise ScenarioError("--tuning-seeds", f"expected distinct seeds, got {out}")
    return out
