"""Cost per physics step of brakesim's loop against a bare ``mj_step`` on the same model.

Runs, in one process and interleaved (so machine load hits both alike):

- bare: ``mujoco.mj_step`` on the full car with the wheels rolling at 100 km/h and no
  forces applied (the floor: MuJoCo's own cost for this model);
- brakesim: ``simulate`` on the same model, four tyres, a constant sub-lock brake demand,
  no controller, logging every step: Burckhardt with the compiled contact step (numba),
  Burckhardt on the plain-Python reference path, and Magic Formula (plain Python).

Prints microseconds per step (median of the repeats) and the ratio brakesim / bare.
Usage: ``python benchmarks/step_cost.py [--steps N] [--repeats R] [--model full_car]``.
"""

from __future__ import annotations

import argparse
import statistics
import time
from pathlib import Path

import mujoco

from brakesim import Vehicle, simulate
from brakesim.tyre import Burckhardt, MagicFormula

TIR = Path(__file__).resolve().parent.parent / "models" / "tyres" / "PacejkaBook_Defaults.tir"


def bare_step_us(vehicle: Vehicle, steps: int) -> float:
    m = vehicle.model
    d = vehicle.new_data()
    vehicle.set_speed(d, 27.8)
    mujoco.mj_forward(m, d)
    t0 = time.perf_counter()
    for _ in range(steps):
        mujoco.mj_step(m, d)
    return (time.perf_counter() - t0) / steps * 1e6


def brakesim_step_us(vehicle: Vehicle, tyre, steps: int, accelerate) -> float:
    nw = len(vehicle.wheel_names)
    demand = [300.0] * nw
    res = simulate(
        vehicle=vehicle, tyre=tyre, road="dry_asphalt", v0_mps=27.8,
        duration_s=steps * vehicle.dt_s, brake=lambda t: demand, settle_s=0.0,
        accelerate=accelerate,
    )
    return res.wall_time_s / res.steps * 1e6


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=5000)
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--model", default="full_car")
    args = ap.parse_args()
    vehicle = Vehicle(args.model)
    tyres = {
        "burckhardt, compiled": (Burckhardt("dry_asphalt"), True),
        "burckhardt, python": (Burckhardt("dry_asphalt"), False),
        "magic formula, python": (MagicFormula.from_tir(TIR), False),
    }
    brakesim_step_us(vehicle, Burckhardt("dry_asphalt"), 10, True)  # compile once
    bare: list[float] = []
    ours: dict[str, list[float]] = {k: [] for k in tyres}
    for _ in range(args.repeats):
        bare.append(bare_step_us(vehicle, args.steps))
        for name, (tyre, fast) in tyres.items():
            ours[name].append(brakesim_step_us(vehicle, tyre, args.steps, fast))
    b = statistics.median(bare)
    print(f"model {args.model}: {args.steps} steps x {args.repeats} repeats, dt = "
          f"{vehicle.dt_s * 1e3:g} ms")
    print(f"  bare mj_step{'':30s}{b:7.2f} us/step")
    for name, values in ours.items():
        o = statistics.median(values)
        print(f"  brakesim, 4 tyres, {name:<22s}{o:7.2f} us/step   ratio {o / b:5.2f}")


if __name__ == "__main__":
    main()
