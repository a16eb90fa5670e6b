"""Per-step cost of the full car with four slip_pid controllers against bare mj_step.

Both are measured in this run, interleaved (three rounds each), on the same model (the
full car of ``scenarios/dry_100kmh_no_abs.yaml`` with ``control.kind = slip_pid``, a stop
from 100 km/h): the bare figure steps that model's MjData with ``mj_step`` and nothing else.
The ratio is printed; ``--profile`` adds a cProfile of one stop (top items by own time).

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

from brakesim.runner import prepare
from brakesim.scenario import load_scenario
from brakesim.sim import simulate

ROOT = Path(__file__).resolve().parent.parent


def _kwargs():
    s = load_scenario(ROOT / "scenarios" / "dry_100kmh_no_abs.yaml", ["control.kind=slip_pid"])
    return prepare(s)


def bare_us(kwargs, n: int = 5000) -> float:
    m = kwargs["vehicle"].model
    d = mujoco.MjData(m)
    kwargs["vehicle"].set_speed(d, kwargs["v0_mps"])
    t = time.perf_counter()
    for _ in range(n):
        mujoco.mj_step(m, d)
    return (time.perf_counter() - t) / n * 1e6


def loop_us(kwargs) -> float:
    t = time.perf_counter()
    r = simulate(**kwargs)
    settle = round(kwargs["settle_s"] / kwargs["vehicle"].dt_s)
    return (time.perf_counter() - t) / (r.steps + settle) * 1e6


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--profile", action="store_true")
    args = ap.parse_args()
    bare, full = [], []
    for _ in range(3):
        bare.append(bare_us(_kwargs()))
        full.append(loop_us(_kwargs()))
    b, f = min(bare), min(full)
    print(f"bare mj_step (full car):              {b:7.2f} us/step")
    print(f"simulate, 4 x slip_pid, ideal sensor: {f:7.2f} us/step")
    print(f"ratio: {f / b:.2f} (target <= 2)")
    if args.profile:
        kw = _kwargs()
        pr = cProfile.Profile()
        pr.enable()
        simulate(**kw)
        pr.disable()
        s = io.StringIO()
        pstats.Stats(pr, stream=s).sort_stats("tottime").print_stats(15)
        print(s.getvalue())


if __name__ == "__main__":
    main()
