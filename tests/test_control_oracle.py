"""brakesim.control's controllers (one record kernel each) against the plain-Python oracle
of tests/oracle/control.py, sample by sample on the same synthetic measurements: the wheels
slip, lock, recover, the driver releases and brakes again and the car slows through the
activation speed to rest, so that every FSM state and rule phase is visited.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from brakesim.control import make_controller
from brakesim.control.rule_based import PHASES

R = 0.3
H = 0.001


def _inputs(n: int):
    """Per sample: true spin [rad/s], true speed [m/s], driver and applied torque [N m]."""
    rng = np.random.default_rng(7)
    t = np.arange(n) * H
    v = np.maximum(30.0 - 9.0 * t, 0.0)
    for k in range(n):
        # slip per wheel: cycles up to lock and back, rear a bit lower, noise on top
        base = 0.25 + 0.25 * np.sin(2 * np.pi * 2.5 * t[k] + np.arange(4))
        lam = np.clip(base * np.array([1.0, 1.1, 0.7, 0.8]) + 0.01 * rng.standard_normal(4),
                      -0.05, 1.0)
        omega = v[k] * (1.0 - lam) / R
        pedal = 1.0 if t[k] < 1.2 or t[k] > 1.5 else 0.0  # a release and a new application
        driver = [2500.0 * pedal] * 2 + [1200.0 * pedal] * 2
        applied = [d * (0.6 + 0.4 * math.sin(7 * t[k] + i)) for i, d in enumerate(driver)]
        yield float(t[k]) + 0.5, list(omega), [float(v[k])] * 4, driver, applied


def _measurements(n: int, accel_g_amp: float = 0.0):
    """One wheel's measurements through a stop (the truth of :func:`_inputs`, wheel 0 and
    the rear wheel 2 with wheel 0 as its front), with steering; ``accel_g_amp`` replaces
    the wheel acceleration by a 6 Hz oscillation of that amplitude in g (so that the
    rule-based phases that need a strong re-acceleration are reached)."""
    from brakesim.sensors import WheelMeasurement

    prev = None
    for k, (t_s, omega, v, driver, applied) in enumerate(_inputs(n)):
        accel = 0.0 if prev is None else (omega[0] - prev) * R / H
        if accel_g_amp:
            accel = accel_g_amp * 9.80665 * math.sin(2 * math.pi * 6.0 * k * H) - 3.0
        prev = omega[0]
        steer = 0.1 * math.sin(3.0 * t_s)
        slip = (v[0] - omega[0] * R) / max(v[0], 0.1)
        yield WheelMeasurement(t_s, omega[0], omega[0] * R, v[0], slip, accel, driver[0],
                               applied[0], steer, omega[1], slip)


ORACLE_CASES = {
    "slip_pid": ("slip_pid", {"setpoint": 0.17, "pid": "car_24k"}, 0.0),
    "slip_pid_curve": ("slip_pid", {"setpoint": 0.12, "curve_gain_per_rad": 5.0,
                                    "curve_floor": 0.6,
                                    "pid": {"track_measured_torque": True}}, 0.0),
    "slip_pid_release_rate": ("slip_pid", {"activation": {"tb_release_rate_max": 9000.0,
                                                          "tb_rate_filter_s": 0.0}}, 0.0),
    "relative_slip": ("relative_slip", None, 0.0),
    "deceleration": ("deceleration", None, 0.0),
    "rule_based": ("rule_based", None, 0.0),
    "rule_based_fast": ("rule_based", {"reaccel_timeout_s": 0.2}, 14.0),
}


@pytest.mark.parametrize("case", sorted(ORACLE_CASES))
def test_kernel_controllers_follow_the_oracle(case):
    """brakesim.control's controllers (one record kernel each) against tests/oracle/control.py
    (the plain-Python implementation), sample by sample on the same measurements.
    Tolerances: torques, set-point, measured value and T_bContr within 1e-12 N m (or 1e-12
    of the regulated variable) absolute; mode sequences identical. Every FSM state (and
    every rule phase over the two rule_based cases) must be visited."""
    from oracle.control import make_oracle

    kind, params, accel_amp = ORACLE_CASES[case]
    ctrl = make_controller(kind, params, wheel="RL", is_front=False, sample_time_s=H)
    ref = make_oracle(ctrl)
    seen = []
    for m in _measurements(4000, accel_amp):
        u = ctrl.update(m)
        u_ref = ref.update(m)
        assert abs(u - u_ref) <= 1e-12, (m.t_s, u, u_ref)
        assert ctrl.state == ref.state, m.t_s
        assert ctrl.active == ref.active, m.t_s
        for name in ("setpoint", "measured", "driver_torque_nm", "controller_torque_nm"):
            assert abs(getattr(ctrl, name) - getattr(ref, name)) <= 1e-12, (name, m.t_s)
        seen.append(ctrl.state)
    visited = set(seen)
    if kind == "rule_based":
        assert {"off", "hold", "dump", "hold_reaccel", "build_staged"} <= visited, visited
        if case == "rule_based_fast":
            assert set(PHASES) == visited, visited
    else:
        assert set(ctrl.MODES) == visited, visited
    ctrl.reset()
    ref.reset()
    assert (ctrl.state, ctrl.setpoint, ctrl.measured) == (ref.state, ref.setpoint, ref.measured)
