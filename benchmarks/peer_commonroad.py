"""brakesim next to CommonRoad's multi-body model on the same 100 km/h stop.

Inputs (both models): parameter set 2 (BMW 320i, the parameters of brakesim's full car),
100 km/h straight on dry asphalt, constant brake from t = 0. CommonRoad ``vehicle_dynamics_mb``
takes a longitudinal acceleration input: -8 m/s^2 held, zero steering; brakesim takes
wheel torques: a constant 1000 N m front / 500 N m rear from t = 0 (no ABS, no wheel locks).
CommonRoad is integrated with fixed-step RK4 at 1 ms (and scipy ``odeint``); brakesim with
its stepping loop at 1 ms. Printed: wall time per simulated second, the simulated time
reached, whether the speed came to rest cleanly (finite, |v| < 0.05 m/s) and the distance;
brakesim's figure is its second run in the process (the first also loads compiled code
from numba's cache, printed separately).

The peer is not a brakesim dependency (``pip install brakesim[bench]``); without it the
script says so and exits 0.

    python benchmarks/peer_commonroad.py
"""

from __future__ import annotations

import math
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
V0 = 100 / 3.6
T_END = 6.0


def commonroad_rk4(vd, p, x0, dt=1e-3):
    u = [0.0, -8.0]
    x = np.array(x0, dtype=float)
    t = 0.0
    n = int(T_END / dt)
    t0 = time.perf_counter()
    reached = 0.0
    for _ in range(n):
        f = lambda xx: np.asarray(vd(list(xx), u, p), dtype=float)  # noqa: E731
        k1 = f(x)
        k2 = f(x + dt / 2 * k1)
        k3 = f(x + dt / 2 * k2)
        k4 = f(x + dt * k3)
        x = x + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        t += dt
        if not np.all(np.isfinite(x)):
            break
        reached = t
    return time.perf_counter() - t0, reached, x


def main() -> int:
    try:
        from vehiclemodels.init_mb import init_mb
        from vehiclemodels.parameters_vehicle2 import parameters_vehicle2
        from vehiclemodels.vehicle_dynamics_mb import vehicle_dynamics_mb
    except ImportError:
        print("commonroad-vehicle-models is not installed (pip install brakesim[bench]); skipped")
        return 0
    p = parameters_vehicle2()
    x0 = init_mb([0, 0, 0, V0, 0, 0, 0], p)
    wall, reached, x = commonroad_rk4(vehicle_dynamics_mb, p, x0)
    v = x[3]
    clean = bool(np.all(np.isfinite(x)) and abs(v) < 0.05)
    print(f"CommonRoad MB, RK4 1 ms: {wall / max(reached, 1e-9) * 1e3:8.1f} ms per simulated s, "
          f"reached t = {reached:.3f} s of {T_END}, final v = {v:.4g} m/s, clean stop: {clean}")
    try:
        from scipy.integrate import odeint

        t = np.linspace(0, T_END, 601)
        t0 = time.perf_counter()
        sol, info = odeint(lambda xx, tt: vehicle_dynamics_mb(list(xx), [0.0, -8.0], p), x0, t,
                           full_output=True)
        w = time.perf_counter() - t0
        ok = np.all(np.isfinite(sol), axis=1)
        last = int(np.flatnonzero(ok)[-1])
        print(f"CommonRoad MB, odeint:   {w / T_END * 1e3:8.1f} ms per simulated s, "
              f"message: {info['message']}, final v = {sol[last, 3]:.4g} m/s at t = {t[last]:.2f}")
    except Exception as exc:  # odeint failures are part of the comparison
        print(f"CommonRoad MB, odeint: failed: {type(exc).__name__}: {exc}")
    from brakesim.metrics import summarize
    from brakesim.runner import prepare
    from brakesim.scenario import load_scenario
    from brakesim.sim import simulate

    s = load_scenario(ROOT / "scenarios" / "dry_100kmh_no_abs.yaml",
                      ["driver.brake.start_s=0.0", "driver.brake.front_torque_nm=1000",
                       "driver.brake.rear_torque_nm=500", "sim.duration_s=10"])
    t0 = time.perf_counter()
    r = simulate(**prepare(s))  # the first run in a process loads the compiled code
    first = time.perf_counter() - t0
    kw = prepare(s)
    t0 = time.perf_counter()
    r = simulate(**kw)
    wall = time.perf_counter() - t0
    sm = summarize(r)
    v_end = float(r.speed()[-1])
    clean = r.status == "ok" and math.isfinite(v_end) and v_end < 0.05
    sim_s = r.steps * r.dt_s + kw["options"].settle_s
    print(f"brakesim full car, 1 ms: {wall / sim_s * 1e3:8.1f} ms per simulated s, "
          f"reached t = {r.time_s[-1]:.3f} s, final v = {v_end:.3g} m/s, clean stop: {clean}, "
          f"distance {sm['stopping_distance_m']:.2f} m (the first run in the process, "
          f"loading the compiled code: {first:.2f} s)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
