"""The headline stop's cost per step against bare ``mj_step`` on the same model, in one run.

Interleaves ``rounds`` of a bare ``mj_step`` loop on the stop's model and of the whole
``simulate`` call of ``scenarios/dry_100kmh.yaml`` (production sensing, the compiled loop,
outputs off), and prints the best of each per step and their ratio. The ratio is what to
compare between two versions of brakesim (run this file against each; the floor cancels
the machine's speed of the moment):

    python benchmarks/headline_step_cost.py [--rounds 5] [--scenario FILE] [--set K=V ...]
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import mujoco

from brakesim.runner import prepare
from brakesim.scenario import load_scenario
from brakesim.sim import simulate

HEADLINE = Path(__file__).resolve().parent.parent / "scenarios" / "dry_100kmh.yaml"


def bare_us(kw, n: int = 5000) -> float:
    """Bare ``mj_step`` on the stop's compiled model, us per step."""
    veh = kw["vehicle"]
    m, d = veh.model, veh.new_data()
    veh.set_speed(d, 27.0)
    t0 = time.perf_counter()
    for _ in range(n):
        mujoco.mj_step(m, d)
    return (time.perf_counter() - t0) / n * 1e6


def run_us(path: Path, overrides: list[str]) -> tuple[float, int]:
    """One whole ``simulate`` of the stop, us per physics step, and its steps."""
    kw = prepare(load_scenario(path, overrides))
    t0 = time.perf_counter()
    r = simulate(**kw)
    return (time.perf_counter() - t0) / r.steps * 1e6, r.steps


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rounds", type=int, default=5)
    ap.add_argument("--scenario", type=Path, default=HEADLINE)
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE")
    a = ap.parse_args()
    kw = prepare(load_scenario(a.scenario, a.set))
    run_us(a.scenario, a.set)  # compile and warm
    bare, whole = [], []
    for _ in range(a.rounds):
        bare.append(bare_us(kw))
        us, steps = run_us(a.scenario, a.set)
        whole.append(us)
    print(f"{a.scenario.stem} {' '.join(a.set)}: {steps} steps; simulate {min(whole):.2f} us/step, "
          f"bare mj_step {min(bare):.2f} us/step, ratio {min(whole) / min(bare):.3f}")


if __name__ == "__main__":
    main()
