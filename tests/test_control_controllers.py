"""Factory, output rule and signs of every controller kind.

References: the sign conventions of docs/architecture.md and Sections 3.3, 3.8.2, 3.8.3
(torque must fall when the regulated variable is above its set-point), the Bosch-type
phase sequence as documented in brakesim.control.rule_based, and the factory contract.
"""

from __future__ import annotations

import random
from itertools import pairwise

import pytest
from factories import make_measurement

from brakesim.control import (
    KINDS,
    PID_TUNINGS,
    SlipPidParams,
    WheelController,
    make_controller,
    params_class,
)
from brakesim.sensors import WheelMeasurement

H = 0.001
G = 9.80665


def meas(slip: float = 0.02, v: float = 20.0, t_dr: float = 1500.0, **kw) -> WheelMeasurement:
    return make_measurement(slip, v, t_dr, **kw)


def make(kind: str, params=None, is_front: bool = False):
    return make_controller(kind, params or {}, wheel="RL", is_front=is_front, sample_time_s=H)


@pytest.mark.parametrize("kind", KINDS)
def test_every_kind_follows_the_protocol(kind: str) -> None:
    c = make(kind)
    assert isinstance(c, WheelController)
    assert c.kind == kind and c.sample_time_s == H
    u = c.update(meas())
    assert isinstance(u, float) and u >= 0.0
    for name in (
        "state",
        "active",
        "setpoint",
        "measured",
        "driver_torque_nm",
        "controller_torque_nm",
    ):
        assert hasattr(c, name)
    c.reset()


def test_none_passes_driver_torque() -> None:
    c = make("none")
    assert c.update(meas(t_dr=1234.5, slip=0.9)) == 1234.5
    assert c.update(meas(t_dr=-3.0)) == 0.0


@pytest.mark.parametrize("kind", ["slip_pid", "relative_slip", "deceleration", "rule_based"])
def test_output_within_zero_and_driver_torque(kind: str) -> None:
    # Random, continuous-ish signals: the output rule min(T_bDr, ...) >= 0 always holds.
    rng = random.Random(3)
    c = make(kind)
    slip, v, t_dr, acc = 0.02, 25.0, 0.0, -9.0
    for _ in range(20000):
        slip = min(max(slip + rng.gauss(0.0, 0.01), -0.05), 1.0)
        t_dr = min(max(t_dr + rng.gauss(0.0, 20.0), 0.0), 3000.0)
        acc = min(max(acc + rng.gauss(0.0, 5.0), -200.0), 200.0)
        v = max(v - 0.001, 0.0)
        u = c.update(
            meas(
                slip=slip,
                v=v,
                t_dr=t_dr,
                wheel_accel_mps2=acc,
                front_omega_radps=rng.uniform(0.0, 90.0),
            )
        )
        assert 0.0 <= u <= t_dr + 1e-12


def test_unknown_kind_lists_allowed() -> None:
    with pytest.raises(ValueError, match="kind.*'abs'.*allowed: none, slip_pid"):
        make("abs")


@pytest.mark.parametrize(
    "kind, params, pattern",
    [
        ("slip_pid", {"setpont": 0.1}, r"setpont: unknown parameter; allowed: .*setpoint"),
        ("slip_pid", {"setpoint": "high"}, r"setpoint: expected a number, got 'high'"),
        ("slip_pid", {"setpoint": 1.5}, r"setpoint: expected a slip in \(0, 1\)"),
        ("slip_pid", {"pid": {"gain": -1}}, r"pid.gain: expected a finite number > 0"),
        ("slip_pid", {"pid": {"kp": 1}}, r"pid.kp: unknown parameter; allowed: .*gain"),
        ("slip_pid", {"pid": "fast"}, r"pid: unknown tuning 'fast'; allowed: seed_3_17"),
        ("slip_pid", {"activation": {"rho_on": 0.9}}, r"activation.rho_on: expected .*> 1"),
        (
            "slip_pid",
            {"activation": {"lambda1_th": 0.05}},
            r"activation.lambda1_th: expected a number > lambda2_th",
        ),
        ("deceleration", {"setpoint": -1}, r"setpoint: expected a finite normalised"),
        ("rule_based", {"accel_high_g": 0.5}, r"accel_high_g: expected a number > "),
        ("rule_based", {"stage_period_s": True}, r"stage_period_s: expected a number"),
        ("none", {"gain": 1}, r"gain: unknown parameter; .*'none' takes no parameters"),
    ],
)
def test_invalid_parameters_are_named(kind: str, params: dict, pattern: str) -> None:
    with pytest.raises(ValueError, match=pattern):
        make(kind, params)


def test_relative_slip_needs_a_rear_wheel() -> None:
    with pytest.raises(ValueError, match="relative_slip.*front wheel"):
        make("relative_slip", is_front=True)


def test_nested_pid_mapping_overrides_the_kind_default() -> None:
    c = make("relative_slip", {"pid": {"tau2_s": 0.04}})
    base = PID_TUNINGS["relative_slip_default"]
    assert c.params.pid.tau2_s == 0.04 and c.params.pid.gain == base.gain
    assert make("slip_pid", {"pid": "seed_3_17"}).params.pid == PID_TUNINGS["seed_3_17"]


def test_params_class_lists_fields_with_defaults() -> None:
    assert params_class("slip_pid") is SlipPidParams
    assert params_class("none") is None
    assert SlipPidParams().setpoint == 0.09


def _run(c, n: int, **kw) -> list[float]:
    return [c.update(meas(**kw)) for _ in range(n)]


def test_slip_above_setpoint_reduces_torque() -> None:
    c = make("slip_pid")
    _run(c, 300)
    outs = _run(c, 200, slip=0.25)
    assert c.state == "active"
    assert outs[-1] < outs[0] - 100.0
    assert all(b <= a for a, b in pairwise(outs))


def test_relative_slip_sign_rear_slipping_more_reduces_torque() -> None:
    # Rear slip 0.25, front slip 0.1 at 20 m/s: omega_r < omega_f, y = omega_f - omega_r > 0.
    r, v = 0.3, 20.0
    w_f = v * (1.0 - 0.1) / r
    c = make("relative_slip")
    _run(c, 300, front_omega_radps=v * (1.0 - 0.02) / r)
    outs = _run(c, 200, slip=0.25, front_omega_radps=w_f, front_slip=0.1)
    assert c.measured == pytest.approx(w_f - v * 0.75 / r) and c.measured > 0.0
    assert c.setpoint == 0.0
    assert c.state == "active"
    assert outs[-1] < outs[0] - 50.0


def test_relative_slip_sign_rear_slipping_less_wants_more_torque() -> None:
    r, v = 0.3, 20.0
    c = make("relative_slip")
    # rear slip 0.25 but the front slips even more (0.4): rear is the faster wheel
    _run(c, 300, slip=0.25, front_omega_radps=v * 0.6 / r)
    assert c.measured < 0.0
    assert c.controller_torque_nm > 1500.0
    assert c.state == "off"  # the torque condition of (3.19) is false


def test_deceleration_sign() -> None:
    c = make("deceleration", {"setpoint": 0.8})
    _run(c, 300, wheel_accel_mps2=-0.5 * G)
    assert c.controller_torque_nm > 1500.0  # decelerating less than the set-point
    outs = _run(c, 200, slip=0.25, wheel_accel_mps2=-3.0 * G)
    assert c.measured == pytest.approx(3.0)
    assert c.state == "active" and outs[-1] < outs[0] - 50.0


def test_curve_setpoint_adaptation() -> None:
    # lambda_set(delta) = setpoint * max(floor, 1 - k |delta|)
    c = make("slip_pid", {"curve_gain_per_rad": 5.0, "curve_floor": 0.5})
    for steer, expected in ((0.0, 0.09), (-0.05, 0.09 * 0.75), (0.05, 0.0675), (0.3, 0.045)):
        c.update(meas(steering_rad=steer))
        assert c.setpoint == pytest.approx(expected, rel=1e-15)
    c0 = make("slip_pid")
    c0.update(meas(steering_rad=0.05))
    assert c0.setpoint == 0.09  # adaptation off by default


def test_rule_based_phase_sequence() -> None:
    c = make("rule_based")
    t = 1500.0
    assert _run(c, 10, slip=0.03, wheel_accel_mps2=-0.8 * G)[-1] == t
    assert c.state == "off"
    c.update(meas(slip=0.05, wheel_accel_mps2=-2.0 * G))  # -a exceeded: hold
    assert c.state == "hold" and c.active
    outs = _run(c, 20, slip=0.08, wheel_accel_mps2=-2.0 * G)
    assert outs[-1] == t  # held
    outs = _run(c, 50, slip=0.2, wheel_accel_mps2=-3.0 * G)  # slip > lambda_1: dump
    assert c.state == "dump"
    assert outs[0] - outs[-1] == pytest.approx(49 * 5000.0 * H)
    low = outs[-1]
    _run(c, 5, slip=0.2, wheel_accel_mps2=-0.5 * G)  # deceleration gone: hold
    assert c.state == "hold_reaccel"
    outs = _run(c, 5, slip=0.15, wheel_accel_mps2=3.0 * G)  # re-accelerating past +a
    assert c.state == "hold_reaccel" and outs[-1] == low
    c.update(meas(slip=0.05, wheel_accel_mps2=0.5 * G))  # below +a: staged build
    assert c.state == "build_staged"
    outs = _run(c, 100, slip=0.05, wheel_accel_mps2=0.0)
    steps = sorted({round(b - a, 9) for a, b in pairwise(outs)})
    assert steps == [0.0, 40.0] and outs[-1] - low == pytest.approx(5 * 40.0)
    c.update(meas(slip=0.1, wheel_accel_mps2=-2.0 * G))  # phase 8: dump at once
    assert c.state == "dump"
    c.update(meas(slip=0.1, t_dr=0.0))
    assert c.state == "off" and not c.active


def test_rule_based_high_friction_fast_build() -> None:
    c = make("rule_based")
    _run(c, 5)
    c.update(meas(wheel_accel_mps2=-2.0 * G))
    _run(c, 40, slip=0.2, wheel_accel_mps2=-3.0 * G)
    _run(c, 2, slip=0.2, wheel_accel_mps2=0.0)
    low = c.update(meas(slip=0.1, wheel_accel_mps2=12.0 * G))
    assert c.state == "build_fast"
    outs = _run(c, 10, slip=0.05, wheel_accel_mps2=12.0 * G)
    assert outs[-1] - low == pytest.approx(10 * 5000.0 * H)
    c.update(meas(slip=0.05, wheel_accel_mps2=5.0 * G))
    assert c.state == "hold_high"
    c.update(meas(slip=0.05, wheel_accel_mps2=0.0))
    assert c.state == "build_staged"


def test_rule_based_off_below_v_min() -> None:
    c = make("rule_based")
    c.update(meas(v=2.0, wheel_accel_mps2=-5.0 * G, slip=0.5))
    assert c.state == "off"
