"""Per-step cost of FMU controllers: one central ECU vs four per-wheel instances vs the
compiled built-in controller.

Measured in this run, interleaved (five rounds, best of each), on the same stop: the full
car of ``scenarios/dry_100kmh.yaml`` (production sensors, a stop from 100 km/h to rest, its
settling steps included) with ``slip_pid`` on every wheel:

- the built-in ``slip_pid`` (the whole run compiled): the reference;
- four instances of the C ``slip_pid`` FMU (``layout: per_wheel``), run by the host loop;
- one instance of the four-channel C ECU ``slip_pid_ecu`` (``layout: central``): every
  wheel's inputs set, one ``doStep``, every wheel's outputs read, per sample.

The three runs are the same stop (the FMUs compute the built-in law: the tests show it bit
for bit), so the costs are per step of the same trajectory: the whole ``simulate`` call
over its steps. Then the controller calls of one sample alone (no simulator, one fixed
measurement): four ``FmuController.update`` against four ``FmuChannel.observe`` and four
``FmuChannel.update``.

The FMUs are built from ``tests/data/fmu`` with gcc (``tests/fmu_build.py``).

    python benchmarks/fmu_step_cost.py
"""

from __future__ import annotations

import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "tests"))

from fmu_build import (  # noqa: E402
    SLIP_PID_IO,
    SLIP_PID_MODES,
    TWIN_FULL_CAR,
    build_fmu,
    can_build,
    ecu_mapping,
    ecu_start_values,
    slip_pid_start_values,
)

from brakesim.control.fmu import FmuParams, make_central_fmu, make_fmu_controller  # noqa: E402
from brakesim.runner import prepare  # noqa: E402
from brakesim.scenario import load_scenario  # noqa: E402
from brakesim.sensors import WheelMeasurement  # noqa: E402
from brakesim.sim import simulate  # noqa: E402


def _controllers(kw, folder: Path) -> tuple[dict, dict]:
    """(four per-wheel FMU controllers, the central ECU's channels), each wheel tuned as its
    built-in controller in ``kw``."""
    builtins = kw["controllers"]
    h = next(iter(builtins.values())).sample_time_s
    one, ecu = build_fmu("slip_pid", folder), build_fmu("slip_pid_ecu", folder)
    per_wheel = {w: make_fmu_controller(
        FmuParams(path=str(one), start_values=slip_pid_start_values(c), modes=SLIP_PID_MODES,
                  **SLIP_PID_IO), base_dir=folder, wheel=w, sample_time_s=h)
        for w, c in builtins.items()}
    inputs, outputs = ecu_mapping(builtins)
    central = make_central_fmu(
        FmuParams(path=str(ecu), inputs=inputs, outputs=outputs, layout="central",
                  start_values=ecu_start_values(builtins), modes=SLIP_PID_MODES),
        base_dir=folder, wheels=list(builtins), sample_time_s=h)
    return per_wheel, central.channels


def run_us(kw, controllers) -> tuple[float, str]:
    """The whole ``simulate`` call in us per step (settling included), and its engine."""
    t = time.perf_counter()
    r = simulate(**{**kw, "controllers": controllers})
    wall = time.perf_counter() - t
    if r.status != "ok":
        raise SystemExit(f"the stop did not end at rest: {r.status} {r.message}")
    steps = r.steps + round(kw["options"].settle_s / kw["vehicle"].dt_s)
    return wall / steps * 1e6, r.engine


def sample_us(per_wheel: dict, channels: dict, n: int = 20000) -> tuple[float, float]:
    """The controller calls of one sample alone, us: four per-wheel updates; the ECU's four
    observes and four updates (one doStep)."""
    m = WheelMeasurement(0.0, 80.0, 24.0, 25.0, 0.04, -20.0, 1000.0, 900.0, 0.0, 80.0, 0.04)
    pw, ch = list(per_wheel.values()), list(channels.values())
    t = time.perf_counter()
    for _ in range(n):
        for c in pw:
            c.update(m)
    a = (time.perf_counter() - t) / n * 1e6
    t = time.perf_counter()
    for _ in range(n):
        for c in ch:
            c.observe(m)
        for c in ch:
            c.update(m)
    return a, (time.perf_counter() - t) / n * 1e6


def main() -> None:
    if not can_build():
        raise SystemExit("building the FMUs needs gcc on Linux")
    # the C twin is the chapter's fixed-gain law: the built-in on the same law
    kw = prepare(load_scenario(ROOT / "scenarios" / "dry_100kmh.yaml", list(TWIN_FULL_CAR)))
    with tempfile.TemporaryDirectory() as folder:
        per_wheel, channels = _controllers(kw, Path(folder))
        cases = {"built-in slip_pid": kw["controllers"], "4 x per-wheel FMU": per_wheel,
                 "1 x central ECU FMU": channels}
        for ctrls in cases.values():  # compiled code loaded, vehicle and FMUs warm
            run_us(kw, ctrls)
        best = {name: float("inf") for name in cases}
        engines = {}
        for _ in range(5):
            for name, ctrls in cases.items():
                us, engines[name] = run_us(kw, ctrls)
                best[name] = min(best[name], us)
        calls = [sample_us(per_wheel, channels) for _ in range(3)]
    ref = best["built-in slip_pid"]
    print("dry_100kmh, full car, whole simulate call per step (best of 5):")
    for name, us in best.items():
        print(f"  {name:20s} {us:7.2f} us/step  {us / ref:5.2f} x built-in  "
              f"({engines[name]} loop)")
    pw, ce = min(c[0] for c in calls), min(c[1] for c in calls)
    ratio = best["1 x central ECU FMU"] / best["4 x per-wheel FMU"]
    print(f"central ECU / per-wheel FMUs: {ratio:.2f}")
    print("controller calls of one sample alone (four wheels):")
    print(f"  4 x per-wheel update:               {pw:6.2f} us")
    print(f"  central 4 x observe + 4 x update:   {ce:6.2f} us  ({ce / pw:.2f} x per-wheel)")


if __name__ == "__main__":
    main()
