"""The low-speed completion stops the car: the point of ``scenarios/sweeps/robustness.yaml``
where every wheel was handed over while its regulator released (ice, 52.7 km/h, a 45 ms,
14.6 rad/s EMB, 1026 kg) and the design chapter's ``T_b = rho T_bLPF`` held 0.9 N m for
good, the car rolling on at 1.2 m/s after 100 s.

References: the car is at rest (speed <= the stop speed 0.05 m/s) before the run's end;
while held, each wheel's brake torque is at least half of what the ice carries on it at
rest, ``0.5 mu_ice Fz r`` with the ice's peak mu (Burckhardt, 0.05), the wheel's measured
load and the rolling radius (tolerance: that factor 0.5).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from brakesim.runner import prepare
from brakesim.scenario import load_scenario
from brakesim.sim import simulate
from brakesim.sweep.spec import load_sweep

ROBUSTNESS = Path(__file__).resolve().parents[1] / "scenarios" / "sweeps" / "robustness.yaml"


def _ice_point() -> list[str]:
    spec = load_sweep(ROBUSTNESS)
    point = next(p for p in spec.points if p.overrides["road.surface"] == "ice"
                 and abs(p.overrides["v0_kmh"] - 52.74) < 0.01)
    over = {**spec.fixed, **point.overrides}
    return [f"{k}={v}" for k, v in over.items()]


def test_every_wheel_held_at_the_ice_point_brings_the_car_to_rest() -> None:
    base = load_sweep(ROBUSTNESS).base  # an absolute path
    s = load_scenario(base, _ice_point())
    r = simulate(**prepare(s))
    v = r.speed()
    assert r.status == "ok", r.message
    assert v[-1] <= 0.05
    radius = r.geometry["wheel_radius_m"]
    held_any = False
    for name, c in r.control.items():
        held = (c.state == "low_speed_hold") & (v > 0.5)
        if not held.any():
            continue
        held_any = True
        w = r.wheels[name]
        floor = 0.5 * 0.05 * w.fz_n[held] * radius
        # after the EMB's own lag following the entry (0.3 s)
        t_entry = r.time_s[np.argmax(held)]
        late = r.time_s[held] > t_entry + 0.3
        assert np.all(w.brake_torque_nm[held][late] >= floor[late]), name
        # the log says what is applied: the controller torque is the held command
        np.testing.assert_allclose(c.controller_torque_nm[held],
                                   w.brake_torque_cmd_nm[held], atol=1e-9)
    assert held_any

