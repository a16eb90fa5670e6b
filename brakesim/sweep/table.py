"""The record of a sweep: the journal ``runs.jsonl``, the table and its files.

The journal holds one JSON object per finished run, flushed as it arrives, so that a sweep
that stops (Ctrl-C, a lost machine) keeps what it ran and a re-run into the same folder
skips those run ids (rows whose status is in :data:`RETRY` run again). A failed point is a
row too (``status`` ``error``, ``diverged``, ``worker_failed`` ..., and its ``message``).
The table is written as ``sweep.csv`` and, when pyarrow is installed, ``sweep.parquet``.
"""

from __future__ import annotations

import csv
import json
from collections import Counter
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

JOURNAL = "runs.jsonl"
#: statuses of journal rows that a resumed sweep runs again (the run itself never finished)
RETRY = frozenset({"interrupted", "worker_failed"})


def read_journal(out_dir: str | Path) -> dict[str, dict]:
    """Rows recorded in ``out_dir/runs.jsonl`` by run id (a torn line is ignored)."""
    path = Path(out_dir) / JOURNAL
    rows: dict[str, dict] = {}
    if not path.is_file():
        return rows
    with path.open() as f:
        for line in f:
            line = line.strip()
            if not line:
                continue
            try:
                row = json.loads(line)
            except json.JSONDecodeError:
                continue
            if isinstance(row, dict) and "run_id" in row:
                rows[row["run_id"]] = row
    return rows


def json_default(x: Any) -> Any:
    """numpy scalars as Python numbers, anything else as its text."""
    if hasattr(x, "item"):
        return x.item()
    return str(x)


class Journal:
    """``runs.jsonl`` of ``out_dir`` opened for appending; each row flushed at once."""

    def __init__(self, out_dir: Path) -> None:
        out_dir.mkdir(parents=True, exist_ok=True)
        self.file = (out_dir / JOURNAL).open("a")

    def append(self, row: Mapping[str, Any]) -> None:
        self.file.write(json.dumps(row, default=json_default) + "\n")
        self.file.flush()

    def close(self) -> None:
        self.file.close()


@dataclass
class SweepTable:
    """The rows of a sweep (one dict per run, ordered by point index) and their columns."""

    rows: list[dict[str, Any]]
    columns: list[str]
    swept: tuple[str, ...] = ()
    out_dir: Path | None = None
    wall_time_s: float = 0.0  # wall time of the runs of this call [s]
    ran: int = 0  # runs executed by this call (the rest came from the journal)

    def column(self, name: str) -> list[Any]:
        return [r.get(name) for r in self.rows]

    def by_id(self) -> dict[str, dict[str, Any]]:
        return {r["run_id"]: r for r in self.rows}

    def failures(self) -> list[dict[str, Any]]:
        return [r for r in self.rows if r.get("status") != "ok"]


def table_columns(rows: Sequence[Mapping[str, Any]], swept: Sequence[str]) -> list[str]:
    """Run id, index, the swept paths, status and message first, then every other key in
    the order the rows first hold it."""
    seen = dict.fromkeys(["run_id", "index", *swept, "status", "message"])
    for r in rows:
        for k in r:
            seen.setdefault(k)
    return list(seen)


def _parquet_column(values: list[Any]) -> list[Any]:
    """One type per column: ints among floats become floats, mixed kinds become text."""
    kinds = {type(v) for v in values if v is not None}
    if kinds and kinds <= {int, float} and float in kinds:
        return [None if v is None else float(v) for v in values]
    if len(kinds) > 1:
        return [None if v is None else str(v) for v in values]
    return values


def write_table(table: SweepTable, out_dir: Path) -> list[Path]:
    """``sweep.csv`` and, with pyarrow, ``sweep.parquet``; returns the files written."""
    written = [out_dir / "sweep.csv"]
    with written[0].open("w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=table.columns, extrasaction="ignore")
        w.writeheader()
        for r in table.rows:
            w.writerow({k: ("" if r.get(k) is None else r.get(k)) for k in table.columns})
    try:
        import pyarrow as pa
        import pyarrow.parquet as pq
    except ImportError:
        return written
    columns = {c: _parquet_column(table.column(c)) for c in table.columns}
    pq.write_table(pa.table(columns), out_dir / "sweep.parquet")
    written.append(out_dir / "sweep.parquet")
    return written


def format_table(table: SweepTable) -> str:
    """A short report: counts by status, runs with a locked wheel, the first failures."""
    counts = Counter(r.get("status") for r in table.rows)
    lines = [f"{len(table.rows)} runs ({table.ran} run now in {table.wall_time_s:.1f} s): "
             + ", ".join(f"{n} {s}" for s, n in sorted(counts.items()))]
    locked = [r for r in table.rows if (r.get("locked_wheels") or 0) > 0]
    lines.append(f"  runs with a locked wheel: {len(locked)}")
    for r in table.failures()[:5]:
        lines.append(f"  {r['run_id']} {r.get('status')}: {str(r.get('message'))[:100]}")
    return "\n".join(lines)
