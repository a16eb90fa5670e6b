"""Where sweep points run: local worker processes, or a Dask cluster.

Local engines (:data:`ENGINES`):

- ``compiled`` (default): the points go to the workers in jobs of up to
  :data:`JOB_SIZE`, ordered so that points sharing a vehicle share a job; each worker runs
  its jobs with :func:`~brakesim.sweep.run_tasks_compiled` (the base scenario parsed
  once, vehicles cached, ``simulate``'s compiled loop).
- ``per_point``: one :func:`~brakesim.sweep.points.run_task` per point, built from the files.

A Dask cluster runs one :func:`~brakesim.sweep.points.run_task` per point. Every engine
gives the same rows; a worker that dies gives rows with ``status = "worker_failed"``.
"""

from __future__ import annotations

import json
import sys
from collections.abc import Callable, Mapping, Sequence
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from typing import Any

from brakesim.sweep.points import (
    failure_row,
    run_task,
    run_tasks_compiled,
    run_tasks_one_by_one,
)

#: how ``run_sweep`` runs its points locally
ENGINES = ("compiled", "per_point")
#: most points in one job of the ``compiled`` engine
JOB_SIZE = 32

OnRow = Callable[[dict], None]


def _vehicle_overrides(task: Mapping[str, Any]) -> tuple[str, ...]:
    """The overrides of a task that change its compiled vehicle, as sortable text."""
    over = {**task["fixed"], **task["overrides"]}
    return tuple(sorted(json.dumps([k, v], sort_keys=True, default=str)
                        for k, v in over.items()
                        if k in ("model", "sim.dt_s") or k.split(".")[0] in ("vehicle",
                                                                            "actuator")))


def split_into_jobs(tasks: Sequence[dict], workers: int, job_size: int) -> list[list[dict]]:
    """Tasks in jobs of at most ``job_size``, at least one job per worker, ordered by the
    overrides that change the vehicle (so that a worker's cached vehicle serves many)."""
    ordered = sorted(tasks, key=_vehicle_overrides)
    size = max(1, min(job_size, -(-len(ordered) // max(workers, 1))))
    return [ordered[i:i + size] for i in range(0, len(ordered), size)]


def _compile_once_here() -> None:
    """Compile the stepping loop in this process, not once in every worker (a failure
    here is left to the points, which then fail as rows)."""
    try:
        from brakesim import sim
        from brakesim.core import loop, mujoco_c

        if mujoco_c.available() and not loop.compiled_on_disk():
            sim.warm_up()
    except Exception:  # noqa: BLE001
        pass


def _run_pool(jobs: list[list[dict]], run: Callable[[list[dict]], list[dict]], workers: int,
              on_row: OnRow) -> None:
    import multiprocessing as mp

    ctx = mp.get_context("spawn" if sys.platform == "darwin" else "forkserver")
    with ProcessPoolExecutor(max_workers=workers, mp_context=ctx) as pool:
        pending = {pool.submit(run, job): job for job in jobs}
        try:
            while pending:
                done, _ = wait(pending, return_when=FIRST_COMPLETED)
                for fut in done:
                    job = pending.pop(fut)
                    try:
                        rows = fut.result()
                    except Exception as exc:  # the worker process died
                        rows = [failure_row(t, "worker_failed", exc) for t in job]
                    for row in rows:
                        on_row(row)
        except KeyboardInterrupt:
            for fut in pending:
                fut.cancel()
            pool.shutdown(wait=False, cancel_futures=True)
            raise


def run_local(tasks: list[dict], workers: int, on_row: OnRow, *,
              engine: str = "compiled") -> None:
    """Run ``tasks`` with ``engine`` in ``workers`` processes (1: in this process);
    ``on_row(row)`` as each row arrives."""
    if engine == "compiled":
        jobs = split_into_jobs(tasks, workers, JOB_SIZE)
        run = run_tasks_compiled
    elif engine == "per_point":
        jobs = [[t] for t in tasks]
        run = run_tasks_one_by_one
    else:
        raise ValueError(f"engine must be one of {', '.join(ENGINES)}, got {engine!r}")
    if workers <= 1:
        for job in jobs:
            for row in run(job):
                on_row(row)
        return
    if engine == "compiled":
        _compile_once_here()
    _run_pool(jobs, run, workers, on_row)


def run_dask(tasks: list[dict], scheduler: Any, on_row: OnRow) -> None:
    """One :func:`~brakesim.sweep.points.run_task` per task on a Dask cluster:
    ``scheduler`` is its address (``"tcp://127.0.0.1:8786"``) or a ``distributed.Client``."""
    try:
        from distributed import Client, as_completed
    except ImportError:
        raise ValueError("--scheduler needs Dask: pip install 'brakesim[cluster]'") from None

    client = scheduler if isinstance(scheduler, Client) else Client(scheduler)
    try:
        futures = client.map(run_task, tasks,
                             key=[f"brakesim-{t['run_id']}" for t in tasks], pure=False)
        owner = {f.key: t for f, t in zip(futures, tasks, strict=True)}
        for fut in as_completed(futures):
            try:
                row = fut.result()
            except Exception as exc:
                row = failure_row(owner[fut.key], "worker_failed", exc)
            on_row(row)
    finally:
        if client is not scheduler:
            client.close()
