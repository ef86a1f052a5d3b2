"""A campaign's run options, declared once: :class:`~fodesign.sweep.spec.Campaign` holds them
(``campaign.run``, its ``t_end``, ``step``, ... read through) and every
:class:`~fodesign.sweep.job.CaseJob` carries them to a worker."""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

from fodesign.metrics import BAND, TRANSIENT

if TYPE_CHECKING:  # pragma: no cover
    from fodesign.sweep.spec import Campaign

__all__ = ["RUN_FIELDS", "RunOptions"]


@dataclass(frozen=True)
class RunOptions:
    """The run options of a campaign, once for all its cases.

    ``band`` and ``transient`` are the metrics' settling band and transient window
    (:mod:`fodesign.metrics`); ``samples`` bounds the saved samples per case
    (:func:`~fodesign.sweep.worker.save_every`); ``base_text`` is the base scenario's YAML;
    ``soe_tol`` the soe kernel's tolerance: a number, a rule's name (``auto``: from the step
    and the orders, ``fodesign.fde.SOE_TOL_RULES``) or None (the base scenario's, else 1e-10).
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
    soe_tol: float | str | None = None
    band: float = BAND
    transient: float = TRANSIENT

    @classmethod
    def of(cls, campaign: Campaign) -> RunOptions:
        """The options of a validated campaign (it holds them: ``campaign.run``)."""
        return campaign.run


#: The campaign fields a :class:`RunOptions` holds (``band``, ``transient``: the metrics').
RUN_FIELDS = ("base_text", "t_end", "step", "method", "controller", "faults", "seed", "samples",
              "history", "soe_tol")  # fmt: skip
