"""Cost per physics step of brakesim's loop against a bare ``mj_step`` on the same model.

Runs, in one process and interleaved (so machine load hits both alike):

- bare: ``mujoco.mj_step`` on the full car with the wheels rolling at 100 km/h and no
  forces applied (the floor: MuJoCo's own cost for this model), and the same with 300 N m
  of brake friction on every wheel joint (MuJoCo's cost once the brakes act);
- brakesim: ``simulate`` on the same model, four tyres, a constant sub-lock brake demand,
  no controller, logging every step: Burckhardt with the compiled contact step (numba),
  Burckhardt on the plain-Python reference path, and Magic Formula (plain Python); and
  the compiled Burckhardt run rolling with no brake (MuJoCo's cost then equals bare).

Prints microseconds per step (median of the repeats) and the ratio brakesim / bare.
Usage: ``python benchmarks/step_cost.py [--steps N] [--repeats R] [--model full_car]``.
"""

from __future__ import annotations

import argparse
import statistics
import time
from pathlib import Path

import mujoco

from brakesim import RunOptions, Vehicle, simulate
from brakesim.tyre import Burckhardt, MagicFormula

TIR = Path(__file__).resolve().parent.parent / "models" / "tyres" / "PacejkaBook_Defaults.tir"


def bare_step_us(vehicle: Vehicle, steps: int, brake_nm: float = 0.0) -> float:
    """mj_step of the same model, wheels rolling at 100 km/h; ``brake_nm`` > 0 puts that
    friction torque on every wheel joint (the braked model's constraint cost)."""
    m = vehicle.model
    d = vehicle.new_data()
    saved = m.dof_frictionloss.copy()
    for w in vehicle.wheels:
        m.dof_frictionloss[w.spin_dof] = brake_nm
    vehicle.set_speed(d, 27.8)
    mujoco.mj_forward(m, d)
    t0 = time.perf_counter()
    for _ in range(steps):
        mujoco.mj_step(m, d)
    cost = (time.perf_counter() - t0) / steps * 1e6
    m.dof_frictionloss[:] = saved
    return cost


def brakesim_step_us(vehicle: Vehicle, tyre, steps: int, accelerate, brake_nm=300.0) -> float:
    nw = len(vehicle.wheel_names)
    demand = [brake_nm] * nw
    res = simulate(
        vehicle=vehicle, tyre=tyre, road="dry_asphalt", v0_mps=27.8,
        duration_s=steps * vehicle.dt_s, brake=lambda t: demand,
        options=RunOptions(settle_s=0.0, accelerate=accelerate),
    )
    return res.wall_time_s / res.steps * 1e6


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=5000)
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--model", default="full_car")
    args = ap.parse_args()
    vehicle = Vehicle(args.model)
    rolling: list[float] = []
    tyres = {
        "burckhardt, compiled": (Burckhardt("dry_asphalt"), True),
        "burckhardt, python": (Burckhardt("dry_asphalt"), False),
        "magic formula, python": (MagicFormula.from_tir(TIR), False),
    }
    brakesim_step_us(vehicle, Burckhardt("dry_asphalt"), 10, True)  # compile once
    bare: list[float] = []
    braked: list[float] = []
    ours: dict[str, list[float]] = {k: [] for k in tyres}
    for _ in range(args.repeats):
        bare.append(bare_step_us(vehicle, args.steps))
        braked.append(bare_step_us(vehicle, args.steps, brake_nm=300.0))
        rolling.append(brakesim_step_us(vehicle, Burckhardt("dry_asphalt"), args.steps, True,
                                        brake_nm=0.0))
        for name, (tyre, fast) in tyres.items():
            ours[name].append(brakesim_step_us(vehicle, tyre, args.steps, fast))
    b = statistics.median(bare)
    print(f"model {args.model}: {args.steps} steps x {args.repeats} repeats, dt = "
          f"{vehicle.dt_s * 1e3:g} ms")
    bb = statistics.median(braked)
    print(f"  bare mj_step{'':30s}{b:7.2f} us/step")
    print(f"  bare mj_step, brakes on{'':19s}{bb:7.2f} us/step   ratio {bb / b:5.2f}")
    ro = statistics.median(rolling)
    print(f"  brakesim, 4 tyres, compiled, no brake   {ro:7.2f} us/step   ratio {ro / b:5.2f}")
    for name, values in ours.items():
        o = statistics.median(values)
        print(f"  brakesim, 4 tyres, {name:<22s}{o:7.2f} us/step   ratio {o / b:5.2f}"
              f"   ({o / bb:4.2f} x braked)")


if __name__ == "__main__":
    main()
