"""Parameter sweeps: many stops of one base scenario, run locally or on a Dask cluster.

- :mod:`~brakesim.sweep.spec`: the sweep file (base scenario, ``set``, ``grid``,
  ``random``), loaded with ``file:line`` errors, every point checked before any run;
- :mod:`~brakesim.sweep.sampling`: grid combinations, seeded random designs, run ids;
- :mod:`~brakesim.sweep.points`: one point in, one table row out (failures are rows);
- :mod:`~brakesim.sweep.engines`: local worker processes (``compiled``, ``per_point``) or
  a Dask cluster;
- :mod:`~brakesim.sweep.table`: the journal ``runs.jsonl`` (resume), ``sweep.csv``,
  ``sweep.parquet``;
- :mod:`~brakesim.sweep.plots`: ``sweep.png``;
- :mod:`~brakesim.sweep.run`: :func:`run_sweep` and the ``brakesim sweep`` command.

Each point has a stable ``run_id`` (a hash of the base scenario file name and the point's
overrides), so re-running a sweep into the same folder skips the runs already recorded in
its journal. Rows hold the run id, the overrides (one column per dotted path), ``status``
(``ok``, ``diverged``, ``error``, ...), ``message``, the KPIs of
:func:`brakesim.metrics.summarize` flattened (``wheels.FL.max_slip``) and a few stability
figures (``max_yaw_deg``, ``max_lateral_m``, ``locked_wheels``).
"""

from brakesim.sweep.engines import ENGINES
from brakesim.sweep.plots import plot_table
from brakesim.sweep.points import (
    flatten,
    row_from_result,
    run_task,
    run_tasks_compiled,
    stability_figures,
    tasks_of,
)
from brakesim.sweep.run import main, run_sweep
from brakesim.sweep.spec import SweepPoint, SweepSpec, load_sweep, sweep_from_dict, validate_point
from brakesim.sweep.table import JOURNAL, RETRY, SweepTable, format_table, read_journal, write_table

__all__ = [
    "ENGINES",
    "JOURNAL",
    "RETRY",
    "SweepPoint",
    "SweepSpec",
    "SweepTable",
    "flatten",
    "format_table",
    "load_sweep",
    "main",
    "plot_table",
    "read_journal",
    "row_from_result",
    "run_sweep",
    "run_task",
    "run_tasks_compiled",
    "stability_figures",
    "sweep_from_dict",
    "tasks_of",
    "validate_point",
    "write_table",
]
