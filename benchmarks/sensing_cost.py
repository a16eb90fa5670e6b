"""What production sensing costs per step: the headline stop with ``sensors.preset``
production (tone rings timed edge by edge at every physics step, the inertial sensor, the
Kalman speed estimate, their noise draws) against the same stop with ideal sensors, and
both against a bare ``mj_step`` loop on the same model, in one run.

Rounds are interleaved (ideal, production, bare, ...) so machine load hits each alike; the
best round of each gives microseconds per physics step (settling included, whose steps the
production run senses too). The ratio production / ideal is the figure of merit (the aim:
at most 1.3).

    python benchmarks/sensing_cost.py [--rounds 5] [scenario overrides ...]
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import mujoco

from brakesim.runner import prepare
from brakesim.scenario import load_scenario
from brakesim.sim import simulate

ROOT = Path(__file__).resolve().parent.parent


def bare_us(kw, n: int = 5000) -> float:
    """Bare ``mj_step`` of the run's own model, rolling at v0."""
    veh = kw["vehicle"]
    d = mujoco.MjData(veh.model)
    veh.set_speed(d, kw["v0_mps"])
    t = time.perf_counter()
    for _ in range(n):
        mujoco.mj_step(veh.model, d)
    return (time.perf_counter() - t) / n * 1e6


def run_us(scenario) -> tuple[float, int]:
    """(whole-call us per physics step, steps) of one ``simulate`` of ``scenario``."""
    kw = prepare(scenario)
    t = time.perf_counter()
    r = simulate(**kw)
    wall = time.perf_counter() - t
    steps = r.steps + round(kw["options"].settle_s / r.dt_s)
    return wall / steps * 1e6, steps


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rounds", type=int, default=5)
    ap.add_argument("--scenario", default="dry_100kmh")
    ap.add_argument("overrides", nargs="*", help="key=value changes of both runs")
    a = ap.parse_args()
    path = ROOT / "scenarios" / f"{a.scenario}.yaml"
    ideal = load_scenario(path, ["sensors.preset=ideal", *a.overrides])
    prod = load_scenario(path, ["sensors.preset=production", *a.overrides])
    run_us(ideal), run_us(prod)  # compiled code loaded
    best = {"ideal": float("inf"), "production": float("inf"), "bare": float("inf")}
    steps = {}
    for _ in range(a.rounds):
        for name, s in (("ideal", ideal), ("production", prod)):
            us, n = run_us(s)
            best[name] = min(best[name], us)
            steps[name] = n
        best["bare"] = min(best["bare"], bare_us(prepare(ideal)))
    print(f"{a.scenario}, best of {a.rounds} interleaved rounds, us per physics step:")
    for name in ("ideal", "production"):
        print(f"  {name:11s} {best[name]:6.2f} us  ({steps[name]} steps)  "
              f"{best[name] / best['bare']:5.2f}x bare")
    print(f"  bare mj_step {best['bare']:5.2f} us")
    print(f"  production / ideal: {best['production'] / best['ideal']:.3f} (aim <= 1.3)")


if __name__ == "__main__":
    main()
