"""Simulated steps per wall second over a 1,000-stop sweep: local processes and batched.

The sweep: 1,000 full-car stops on dry asphalt from 40-60 km/h (seeded uniform speeds), no
ABS (pedal step at 0.2 s, 2500 / 1200 N m), 0.5 s settling, ending 0.5 s after standstill.
Three figures measured in this run, one after the other:

- bare ``mj_step`` on one core, the same model with the brakes applied (the reference rate);
- ``brakesim.sweep`` locally: one process per core, ``sim.simulate`` per stop;
- ``brakesim.batch.run_batch_parallel``: one process per core, each stepping its stops in a
  ``mujoco.batch`` with numpy tyres.

Steps count settling steps too. ``--stops N`` runs a smaller sweep.

    python benchmarks/sweep_throughput.py [--stops 1000] [--skip-local]
"""

from __future__ import annotations

import argparse
import os
import random
import tempfile
import time
from pathlib import Path

import mujoco

from brakesim.batch import run_batch_parallel
from brakesim.runner import prepare
from brakesim.scenario import load_scenario
from brakesim.sweep import run_sweep, sweep_from_dict

ROOT = Path(__file__).resolve().parent.parent
BASE = ROOT / "scenarios" / "dry_100kmh_no_abs.yaml"


def bare_rate(n: int = 20000) -> float:
    """mj_step per second on one core, full car braked (wheel friction loss 800 N m)."""
    kw = prepare(load_scenario(BASE))
    veh = kw["vehicle"]
    m = veh.model
    d = mujoco.MjData(m)
    veh.set_speed(d, 50 / 3.6)
    for w in veh.wheels:
        m.dof_frictionloss[w.spin_dof] = 800.0
    t = time.perf_counter()
    for _ in range(n):
        mujoco.mj_step(m, d)
    return n / (time.perf_counter() - t)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--stops", type=int, default=1000)
    ap.add_argument("--skip-local", action="store_true")
    args = ap.parse_args()
    rng = random.Random(1)
    speeds = [round(rng.uniform(40, 60), 3) for _ in range(args.stops)]
    cores = os.cpu_count() or 1
    bare = bare_rate()
    print(f"bare mj_step, 1 core: {bare:,.0f} steps/s")
    settle = 500
    if not args.skip_local:
        spec = sweep_from_dict({"base": str(BASE), "grid": {"v0_kmh": speeds}})
        with tempfile.TemporaryDirectory() as tmp:
            t = time.perf_counter()
            table = run_sweep(spec, tmp, workers=cores, progress=False, plots=False)
            wall = time.perf_counter() - t
        steps = sum(r["steps"] + settle for r in table.rows if r["status"] == "ok")
        print(f"local sweep ({cores} processes): {len(table.rows)} stops in {wall:.1f} s, "
              f"{steps / wall:,.0f} steps/s = {steps / wall / bare:.2f} x bare")
    scenarios = [load_scenario(BASE, [f"v0_kmh={v}"]) for v in speeds]
    t = time.perf_counter()
    results = run_batch_parallel(scenarios, workers=cores)
    wall = time.perf_counter() - t
    steps = sum(r.steps + settle for r in results)
    print(f"batched ({cores} processes): {len(results)} stops in {wall:.1f} s, "
          f"{steps / wall:,.0f} steps/s = {steps / wall / bare:.2f} x bare")


if __name__ == "__main__":
    main()
