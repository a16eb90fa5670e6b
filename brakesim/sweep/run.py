"""``run_sweep``: the points not yet in the journal, run, recorded and tabled; and the
``brakesim sweep`` command."""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from brakesim.sweep.engines import ENGINES, run_dask, run_local
from brakesim.sweep.plots import plot_table
from brakesim.sweep.points import tasks_of
from brakesim.sweep.spec import SweepSpec, load_sweep
from brakesim.sweep.table import (
    JOURNAL,
    RETRY,
    Journal,
    SweepTable,
    format_table,
    json_default,
    read_journal,
    table_columns,
    write_table,
)


class ProgressBar:
    """A one-line progress bar on stderr, only on a terminal."""

    def __init__(self, total: int, enabled: bool) -> None:
        self.total = total
        self.enabled = enabled and sys.stderr.isatty() and total > 0
        self.t0 = time.perf_counter()
        self.done = self.failed = 0

    def update(self, row: Mapping[str, Any]) -> None:
        self.done += 1
        self.failed += row.get("status") != "ok"
        if not self.enabled:
            return
        elapsed = time.perf_counter() - self.t0
        eta = elapsed / self.done * (self.total - self.done)
        n = int(30 * self.done / self.total)
        sys.stderr.write(f"\rsweep: [{'#' * n}{'.' * (30 - n)}] {self.done}/{self.total} "
                         f"({self.failed} not ok) {elapsed:6.1f} s, eta {eta:6.1f} s ")
        sys.stderr.flush()

    def close(self) -> None:
        if self.enabled:
            sys.stderr.write("\n")


def _write_description(spec: SweepSpec, out: Path) -> None:
    """``sweep.json``: what the folder holds a sweep of."""
    (out / "sweep.json").write_text(json.dumps(
        {"name": spec.name, "source": spec.source, "base": str(spec.base),
         "set": dict(spec.fixed), "swept": list(spec.swept), "points": len(spec.points)},
        indent=2, default=json_default))


def run_sweep(
    spec: SweepSpec | str | Path,
    out_dir: str | Path,
    *,
    workers: int | None = None,
    scheduler: Any = None,
    limit: int | None = None,
    progress: bool = True,
    plots: bool = True,
    engine: str = "compiled",
) -> SweepTable:
    """Run a sweep (skipping the runs already in ``out_dir``'s journal) and return its table.

    Args:
        spec: a :class:`SweepSpec` or the path of a sweep file.
        out_dir: folder of ``runs.jsonl``, ``sweep.csv``, ``sweep.parquet``, ``sweep.png``.
        workers: local processes (default: the CPU count); 1 runs in this process.
        scheduler: a Dask scheduler address (``"tcp://127.0.0.1:8786"``) or a
            ``distributed.Client``; the runs then go to that cluster.
        limit: run at most this many of the points (in order).
        progress: a progress bar on stderr when it is a terminal.
        plots: write ``sweep.png``.
        engine: how the points run locally (:mod:`brakesim.sweep.engines`):
            ``"compiled"`` (default; cached scenarios and vehicles, ``simulate``'s compiled
            loop) or ``"per_point"`` (each point built from the files). The rows are the
            same with both, and on a Dask cluster.
    """
    if engine not in ENGINES:
        raise ValueError(f"engine must be one of {', '.join(ENGINES)}, got {engine!r}")
    if not isinstance(spec, SweepSpec):
        spec = load_sweep(spec)
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    points = list(spec.points[:limit] if limit is not None else spec.points)
    done = {k: v for k, v in read_journal(out).items() if v.get("status") not in RETRY}
    tasks = tasks_of(spec, [p for p in points if p.run_id not in done])
    _write_description(spec, out)
    journal = Journal(out)
    bar = ProgressBar(len(tasks), progress)
    new: dict[str, dict] = {}

    def on_row(row: dict) -> None:
        journal.append(row)
        new[row["run_id"]] = row
        bar.update(row)

    t0 = time.perf_counter()
    try:
        if tasks and scheduler is not None:
            run_dask(tasks, scheduler, on_row)
        elif tasks:
            run_local(tasks, workers or os.cpu_count() or 1, on_row, engine=engine)
    finally:
        journal.close()
        bar.close()
    wall = time.perf_counter() - t0
    rows_by_id = {**done, **new}
    rows = sorted((rows_by_id[p.run_id] for p in points if p.run_id in rows_by_id),
                  key=lambda r: r["index"])
    table = SweepTable(rows=rows, columns=table_columns(rows, spec.swept), swept=spec.swept,
                       out_dir=out, wall_time_s=wall, ran=len(new))
    write_table(table, out)
    if plots:
        plot_table(table, out / "sweep.png")
    return table


def main(args: argparse.Namespace) -> int:
    """``brakesim sweep SWEEP.yaml [--out DIR] [--workers N] [--scheduler ADDR] [--limit N]
    [--engine compiled|per_point] [--quiet]``: exit status 0 when every run is ``ok``, 1
    otherwise, 130 when interrupted (the journal keeps the finished runs)."""
    spec = load_sweep(args.sweep)
    out = Path(args.out) if args.out else Path("runs") / f"sweep_{spec.name}"
    try:
        table = run_sweep(spec, out, workers=args.workers, scheduler=args.scheduler,
                          limit=args.limit, progress=not args.quiet,
                          engine=getattr(args, "engine", "compiled"))
    except KeyboardInterrupt:
        print(f"interrupted; finished runs are in {out / JOURNAL}; re-run to resume",
              file=sys.stderr)
        return 130
    print(format_table(table))
    files = [p.name for p in (out / "sweep.csv", out / "sweep.parquet", out / "sweep.png",
                              out / "locks.png")
             if p.is_file()]
    print(f"  outputs in {out}/ ({', '.join([*files, JOURNAL])})")
    return 0 if all(r.get("status") == "ok" for r in table.rows) else 1
