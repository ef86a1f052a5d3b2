"""Results of a campaign on disk: one small file per finished case, one Parquet table.

``DIR/results/case-000012.json`` is written atomically (:func:`fodesign.atomic.write_text`)
the moment case 12 returns, so a killed run loses only the cases in flight, and a rerun computes
only the indices without a file. :meth:`CaseStore.consolidate` gathers them into
``DIR/results.parquet`` (pyarrow), one row per case, sorted by case, at the end of a run and on
an interrupt. Non-finite floats (an ``inf`` settling time) are stored as the strings ``"inf"``,
``"-inf"``, ``"nan"`` in the JSON files (strict JSON has no such numbers) and restored on reading.
"""

from __future__ import annotations

import io
import json
import math
import re
from pathlib import Path

import pandas as pd

from fodesign.atomic import write_bytes, write_text
from fodesign.errors import OutputPathError
from fodesign.sweep.columns import BOOLS, INTS, NUMBERS, TEXT

CASE_FILE = re.compile(r"^case-(\d{6,})\.json$")
_NONFINITE = {"inf": math.inf, "-inf": -math.inf, "nan": math.nan}


def _encode(value: object) -> object:
    if isinstance(value, float) and not math.isfinite(value):
        return "nan" if math.isnan(value) else ("inf" if value > 0 else "-inf")
    return value


class CaseStore:
    """The per-case files of one results folder (module docstring).

    Parameters
    ----------
    root : path
        The campaign's ``--out`` folder; case files go to ``root/results/``.
    fingerprint : str
        The campaign's :attr:`~fodesign.sweep.spec.Campaign.fingerprint`, written into every
        case file; a file of another campaign is not counted as done.
    """

    def __init__(self, root: str | Path, fingerprint: str) -> None:
        self.root = Path(root)
        self.dir = self.root / "results"
        self.fingerprint = fingerprint

    def path(self, case: int) -> Path:
        """The file of case ``case``."""
        return self.dir / f"case-{case:06d}.json"

    def write(self, row: dict) -> Path:
        """Persist one finished case (atomically)."""
        doc = {"fingerprint": self.fingerprint, "row": {k: _encode(v) for k, v in row.items()}}
        return write_text(self.path(int(row["case"])), json.dumps(doc, allow_nan=False) + "\n")

    def _read(self, path: Path) -> dict | None:
        try:
            if path.is_symlink() or path.stat().st_size > MAX_CASE_BYTES:
                return None  # not a file this store wrote: recomputed (and then replaced)
            doc = json.loads(path.read_text(encoding="utf-8"))
        except (OSError, UnicodeDecodeError, ValueError, RecursionError):
            return None  # unreadable: treated as missing, so it is recomputed
        if not isinstance(doc, dict) or doc.get("fingerprint") != self.fingerprint:
            return None
        row = doc.get("row")
        if not isinstance(row, dict):
            return None
        row = {k: _NONFINITE.get(v, v) if isinstance(v, str) and k not in TEXT else v
               for k, v in row.items()}  # fmt: skip
        return row if _valid_row(row) else None

    def rows(self) -> dict[int, dict]:
        """``{case: row}`` of every readable case file of this campaign."""
        out: dict[int, dict] = {}
        if not self.dir.is_dir():
            return out
        for p in sorted(self.dir.iterdir()):
            m = CASE_FILE.match(p.name)
            if m is None:
                continue
            row = self._read(p)
            if row is not None and row.get("case") == int(m.group(1)):
                out[int(m.group(1))] = row
        return out

    def done(self) -> set[int]:
        """Indices of the cases already on disk."""
        return set(self.rows())

    def delete(self, case: int) -> None:
        """Remove one case's file (it will be recomputed)."""
        self.path(case).unlink(missing_ok=True)

    def table(self) -> pd.DataFrame:
        """All stored rows as a DataFrame sorted by case."""
        return frame(list(self.rows().values()))

    def consolidate(self, name: str = "results.parquet") -> pd.DataFrame:
        """Write ``root/<name>`` from the case files (atomically) and return the table."""
        df = self.table()
        buf = io.BytesIO()
        try:
            df.to_parquet(buf, engine="pyarrow", index=False)
        except OSError as exc:  # pragma: no cover - pyarrow's I/O errors
            raise OutputPathError("--out", f"cannot write {name}: {exc}") from None
        write_bytes(self.root / name, buf.getvalue())
        return df


#: Largest case file read back (a row is ~2 KB): anything larger was not written by a sweep.
MAX_CASE_BYTES = 1 << 20


def _valid_row(row: dict) -> bool:
    """Whether a stored row has the columns and types of :func:`~fodesign.sweep.worker.run_case`
    (a file with the right fingerprint but a hand-edited or truncated row is recomputed)."""
    from fodesign.sweep.spec import METRICS
    from fodesign.sweep.worker import STATUSES

    def integer(v: object) -> bool:
        return isinstance(v, int) and not isinstance(v, bool)

    def number(v: object) -> bool:
        return isinstance(v, int | float) and not isinstance(v, bool)

    # required: the case and its status; any other column of a run_case row, of its type
    return (
        integer(row.get("case"))
        and row["case"] >= 0
        and row.get("status") in STATUSES
        and all(integer(row[k]) for k in INTS if k in row)
        and isinstance(row.get("success", False), bool)
        and all(isinstance(row[k], str) for k in TEXT if k in row)
        and all(number(row[k]) for k in (*NUMBERS, *METRICS) if k in row)
    )


def frame(rows: list[dict]) -> pd.DataFrame:
    """Rows (dicts) as a DataFrame sorted by case, one dtype per column.

    A column whose values are all numbers (or missing) is float (``case``, ``draw``, ``seed``
    and ``variant`` int, ``success`` bool); any other column is text, so Parquet stores every column
    with one type.
    """
    df = pd.DataFrame(rows)
    if df.empty:
        return df
    order = ["variant", "case"] if "variant" in df else ["case"]
    df = df.sort_values(order, kind="stable").reset_index(drop=True)
    for col in df.columns:
        vals = df[col]
        if col in (*INTS, "variant"):
            df[col] = vals.astype("int64")
        elif col in BOOLS:
            df[col] = vals.fillna(False).astype(bool)
        elif col in TEXT:
            df[col] = vals.fillna("").astype(str)
        elif all(isinstance(v, int | float) and not isinstance(v, bool) for v in vals):
            df[col] = vals.astype(float)
        else:
            df[col] = vals.map(lambda v: v if isinstance(v, str) else json.dumps(v))
    return df
