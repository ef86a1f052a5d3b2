"""Write ``tests/compare/data/fair_golden.json``: synthetic held-out rows of two scenarios and
the ``fair_comparison`` record made of them. The shipped file was made by the dict-returning
code (``fodesign.compare.fair._assemble`` before :class:`~fodesign.compare.result.
FairComparison`, on the tree of commit ce60b99).

    PYTHONPATH=. python tests/compare/make_fair_golden.py

``tests/compare/test_fair_result.py`` checks that :class:`fodesign.compare.result.FairComparison`
built from the same rows gives this dict, byte for byte (run this again only for an intended
change of the ``fair_comparison`` record, and say so in the commit).
"""

from __future__ import annotations

import dataclasses
import json
import math
from pathlib import Path

import numpy as np

from fodesign.compare.protocol import METRICS, QUICK, VARIANTS, compared
from fodesign.compare.tune_files import display_path, shipped_path, tuned_record
from fodesign.tune import TuneResult

OUT = Path(__file__).with_name("data") / "fair_golden.json"
SCENARIOS = ["repaired", "moving"]
EVALUATION = list(range(1000, 1008))


def _rows(rng: np.random.Generator, scale: float, *, blowups: int = 0,
          sparse: bool = False) -> list[dict]:  # fmt: skip
    """One arm's rows: ``blowups`` blown-up seeds first; one run that never settles (settling
    +inf, overshoot NaN); ``sparse``: rejection_onset undefined on all but one seed (a test
    with too few pairs)."""
    rows = []
    for k, case in enumerate(EVALUATION):
        row: dict = {"case": case, "status": "blowup" if k < blowups else "ok", "message": ""}
        for j, m in enumerate(METRICS):
            row[m] = float(scale * (j + 1) * (1.0 + 0.3 * rng.standard_normal()))
        if k == len(EVALUATION) - 1 and not sparse:
            row["settling_time"], row["overshoot_percent"] = math.inf, math.nan
        if sparse and k > 0:
            row["rejection_onset"] = math.nan
        rows.append(row)
    return rows


def inputs() -> dict:
    rng = np.random.default_rng(2026)
    parts = {}
    for s, sc in enumerate(SCENARIOS):
        tuned = {}
        for ctrl in compared():
            path = shipped_path(sc, ctrl)
            res = TuneResult.from_dict(json.loads(path.read_text(encoding="utf-8")))
            res = dataclasses.replace(res, history=res.history[:5])  # a smaller file
            tuned[ctrl] = tuned_record(res, "shipped", display_path(str(path))).to_json()
        rows = {"symbolic": _rows(rng, 1.0), "pid": _rows(rng, 3.0, blowups=s),
                "type1": _rows(rng, 2.0, blowups=3)}  # fmt: skip
        abl = {"full": rows["symbolic"]}
        for v in list(VARIANTS)[1:]:
            abl[v] = _rows(rng, 1.01, sparse=v == "no_sign")
        speed = {"window": [5.0, 10.0], "speed_min": 0.5 + s, "speed_mean": 1.0 + s,
                 "speed_max": 2.0 + s, "displacement": 3.0 + s}  # fmt: skip
        parts[sc] = {"tuned": tuned, "rows": rows, "ablations": abl, "leader_speed": speed}
    return {"scenarios": SCENARIOS, "evaluation": EVALUATION, "parts": parts,
            "source": "shipped", "stability": {"how": "B vs 2B", "compared": 3},
            "wall_time_s": 12.5}  # fmt: skip


def assemble(doc: dict):
    """The comparison of the rows of ``doc`` (:func:`inputs`, or the file's parsed copy)."""
    from fodesign.compare.fair import _assemble
    from fodesign.compare.result import TunedArm

    parts = {sc: {**p, "tuned": {c: TunedArm.from_json(a) for c, a in p["tuned"].items()}}
             for sc, p in doc["parts"].items()}  # fmt: skip
    return _assemble(doc["scenarios"], parts, QUICK, doc["evaluation"], doc["source"],
                     doc["stability"], doc["wall_time_s"])  # fmt: skip


def main() -> None:
    doc = inputs()
    want = assemble(doc).to_json()
    OUT.parent.mkdir(exist_ok=True)
    OUT.write_text(json.dumps({"inputs": doc, "expected": want}) + "\n",
                   encoding="utf-8")  # fmt: skip
    print(f"wrote {OUT} ({OUT.stat().st_size} bytes)")


if __name__ == "__main__":
    main()
