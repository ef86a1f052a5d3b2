"""The results table's columns, declared once: the row of :func:`fodesign.sweep.job.case_row`
is built in this order, and :mod:`fodesign.sweep.store` types the columns from these (what a
stored row must hold, each column's dtype in Parquet).

A row is ``case``, ``draw``, ``seed`` (:data:`INDEX`), the case's parameter columns (a variant's
``variant`` first), the outcome (:data:`OUTCOME`), the metrics
(:data:`fodesign.sweep.spec.METRICS`, floats) and the run (:data:`RUN`).
"""

from __future__ import annotations

__all__ = ["BOOLS", "INDEX", "INTS", "NUMBERS", "OUTCOME", "RUN", "TEXT", "of_type"]

#: Column -> type of its values, in the table's order.
INDEX: dict[str, type] = {"case": int, "draw": int, "seed": int}
OUTCOME: dict[str, type] = {
    "status": str, "message": str, "success": bool, "blowup_time": float, "blowup_agent": str,
    "blowup_variable": str, "t_last": float,
}  # fmt: skip
RUN: dict[str, type] = {
    "wall_s": float, "solver_s": float, "scenario_sha256": str, "engine": str,
    "engine_key": str, "engine_compiled": bool, "model_built": bool,
}  # fmt: skip


def of_type(kind: type) -> tuple[str, ...]:
    """The declared columns holding values of ``kind``, in the table's order."""
    return tuple(k for cols in (INDEX, OUTCOME, RUN) for k, t in cols.items() if t is kind)


#: Integer, yes/no (JSON true/false), text (even when it reads "inf" or "nan") and float
#: columns besides the metrics (every metric is a float).
INTS, BOOLS, TEXT, NUMBERS = of_type(int), of_type(bool), of_type(str), of_type(float)
