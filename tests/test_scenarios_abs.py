"""Shipped ABS scenarios: KPIs against physics and the activation logic's promises.

References: the ideal stop v_b^2 / (2 peak_mu g) (peak_mu: the load-weighted peak friction
of the tyre on the road at the start of braking); the floors on adhesion utilisation
(MFDD / (peak_mu g)) and distance are those brake-control engineers hold an ABS to
(0.75 is the regulatory floor of ECE R13 annex 6). Runs are deterministic; tolerances are
the floors themselves.

These are the controllers' own promises under the chapter's assumption that the slip is
measured (``sensors.preset=ideal``); what they keep on the tone ring, the IMU and the
speed estimate a car has is ``tests/test_sensing_production.py``.
"""

from pathlib import Path

import numpy as np
import pytest

from brakesim.metrics import V_ON_MPS, summarize
from brakesim.runner import prepare
from brakesim.scenario import load_scenario
from brakesim.sim import simulate

SCENARIOS = Path(__file__).resolve().parents[1] / "scenarios"
G = 9.81


def run(name, *overrides):
    s = load_scenario(SCENARIOS / f"{name}.yaml", ["sensors.preset=ideal", *overrides])
    result = simulate(**prepare(s))
    return s, result, summarize(result)


_CACHE: dict = {}


def cached(name):
    if name not in _CACHE:
        _CACHE[name] = run(name)
    return _CACHE[name]


@pytest.mark.parametrize(
    "name, min_utilisation, max_distance_ratio",
    [
        ("dry_100kmh", 0.90, 1.25),
        ("wet_100kmh", 0.85, 1.30),
        ("snow_100kmh", 0.85, 1.30),
        ("cobblestone_100kmh", 0.75, None),
        ("ice_50kmh", 0.85, 1.30),
        ("quarter_car_dry_100kmh", 0.90, 1.25),
    ],
)
def test_abs_stop_meets_the_floors_and_never_locks(name, min_utilisation, max_distance_ratio):
    s, result, k = cached(name)
    assert k["status"] == "ok", k["message"]
    ideal = k["v_brake_mps"] ** 2 / (2 * k["peak_mu"] * G)
    assert k["adhesion_utilisation"] >= min_utilisation
    if max_distance_ratio is not None:
        assert k["stopping_distance_m"] <= max_distance_ratio * ideal
    # physics: no stop can beat the ideal one
    assert k["stopping_distance_m"] >= ideal
    for wheel, w in k["wheels"].items():
        assert w["locked_time_s"] == 0.0, wheel
        assert w["abs_activations"] >= 1, wheel


def test_abs_beats_the_locked_wheels_on_dry_asphalt():
    _, _, abs_k = cached("dry_100kmh")
    _, _, lock_k = run("dry_100kmh_no_abs")
    assert abs_k["stopping_distance_m"] < 0.85 * lock_k["stopping_distance_m"]


def test_gentle_braking_never_activates_the_controller():
    _, result, k = run("gentle_stop_dry", "control.kind=slip_pid")
    assert k["status"] == "ok"
    for name, c in result.control.items():
        assert not c.active.any(), name
        assert set(c.state) <= {"off", "off_low_speed"}


def test_panic_braking_activates_within_the_thresholds_of_3_19():
    s, result, _ = cached("dry_100kmh")
    act = s.control.params.activation
    lam1, lam2 = act.lambda1_th, act.lambda2_th
    for name, c in result.control.items():
        k = int(np.argmax(c.active))
        assert c.active[k]
        slip = c.measured[k]
        assert lam2 <= slip <= lam1 + 0.05, (name, slip)  # the threshold, plus one sample
        assert result.speed()[k] > V_ON_MPS
        assert c.driver_torque_nm[k] > 1.02 * c.controller_torque_nm[k - 1]


def test_activation_is_bumpless():
    """At activation the EMB command steps by less than 3 % of the driver torque."""
    _, result, _ = cached("dry_100kmh")
    for name, c in result.control.items():
        w = result.wheel(name)
        starts = np.nonzero(c.active[1:] & ~c.active[:-1])[0] + 1
        assert len(starts) >= 1
        for k in starts:
            step = abs(w.brake_torque_cmd_nm[k] - w.brake_torque_cmd_nm[k - 1])
            assert step < 0.03 * c.driver_torque_nm[k], (name, k, step)


@pytest.mark.parametrize("name, applications", [("repeated_braking_dry", 3),
                                                ("repeated_braking_snow", 3)])
def test_repeated_braking_activates_once_per_application_and_releases(name, applications):
    s, result, k = run(name)
    pedal = result.driver_brake > 0
    for wheel, c in result.control.items():
        starts = np.nonzero(c.active[1:] & ~c.active[:-1])[0] + 1
        assert len(starts) == applications, wheel
        # released: never active while the pedal is free (after the EMB's ramp-down)
        free = ~pedal
        free_long = free & np.roll(free, 300)  # free for 0.3 s
        assert not np.any(c.active & free_long), wheel
        # every application starts from a clean regulator: bumpless each time
        w = result.wheel(wheel)
        for i in starts:
            step = abs(w.brake_torque_cmd_nm[i] - w.brake_torque_cmd_nm[i - 1])
            assert step < 0.03 * c.driver_torque_nm[i]
        assert k["wheels"][wheel]["locked_time_s"] == 0.0


@pytest.mark.parametrize("name", ["rear_relative_slip", "rear_relative_slip_front_pid"])
def test_rear_relative_slip_keeps_rear_and_front_slip_together(name):
    """While active, |lambda_f - lambda_r| has a median below 0.01 (after the activation
    transient) and the rear never locks."""
    _, result, k = run(name)
    rear = result.control["R"]
    f, r = result.wheel("F").slip, result.wheel("R").slip
    active = rear.active & (result.speed() > V_ON_MPS)
    assert active.sum() > 500
    start = int(np.argmax(active))
    settled = active & (np.arange(len(active)) > start + 300)  # 0.3 s after activation
    assert np.median(np.abs(f - r)[settled]) < 0.01
    assert k["wheels"]["R"]["locked_time_s"] == 0.0
    assert k["wheels"]["F"]["locked_time_s"] == 0.0


def test_split_mu_keeps_every_wheel_rolling_and_the_heading():
    _, result, k = run("split_mu")
    assert k["status"] == "ok"
    for wheel, w in k["wheels"].items():
        assert w["locked_time_s"] == 0.0, wheel
    assert np.degrees(np.max(np.abs(result.yaw_rad))) < 5.0
    # both sides brake: between the ice-only and the dry-only limits
    v = k["v_brake_mps"]
    assert v**2 / (2 * 1.17 * G) < k["stopping_distance_m"] < v**2 / (2 * 0.05 * G)


def test_mu_jump_recovers_after_the_jump():
    """Dry asphalt to snow: a 5 kN m/s EMB needs ~0.35 s to shed the dry lock torque, so the
    front wheels may lock briefly; they must be rolling again within 1.2 s of the jump and
    stay below slip 0.4 afterwards (while v > v_on), and the rear never locks."""
    _, result, k = run("mu_jump_dry_to_snow")
    t = result.time_s
    fl = result.wheel("FL")
    on_snow = np.array([result.surfaces[i] == "snow" for i in fl.surface_index])
    t_jump = t[int(np.argmax(on_snow))]
    for name, w in result.wheels.items():
        later = t > t_jump + 1.2
        assert np.all(w.slip[later & (result.speed() > V_ON_MPS)] < 0.4), name
        before = t < t_jump
        assert np.all(w.slip[before] < 0.9), name
    assert k["wheels"]["RL"]["locked_time_s"] == 0.0
    assert k["wheels"]["RR"]["locked_time_s"] == 0.0


def test_braking_in_turn_lowers_the_set_point_with_steering():
    s, result, k = run("braking_in_turn")
    c = result.control["FL"]
    steer = np.abs(result.driver_steer_rad)
    base = s.control.params.setpoint
    gain, floor = s.control.params.curve_gain_per_rad, s.control.params.curve_floor
    expected = base * np.maximum(floor, 1 - gain * steer)
    np.testing.assert_allclose(c.setpoint, expected, rtol=1e-9)
    for wheel, w in k["wheels"].items():
        assert w["locked_time_s"] == 0.0, wheel


def test_mu_jump_without_a_lock_when_the_emb_releases_fast_enough():
    """With a 50 kN m/s release (the apply rate stays 5 kN m/s) the controller sheds the
    dry lock torque in time: no wheel locks across the dry-to-snow jump."""
    _, _, k = run("mu_jump_dry_to_snow", "actuator.release_rate_limit_nmps=50000")
    for name, w in k["wheels"].items():
        assert w["locked_time_s"] == 0.0, name
