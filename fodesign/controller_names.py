"""The built-in controller kinds, declared once at the foundation level (issue 22).

:class:`ControllerKind` is every built-in controller id the code compares against: the
simulator registers its loop builders under these values
(:data:`fodesign.simulation.CONTROLLERS`), the tuner its parameters
(:data:`fodesign.tune.TUNABLES`), and the report and the fair comparison read them instead of
spelling ``"symbolic"``. The module constants (:data:`PROPOSED`, :data:`BASELINES`) are the
members' plain strings: they go into campaign YAML, JSON, parquet and tune files, whose shapes
do not change (``yaml.safe_dump`` cannot write an enum member). The registries stay the set a
user may name (a baseline registered later is accepted everywhere); an id in none is an error
naming the field (exit 2): ``--controller`` of ``fodesign simulate`` and ``fodesign tune``, a
campaign's ``controller``.
"""

from __future__ import annotations

from enum import StrEnum

__all__ = ["BASELINES", "COMPILED", "PID", "PROPOSED", "TYPE1", "ControllerKind"]


class ControllerKind(StrEnum):
    """A built-in controller id: the paper's law and its two section-5.2 baselines."""

    #: The paper's controller: observers (6)-(7), law (9), adaptive laws (15)-(17).
    PROPOSED = "symbolic"
    #: The classical PID of section 5.2.
    PID = "pid"
    #: The type-1 Mamdani fuzzy controller of section 5.2.
    TYPE1 = "type1"


#: The proposed controller (the method under test of every comparison).
PROPOSED: str = ControllerKind.PROPOSED.value
PID: str = ControllerKind.PID.value
TYPE1: str = ControllerKind.TYPE1.value
#: The paper's two baselines, in Table 3 order.
BASELINES: tuple[str, ...] = (PID, TYPE1)
#: ``--controller c`` of ``fodesign simulate``: the proposed law compiled to C per follower
#: (built by the CLI, never registered: it needs a compiler run per scenario).
COMPILED = "c"
