"""Cost of the recorders per logged sample, on a synthetic 5,000-sample full-car stop.

A 5 s stop at 1 kHz has 5,000 samples; the physics costs about 20-40 us per 1 ms step,
so a recorder costing N us per sample adds N/30 of the run's wall time. Prints the best
of ``--repeat`` runs for each writer (MCAP at every sample and decimated, Rerun, plots).

    PYTHONPATH=. python benchmarks/logging_overhead.py [--samples 5000] [--repeat 5]
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "tests"))

from factories import make_result  # noqa: E402

from brakesim.record import write_mcap, write_plots, write_rrd  # noqa: E402


def best_of(fn: Callable[[], object], repeat: int) -> float:
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return min(times)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--samples", type=int, default=5000)
    parser.add_argument("--repeat", type=int, default=5)
    args = parser.parse_args()
    n = args.samples
    result = make_result(n, ("FL", "FR", "RL", "RR"), with_control=True)
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp)
        cases = {
            "mcap (every sample, /tf 50 Hz)": lambda: write_mcap(
                result, out / "a.mcap", scenario_name="bench"
            ),
            "mcap (rate_hz=100)": lambda: write_mcap(
                result, out / "b.mcap", scenario_name="bench", rate_hz=100.0
            ),
            "rrd (3-D at 50 Hz)": lambda: write_rrd(result, out / "a.rrd", scenario_name="bench"),
            "plots (2 PNG)": lambda: write_plots(result, out, scenario_name="bench"),
        }
        print(f"{n} samples, 4 wheels with control, best of {args.repeat}")
        for name, fn in cases.items():
            fn()  # warm up imports and caches
            dt = best_of(fn, args.repeat)
            print(f"  {name:32s} {dt * 1e3:8.1f} ms  {dt / n * 1e6:7.2f} us/sample")
        sizes = {p.name: p.stat().st_size for p in sorted(out.iterdir())}
        print("  sizes: " + ", ".join(f"{k} {v / 1e6:.2f} MB" for k, v in sizes.items()))




def full_run(repeat: int = 3) -> None:
    """A real run of the headline scenario: all outputs vs none, in one process."""
    from brakesim.runner import run_scenario
    from brakesim.scenario import load_scenario

    path = Path(__file__).resolve().parents[1] / "scenarios" / "dry_100kmh.yaml"
    cases = {
        "no outputs": ["outputs.mcap=false", "outputs.rrd=false", "outputs.plots=false",
                       "outputs.summary=false"],
        "summary + mcap + rrd (200 Hz)": ["outputs.plots=false"],
        "summary + mcap + rrd (every step)": ["outputs.plots=false", "outputs.rate_hz=null"],
        "all outputs incl. plots (200 Hz)": [],
    }
    times: dict[str, list[float]] = {k: [] for k in cases}
    with tempfile.TemporaryDirectory() as tmp:
        for _ in range(repeat):
            for name, sets in cases.items():
                s = load_scenario(path, sets)
                t0 = time.perf_counter()
                run_scenario(s, Path(tmp) / name.replace(" ", "_"), progress=False)
                times[name].append(time.perf_counter() - t0)
    base = min(times["no outputs"])
    print(f"\nfull run of {path.name} (best of {repeat}):")
    for name, ts in times.items():
        t = min(ts)
        print(f"  {name:<36s} {t * 1e3:8.1f} ms   x{t / base:5.2f}")


if __name__ == "__main__":
    main()
    full_run()
