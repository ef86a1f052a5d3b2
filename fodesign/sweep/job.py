"""What crosses the process boundary to a Dask worker, and the row that comes back.

A :class:`CaseJob` is one case of a campaign (its index, draw, table columns and the values it
sets) with the campaign's :class:`RunOptions`, a frozen, picklable value that
:func:`fodesign.sweep.worker.run_case` takes. The row a case returns is a plain dict (it becomes
a pandas/Parquet row at once: the table edge), built only by :func:`case_row`, which lists every
column once, in the order of the results table.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass

from fodesign.metrics import BAND, TRANSIENT
from fodesign.sweep.draw import base_data, case_at
from fodesign.sweep.spec import METRICS, Campaign


@dataclass(frozen=True)
class RunOptions:
    """The run options of a campaign, once for all its cases.

    ``band`` and ``transient`` are the metrics' settling band and transient window
    (:mod:`fodesign.metrics`); ``samples`` bounds the saved samples per case
    (:func:`~fodesign.sweep.worker.save_every`); ``base_text`` is the base scenario's YAML;
    ``soe_tol`` the campaign's kernel tolerance (None: the base scenario's).
    """

    base_text: str
    t_end: float
    step: float
    method: str
    controller: str
    faults: bool
    seed: int
    samples: int
    history: str
    band: float = BAND
    transient: float = TRANSIENT
    soe_tol: float | str | None = None

    @classmethod
    def of(cls, campaign: Campaign) -> RunOptions:
        """The options of a validated campaign."""
        return cls(base_text=campaign.base_text, t_end=campaign.t_end, step=campaign.step,
                   method=campaign.method, controller=campaign.controller,
                   faults=campaign.faults, seed=campaign.seed, samples=campaign.samples,
                   history=campaign.history, soe_tol=campaign.soe_tol)  # fmt: skip


@dataclass(frozen=True)
class CaseJob:
    """One case as a task payload.

    Attributes
    ----------
    options : RunOptions
        The campaign's run options.
    index, draw : int
        The case's index and Monte Carlo draw (:mod:`fodesign.sweep.draw`).
    parameters : tuple of (column, value)
        The case's table columns, in order (a variant's ``variant`` and its paths first).
    assignments : tuple of (leaf, value)
        The values the case sets on the base scenario (a leaf is a tuple of keys and indices).
    engine : str
        The loop the case runs: the campaign's ``engine``, or under ``auto`` the choice of
        :func:`~fodesign.sweep.runner.plan_engines`.
    """

    options: RunOptions
    index: int
    draw: int
    parameters: tuple[tuple[str, object], ...]
    assignments: tuple[tuple[tuple, object], ...]
    engine: str

    @property
    def columns(self) -> dict[str, object]:
        """The parameter columns as a mapping (in order)."""
        return dict(self.parameters)


def jobs(campaign: Campaign, indices: list[int]) -> list[CaseJob]:
    """The task payload of each case (what :func:`~fodesign.sweep.worker.run_case` takes)."""
    base = base_data(campaign)
    opts = RunOptions.of(campaign)
    out = []
    for i in indices:
        c = case_at(campaign, i, base=base)
        out.append(CaseJob(options=opts, index=c.index, draw=c.draw,
                           parameters=tuple(c.parameters.items()),
                           assignments=tuple((tuple(k), v) for k, v in c.assignments),
                           engine=campaign.engine))  # fmt: skip
    return out


def case_row(
    job: CaseJob,
    *,
    status: str = "error",
    message: str = "",
    success: bool = False,
    blowup_time: float = math.nan,
    blowup_agent: str = "",
    blowup_variable: str = "",
    t_last: float = math.nan,
    metrics: Mapping[str, float | None] | None = None,
    wall_s: float = math.nan,
    solver_s: float = math.nan,
    scenario_sha256: str = "",
    engine: str = "",
    engine_key: str = "",
    engine_compiled: bool = False,
    model_built: bool = False,
) -> dict[str, object]:
    """The results-table row of a case: every column once, in the table's order.

    ``case``, ``draw``, ``seed``, the case's parameter columns, then the outcome (``status``
    in :data:`~fodesign.sweep.worker.STATUSES`, ``success``: the final containment error of
    eqs. (11)-(12) within the band), the blow-up record, the metrics of
    :data:`~fodesign.sweep.spec.METRICS` (``metrics``: the JSON record of
    :class:`~fodesign.metrics.RunMetrics`, None is NaN; all NaN without it), timings,
    the variant's hash and the loop that ran. The defaults are the row of a case that has not
    run (``status: error``).
    """
    measured = {k: _float(metrics[k]) if metrics is not None else math.nan for k in METRICS}
    return {"case": job.index, "draw": job.draw, "seed": job.options.seed, **job.columns,
            "status": status, "message": message, "success": success,
            "blowup_time": blowup_time, "blowup_agent": blowup_agent,
            "blowup_variable": blowup_variable, "t_last": t_last, **measured,
            "wall_s": wall_s, "solver_s": solver_s, "scenario_sha256": scenario_sha256,
            "engine": engine, "engine_key": engine_key, "engine_compiled": engine_compiled,
            "model_built": model_built}  # fmt: skip


def _float(x: object) -> float:
    return math.nan if x is None else float(x)
