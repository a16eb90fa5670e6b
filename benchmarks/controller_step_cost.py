"""Per-step cost of the full car with four slip_pid controllers against bare mj_step.

Measured in this run, interleaved (five rounds, best of each), on the same model (the full
car of ``scenarios/dry_100kmh_no_abs.yaml`` with ``control.kind = slip_pid``, a stop from
100 km/h to rest, 500 settling steps included):

- bare ``mj_step`` in a Python loop on that model's MjData, rolling (no brake), and with the
  brakes' joint friction active (800 N m per wheel): the references;
- brakesim's stepping loop alone (``simulate``'s compiled loop, tyres, road, sensors, four
  controllers and their activation logic, the EMB input, logging buffers, end tests);
- the whole ``simulate`` call (building the vehicle's constants before, the Result after).

``--profile`` adds a cProfile of one stop (top items by own time).

    python benchmarks/controller_step_cost.py [--profile]
"""

from __future__ import annotations

import argparse
import cProfile
import io
import pstats
import time
from pathlib import Path

import mujoco

from brakesim.core import loop as core_loop
from brakesim.runner import prepare
from brakesim.scenario import load_scenario
from brakesim.sim import simulate

ROOT = Path(__file__).resolve().parent.parent


def _kwargs():
    s = load_scenario(ROOT / "scenarios" / "dry_100kmh_no_abs.yaml", ["control.kind=slip_pid"])
    return prepare(s)


def bare_us(kwargs, brake_nm: float = 0.0, n: int = 5000) -> float:
    veh = kwargs["vehicle"]
    m = veh.model
    d = mujoco.MjData(m)
    veh.set_speed(d, kwargs["v0_mps"])
    for w in veh.wheels:
        m.dof_frictionloss[w.spin_dof] = brake_nm
    t = time.perf_counter()
    for _ in range(n):
        mujoco.mj_step(m, d)
    dt = (time.perf_counter() - t) / n * 1e6
    m.dof_frictionloss[:] = 0.0
    return dt


class _LoopTimer:
    """Wall time spent inside the compiled stepping loop."""

    def __init__(self) -> None:
        self.s = 0.0
        self.run_steps = core_loop.run_steps

    def __call__(self, *args):
        t = time.perf_counter()
        out = self.run_steps(*args)
        self.s += time.perf_counter() - t
        return out


def run_us(kwargs) -> tuple[float, float]:
    """(loop alone, whole simulate) in us per step."""
    timer = _LoopTimer()
    core_loop.run_steps = timer
    try:
        t = time.perf_counter()
        r = simulate(**kwargs)
        whole = time.perf_counter() - t
    finally:
        core_loop.run_steps = timer.run_steps
    if timer.s == 0.0:
        raise SystemExit("the compiled loop did not run")
    steps = r.steps + round(kwargs["options"].settle_s / kwargs["vehicle"].dt_s)
    return timer.s / steps * 1e6, whole / steps * 1e6


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--profile", action="store_true")
    args = ap.parse_args()
    kw = _kwargs()
    simulate(**kw)  # compiled code loaded, vehicle warm
    bare, braked, loop, whole = [], [], [], []
    for _ in range(5):
        bare.append(bare_us(kw))
        braked.append(bare_us(kw, 800.0))
        a, b = run_us(kw)
        loop.append(a)
        whole.append(b)
    b, bb, lo, wh = min(bare), min(braked), min(loop), min(whole)
    print(f"bare mj_step (full car), rolling:          {b:7.2f} us/step")
    print(f"bare mj_step, brakes' joint friction on:   {bb:7.2f} us/step ({bb / b:.2f} x rolling)")
    print(f"brakesim loop, 4 x slip_pid, ideal sensor: {lo:7.2f} us/step: {lo / b:.2f} x bare "
          f"rolling (target <= 2), {lo / bb:.2f} x bare braked")
    print(f"whole simulate call (setup, Result):       {wh:7.2f} us/step: {wh / b:.2f} x bare "
          f"rolling, {wh / bb:.2f} x bare braked")
    if args.profile:
        pr = cProfile.Profile()
        pr.enable()
        simulate(**_kwargs())
        pr.disable()
        s = io.StringIO()
        pstats.Stats(pr, stream=s).sort_stats("tottime").print_stats(15)
        print(s.getvalue())


if __name__ == "__main__":
    main()
