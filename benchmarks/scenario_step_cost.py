"""Whole-run cost per step of shipped scenarios against bare mj_step, in one run.

For each scenario (and a few sensor and controller variants of the headline stop) three
rounds of a bare ``mj_step`` loop on the same model and a whole ``simulate`` call are
interleaved; the best of each (per step, settling included) gives the ratio. Also
prints which loop ran (compiled whole, or per step) and, for reference, the plain-Python
path of the headline stop.

    python benchmarks/scenario_step_cost.py
"""

from __future__ import annotations

import dataclasses
import time
from pathlib import Path

import mujoco

from brakesim.core import loop as core_loop
from brakesim.runner import prepare
from brakesim.scenario import load_scenario
from brakesim.sim import simulate

ROOT = Path(__file__).resolve().parent.parent
CASES = [
    ("dry_100kmh.yaml", []),
    ("dry_100kmh.yaml", ["sensors.omega_noise_radps=0.05"]),
    ("dry_100kmh.yaml", ["sensors.encoder_teeth=96", "sensors.speed_source=estimated"]),
    ("dry_100kmh_no_abs.yaml", ["control.kind=rule_based"]),
    ("rear_relative_slip_front_pid.yaml", []),
    ("dry_100kmh_magic_formula.yaml", []),
    ("split_mu.yaml", []),
    ("braking_in_turn.yaml", []),
    ("snow_100kmh.yaml", []),
]


def bare_us(kw, n: int = 5000) -> float:
    veh = kw["vehicle"]
    m = veh.model
    d = mujoco.MjData(m)
    veh.set_speed(d, kw["v0_mps"])
    t = time.perf_counter()
    for _ in range(n):
        mujoco.mj_step(m, d)
    return (time.perf_counter() - t) / n * 1e6


def run_us(s, **extra) -> tuple[float, float, bool]:
    """(best whole-call us/step, best bare us/step, whether the compiled loop ran)."""
    calls = []
    inner = core_loop.run_steps

    def counting(*a):
        calls.append(1)
        return inner(*a)

    best, bare = float("inf"), float("inf")
    core_loop.run_steps = counting
    try:
        for _ in range(3):
            kw = prepare(s)
            bare = min(bare, bare_us(kw))
            t = time.perf_counter()
            opts = dataclasses.replace(kw["options"], **extra)
            r = simulate(**{**kw, "options": opts})
            w = time.perf_counter() - t
            best = min(best, w / (r.steps + round(kw["options"].settle_s / r.dt_s)) * 1e6)
    finally:
        core_loop.run_steps = inner
    return best, bare, bool(calls)


def main() -> None:
    print(f"{'scenario':58s} {'us/step':>8s} {'bare':>6s} {'ratio':>6s}  loop")
    for name, over in CASES:
        s = load_scenario(ROOT / "scenarios" / name, over)
        simulate(**prepare(s))  # compiled code loaded
        us, bare, fused = run_us(s)
        label = name[:-5] + (" " + " ".join(over) if over else "")
        print(f"{label:58.58s} {us:8.2f} {bare:6.2f} {us / bare:6.2f}  "
              f"{'compiled' if fused else 'host'}")
    s = load_scenario(ROOT / "scenarios" / "dry_100kmh.yaml")
    us, bare, _ = run_us(s, accelerate=False)
    print(f"{'dry_100kmh, the host loop (accelerate=False)':58s} {us:8.2f} {bare:6.2f} "
          f"{us / bare:6.2f}  host")


if __name__ == "__main__":
    main()
