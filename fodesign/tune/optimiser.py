"""The tuner's optimiser and its stopping rule (issue 21): the same for every controller.

:func:`minimise` searches the unit cube: the start, a Latin hypercube, then bounded
Nelder--Mead restarted with a halved simplex, until :class:`StoppingRule` stops it.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from fodesign.errors import ScenarioError, echo
from fodesign.options import integer
from fodesign.tune.draws import BLOWUP_PENALTY, EXPLORE_SHARE, OPTIMISER_SEED

__all__ = [
    "MAX_CANDIDATES", "MIN_CANDIDATES", "OPTIMISER", "RTOL", "WINDOW", "Optimum",
    "StoppingRule", "budget_rule", "minimise",
]  # fmt: skip

OPTIMISER = (
    "the scenario's values, then a Latin hypercube (scipy.stats.qmc, 40 % of the minimum "
    "budget's candidates, one parallel batch), then scipy.optimize.minimize(method="
    "'Nelder-Mead') with bounds from the best point, restarted with a halved simplex, until the "
    "stopping rule (best-so-far improved by < rtol over the last window of the candidates, "
    "after min_budget) or max_budget simulations; all in the unit cube of the parameters (log "
    "scale where marked)"
)


@dataclass(frozen=True)
class StoppingRule:
    """When the tuner stops (issue 21): the same rule and limits for every controller.

    After every batch of candidates, once at least ``min_budget`` simulations are spent, the
    tuner stops *converged* when the best-so-far objective ``b`` improved by less than ``rtol``
    (relative) over the last ``window`` fraction of the candidates:
    ``b[c - 1 - k] - b[c - 1] < rtol |b[c - 1 - k]|`` with ``k = ceil(window c)`` of ``c``
    candidates, and ``k`` at least one Nelder--Mead simplex (``d + 1`` candidates in ``d``
    parameters: a simplex that has not moved yet is no evidence of convergence -- measured: on
    a 3-parameter quadratic the bare rule stopped at 10 candidates, 68 % above the optimum). A
    best-so-far at or above ``ceiling`` (a blow-up score) never counts as converged. It stops
    *unconverged* when the next candidate would exceed ``max_budget``. Budgets are simulations
    (candidates times tuning seeds).
    """

    min_budget: int
    max_budget: int
    rtol: float = 0.01
    window: float = 0.3
    ceiling: float = math.inf

    def __post_init__(self) -> None:
        if not (isinstance(self.rtol, int | float) and math.isfinite(self.rtol)
                and self.rtol > 0):  # fmt: skip
            raise ScenarioError("--rtol", f"expected a number > 0, got {echo(self.rtol)}")
        if not (isinstance(self.window, int | float) and 0 < self.window < 1):
            raise ScenarioError("--window", f"expected a fraction in (0, 1), got "
                                            f"{echo(self.window)}")  # fmt: skip
        integer(self.min_budget, "--min-budget", lo=1)
        integer(self.max_budget, "--max-budget", lo=1)
        if self.min_budget > self.max_budget:
            msg = f"expected at most --max-budget ({self.max_budget}), got {self.min_budget}"
            raise ScenarioError("--min-budget", msg)

    def satisfied(self, best_so_far: Sequence[float], *, min_window: int = 1) -> bool:
        """Whether the curve's last ``window`` fraction (at least ``min_window`` candidates)
        improved by less than ``rtol``."""
        c = len(best_so_far)
        k = max(1, int(min_window), math.ceil(self.window * c))
        if c <= k:
            return False
        old, new = float(best_so_far[c - 1 - k]), float(best_so_far[-1])
        if not math.isfinite(new) or new >= self.ceiling:
            return False
        return old - new < self.rtol * abs(old)

    def as_dict(self) -> dict:
        """The rule as recorded in a tune file."""
        return {"min_budget": self.min_budget, "max_budget": self.max_budget, "rtol": self.rtol,
                "window": self.window}  # fmt: skip


#: Defaults of the rule (issue 21): 1 % over the last 30 % of the candidates.
RTOL, WINDOW = 0.01, 0.3
#: Default limits in candidates (times the tuning seeds: the budgets in simulations).
MIN_CANDIDATES, MAX_CANDIDATES = 30, 150


def budget_rule(*, budget: int | None = None, min_budget: int | None = None,
                max_budget: int | None = None, n_seeds: int, rtol: float = RTOL,
                window: float = WINDOW) -> StoppingRule:  # fmt: skip
    """The stopping rule from the options (``budget`` = a fixed budget: ``min = max = budget``).

    Without limits, :data:`MIN_CANDIDATES` and :data:`MAX_CANDIDATES` candidates; one limit
    alone clips the other's default to it. Every budget must fit one candidate (``n_seeds``).
    """
    if budget is not None:
        if min_budget is not None or max_budget is not None:
            raise ScenarioError("--budget", "expected either --budget (a fixed budget) or "
                                            "--min-budget/--max-budget, got both")  # fmt: skip
        min_budget = max_budget = integer(budget, "--budget", lo=n_seeds)
    for name, v in (("--min-budget", min_budget), ("--max-budget", max_budget)):
        if v is not None:
            integer(v, name, lo=n_seeds)
    if min_budget is None:
        min_budget = MIN_CANDIDATES * n_seeds
        min_budget = min_budget if max_budget is None else min(min_budget, max_budget)
    if max_budget is None:
        max_budget = max(MAX_CANDIDATES * n_seeds, min_budget)
    return StoppingRule(int(min_budget), int(max_budget), rtol=rtol, window=window,
                        ceiling=BLOWUP_PENALTY)  # fmt: skip


@dataclass(frozen=True)
class Optimum:
    """What :func:`minimise` found: the best point and how the search went."""

    x: np.ndarray
    value: float
    history: tuple[float, ...]
    best_so_far: tuple[float, ...]
    simulations: int
    converged: bool
    stop_reason: str

    @property
    def candidates(self) -> int:
        """Distinct points evaluated."""
        return len(self.history)


class _Stop(Exception):
    """The rule or the budget ends the search (ends the current Nelder--Mead run)."""


def minimise(
    evaluate: Callable[[list[np.ndarray]], list[float]],
    x0: np.ndarray,
    *,
    rule: StoppingRule,
    per_candidate: int = 1,
    seed: int | None = None,
    on_batch: Callable[[int, float], object] | None = None,
) -> Optimum:
    """Minimise over the unit cube: ``x0``, a Latin hypercube, Nelder--Mead with restarts.

    Parameters
    ----------
    evaluate : callable
        ``evaluate(points) -> values``: a batch of new points of ``[0, 1]^d`` (evaluated
        together, e.g. in parallel), each worth ``per_candidate`` simulations.
    x0 : array
        The start (the scenario's own values), evaluated first.
    rule : StoppingRule
        When to stop (the same for every controller).
    per_candidate : int
        Simulations per candidate (the tuning seeds).
    seed : int, optional
        Seed of the Latin hypercube (default :data:`OPTIMISER_SEED`).
    on_batch : callable, optional
        ``on_batch(simulations, best)`` after each batch.

    Returns
    -------
    Optimum
        The best point, its value, every candidate's value, the best-so-far curve, and why
        the search stopped: ``"converged"``, ``"max_budget"`` or ``"simplex collapsed"``.
    """
    from scipy.optimize import minimize
    from scipy.stats import qmc

    cache: dict[tuple, float] = {}
    history: list[float] = []
    curve: list[float] = []
    x0 = np.clip(np.asarray(x0, dtype=float), 0.0, 1.0)
    st = {"sims": 0, "best": math.inf, "x": x0, "reason": None}
    per = int(per_candidate)
    d = x0.size

    def batch(xs: Sequence[np.ndarray]) -> list[float]:
        xs = [np.clip(np.asarray(x, dtype=float), 0.0, 1.0) for x in xs]
        keys = [tuple(np.round(x, 12)) for x in xs]
        new, seen = [], set()
        for i, key in enumerate(keys):
            if key not in cache and key not in seen:
                new.append(i)
                seen.add(key)
        room = (rule.max_budget - st["sims"]) // per
        if len(new) > room:  # evaluate what fits, then stop
            new = new[:room]
            st["reason"] = "max_budget"
        if new:
            vals = evaluate([xs[i] for i in new])
            st["sims"] += len(new) * per
            for i, j in zip(new, vals, strict=True):
                cache[keys[i]] = float(j)
                history.append(float(j))
                if j < st["best"]:
                    st["best"], st["x"] = float(j), xs[i]
                curve.append(st["best"])
            if on_batch is not None:
                on_batch(st["sims"], st["best"])
        if (
            st["reason"] is None
            and st["sims"] >= rule.min_budget
            and rule.satisfied(curve, min_window=d + 1)
        ):
            st["reason"] = "converged"
        if st["reason"] is not None:
            raise _Stop
        return [cache[key] for key in keys]

    try:
        batch([x0])
        # the space-filling start: a Latin hypercube of EXPLORE_SHARE of the minimum budget's
        # candidates, one batch (every worker busy), before Nelder--Mead refines the best point
        m = max(1, int(EXPLORE_SHARE * (rule.min_budget // per)))
        batch(list(qmc.LatinHypercube(d=d, seed=OPTIMISER_SEED if seed is None
                                      else seed).random(m)))  # fmt: skip
        scale = 0.25
        while scale > 1e-3:
            start = st["x"]
            minimize(lambda x: batch([x])[0], start, method="Nelder-Mead",
                     bounds=[(0, 1)] * d,
                     options={"initial_simplex": _simplex(start, scale), "xatol": 1e-3,
                              "fatol": 1e-6, "maxfev": 10**6})  # fmt: skip
            scale /= 2
        st["reason"] = "simplex collapsed"
    except _Stop:
        pass
    return Optimum(
        x=st["x"], value=st["best"], history=tuple(history), best_so_far=tuple(curve),
        simulations=st["sims"], converged=st["reason"] == "converged"
        or (st["reason"] == "simplex collapsed" and rule.satisfied(curve, min_window=d + 1)),
        stop_reason=st["reason"],
    )  # fmt: skip


def _simplex(x: np.ndarray, scale: float) -> np.ndarray:
    """Nelder--Mead's start: ``x`` and one step of ``scale`` per axis, inward at a bound."""
    pts = [x.copy()]
    for k in range(len(x)):
        p = x.copy()
        p[k] = x[k] + scale if x[k] + scale <= 1.0 else x[k] - scale
        pts.append(p)
    return np.array(pts)
