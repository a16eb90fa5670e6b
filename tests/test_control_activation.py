"""Activation FSM (Figure 3.10, (3.19), Table 3.1), transition by transition.

References: the conditions as written in Section 3.7 with the Table 3.1 values, and, for
the low-speed hold torque, an independent first-order filter of the controller's own
outputs computed here.
"""

from __future__ import annotations

import math
from itertools import pairwise

import pytest
from factories import make_measurement

from brakesim.control import make_controller
from brakesim.control.activation import ActivationParams
from brakesim.sensors import WheelMeasurement

H = 0.001
T_DR = 1500.0


def meas(slip: float = 0.02, v: float = 20.0, t_dr: float = T_DR, **kw) -> WheelMeasurement:
    return make_measurement(slip, v, t_dr, **kw)


def slip_ctrl(**params):
    return make_controller("slip_pid", params, wheel="FL", is_front=True, sample_time_s=H)


def fsm_state(c):
    """The controller's activation-FSM state record (brakesim.control.activation.FSM_STATE)."""
    return c.state_array[0]["fsm"]


def pid_state(c):
    """The controller's PID state record (brakesim.control.pid.PID_STATE)."""
    return c.state_array[0]["pid"]


def warm(c, n: int = 500, **kw) -> float:
    out = 0.0
    for _ in range(n):
        out = c.update(meas(**kw))
    return out


def ramp(c, slip0: float, slip1: float, n: int, **kw) -> float:
    """Move the slip linearly (measured signals are continuous, no test-made kicks)."""
    out = 0.0
    for k in range(1, n + 1):
        out = c.update(meas(slip=slip0 + (slip1 - slip0) * k / n, **kw))
    return out


def test_table_3_1_defaults() -> None:
    p = ActivationParams()
    assert (p.rho_off, p.rho_on, p.rho) == (0.9, 1.02, 0.97)
    assert (p.lambda1_th, p.lambda2_th, p.tb_rate_max) == (0.2, 0.1, 5000.0)
    assert (p.v_on_mps, p.v_stop_mps, p.h_v_mps) == (2.5, 0.05, 0.5)


def test_all_conditions_true_activates() -> None:
    c = slip_ctrl()
    warm(c)
    assert c.state == "off" and not c.active
    c.update(meas(slip=0.25))
    assert c.state == "active" and c.active


def test_slip_condition_alone_false_stays_off() -> None:
    # slip 0.15 < lambda1_th = 0.2 at constant driver torque; the torque condition holds.
    c = slip_ctrl()
    warm(c)
    for _ in range(300):
        c.update(meas(slip=0.15))
        assert c.state == "off"
        assert T_DR > 1.02 * c.controller_torque_nm  # condition 2 true meanwhile


def test_torque_condition_alone_false_stays_off() -> None:
    # Set-point 0.3 above the slip 0.25: the controller wants more than the driver.
    c = slip_ctrl(setpoint=0.3)
    for _ in range(300):
        c.update(meas(slip=0.25))
        assert c.state == "off"
        assert not T_DR > 1.02 * c.controller_torque_nm


def test_speed_condition_alone_false_stays_off() -> None:
    c = slip_ctrl()
    warm(c, v=2.4)
    for _ in range(300):
        c.update(meas(slip=0.25, v=2.4))
        assert c.state == "off_low_speed" and not c.active
        assert T_DR > 1.02 * c.controller_torque_nm


def test_threshold_falls_to_lambda2_under_hard_braking() -> None:
    # Driver ramping at Tdot_bMax = 5000 N m/s: threshold -> lambda2_th = 0.1, so slip 0.15
    # activates; at constant torque the same slip does not (test above).
    c = slip_ctrl()
    t = 200.0
    for _ in range(200):
        c.update(meas(slip=0.05, t_dr=t))
        t += 5000.0 * H
    assert fsm_state(c)["slip_threshold"] == pytest.approx(0.1, abs=1e-6)
    assert c.state == "off"
    c.update(meas(slip=0.15, t_dr=t))
    assert c.state == "active"


def test_half_rate_gives_interpolated_threshold() -> None:
    c = slip_ctrl()
    t = 200.0
    for _ in range(300):
        c.update(meas(slip=0.05, t_dr=t))
        t += 2500.0 * H
    assert fsm_state(c)["slip_threshold"] == pytest.approx(0.15, abs=1e-6)  # linear interpolation


def _activate(c) -> None:
    warm(c)
    c.update(meas(slip=0.25))
    assert c.state == "active"


def test_release_deactivates_and_resets() -> None:
    c = slip_ctrl()
    _activate(c)
    ramp(c, 0.25, 0.12, 100)
    assert c.state == "active"
    out = c.update(meas(slip=0.12, t_dr=0.0))
    assert c.state == "off" and out == 0.0
    # reset: integral state = driver torque (0), filter empty
    assert pid_state(c)["integral_nm"] == 0.0 and pid_state(c)["filter_state"] == 0.0


def test_partial_release_below_rho_off_deactivates() -> None:
    c = slip_ctrl()
    _activate(c)
    ramp(c, 0.25, 0.12, 100)
    assert c.state == "active"
    t_contr = c.controller_torque_nm
    c.update(meas(slip=0.12, t_dr=0.95 * t_contr))  # not below rho_off: stays
    assert c.state == "active"
    t_dr = 0.85 * c.controller_torque_nm
    out = c.update(meas(slip=0.12, t_dr=t_dr))
    assert c.state == "off" and out == t_dr
    assert pid_state(c)["integral_nm"] == t_dr  # reset to track the driver


def test_low_speed_hold_applies_rho_times_filtered_torque() -> None:
    # the design chapter's completion law alone (T_b = rho T_bLPF): no floor, no ramp
    c = slip_ctrl(activation={"hold_from_road": False, "hold_ramp_nmps": 0.0})
    warm(c)
    outs = [c.update(meas(slip=0.25))]
    assert c.state == "active"
    # independent T_bLPF: first-order filter (tau = 0.1 s) of the outputs, starting from
    # the driver torque at activation
    alpha = 1.0 - math.exp(-H / 0.1)
    lpf = T_DR + alpha * (outs[0] - T_DR)
    for k in range(400):
        slip = 0.25 - 0.16 * min(k, 200) / 200  # back to the set-point 0.09
        outs.append(c.update(meas(slip=slip, v=10.0)))
        lpf += alpha * (outs[-1] - lpf)
    assert c.state == "active"
    c.update(meas(slip=0.09, v=2.5))
    assert c.state == "low_speed_hold" and not c.active
    hold = [c.update(meas(slip=0.09, v=2.0)) for _ in range(300)]
    assert c.state == "low_speed_hold"
    assert hold[-1] == pytest.approx(0.97 * lpf, rel=1e-9)
    assert hold[-1] == hold[-2]  # constant torque


def test_stop_ends_low_speed_hold() -> None:
    c = slip_ctrl()
    _activate(c)
    ramp(c, 0.25, 0.1, 100)
    warm(c, n=100, slip=0.1, v=2.0)
    assert c.state == "low_speed_hold"
    out = c.update(meas(slip=0.3, v=0.04))
    assert c.state == "off_low_speed" and out == T_DR
    assert pid_state(c)["integral_nm"] == T_DR  # reset to track the driver


def test_release_ends_low_speed_hold() -> None:
    c = slip_ctrl()
    _activate(c)
    ramp(c, 0.25, 0.1, 100)
    warm(c, n=100, slip=0.1, v=2.0)
    assert c.state == "low_speed_hold"
    lpf = fsm_state(c)["torque_lpf_nm"]
    c.update(meas(slip=0.1, v=2.0, t_dr=0.91 * lpf))
    assert c.state == "low_speed_hold"
    c.update(meas(slip=0.1, v=2.0, t_dr=0.89 * lpf))
    assert c.state == "off_low_speed"


def test_hysteresis_prevents_chatter_near_v_on() -> None:
    c = slip_ctrl()
    states = []
    for k in range(400):
        v = 2.4 if k % 2 else 2.9  # around v_on = 2.5, inside v_on + h_v = 3.0
        c.update(meas(v=v))
        states.append(c.state)
    changes = sum(1 for a, b in pairwise(states) if a != b)
    assert states[0] == "off" and changes == 1 and states[-1] == "off_low_speed"
    c.update(meas(v=3.01))
    assert c.state == "off"


def test_bumpless_activation_step_below_2_percent() -> None:
    c = slip_ctrl()
    prev = warm(c, n=300)
    prev_contr = c.controller_torque_nm
    slip = 0.02
    while c.state == "off":
        slip += 0.001  # slip rising at 1 /s towards lock
        prev_contr = c.controller_torque_nm
        out = c.update(meas(slip=slip))
        if c.state == "off":
            prev = out
    assert c.state == "active"
    assert abs(out - prev) < 0.02 * T_DR
    # The re-initialisation is what makes it bumpless: the tracking controller's torque
    # just before activation was far below the driver's.
    assert T_DR - prev_contr > 0.05 * T_DR


def test_reactivation_after_reset_is_bumpless() -> None:
    c = slip_ctrl()
    _activate(c)
    ramp(c, 0.25, 0.12, 100)
    c.update(meas(slip=0.12, t_dr=0.0))
    assert c.state == "off"
    prev = 0.0
    t = 0.0
    for _ in range(400):  # new stop: driver ramps up, slip rises
        t = min(T_DR, t + 5.0)
        slip = 0.02 + 0.2 * t / T_DR
        out = c.update(meas(slip=slip, t_dr=t))
        if c.state == "active":
            break
        prev = out
    assert c.state == "active"
    assert abs(out - prev) < 0.02 * t


def test_no_reactivation_until_the_slip_recovers() -> None:
    """After a release the FSM is disarmed until slip < lambda2_th: a pedal re-applied
    while the wheel is still slipping (the EMB ramping down) does not re-activate at once,
    and does once the wheel has recovered and slips again."""
    c = slip_ctrl()
    _activate(c)
    c.update(meas(slip=0.25, t_dr=0.0, applied_torque_nm=1400.0))
    assert c.state == "off"
    # driver back on hard while the slip is still high: (3.19) holds, but disarmed
    for _ in range(50):
        c.update(meas(slip=0.25, t_dr=T_DR, applied_torque_nm=200.0))
        assert c.state == "off"
    ramp(c, 0.25, 0.05, 100, applied_torque_nm=200.0)  # the wheel recovers: re-armed
    assert c.state == "off"
    ramp(c, 0.05, 0.25, 100, applied_torque_nm=200.0)  # and slips again: activates
    assert c.state == "active"


J_KGM2, R_M = 1.7, 0.344  # the full car's wheel


def _releasing_into_hold(c, road_nm: float, n: int = 1000) -> float:
    """Active at 10 m/s with the slip far above the set-point (the regulator releases to 0)
    while the road carries ``road_nm`` on the wheel: applied 0, the wheel spun up by the
    road at (r/J) road_nm. Returns the independent filtered T_road (tau 0.1 s, from 0 at the
    activation) just before the hand-over."""
    _activate(c)
    alpha = 1.0 - math.exp(-H / 0.1)
    carried = None
    for _ in range(n):
        c.update(meas(slip=0.6, v=10.0, applied_torque_nm=0.0,
                      wheel_accel_mps2=road_nm * R_M / J_KGM2))
        carried = road_nm if carried is None else carried + alpha * (road_nm - carried)
    assert c.state == "active" and c.controller_torque_nm <= 0.0  # releasing
    return carried


def test_hold_entered_while_releasing_keeps_the_torque_the_wheel_carried() -> None:
    # A wheel handed over while its regulator releases (output 0) would otherwise be held
    # at rho times the (small) filtered command and the car would roll on. The hold keeps
    # rho times the torque the road carried, T_road = T_b + (J/r) dv_w/dt, filtered as
    # T_bLPF is. Reference: that filter computed here. Tolerance: 2 % (the filter's start
    # and the road filter's 5 ms lag).
    c = slip_ctrl(activation={"wheel_inertia_kgm2": J_KGM2, "wheel_radius_m": R_M,
                              "hold_ramp_nmps": 0.0})
    carried = _releasing_into_hold(c, 600.0)
    out = c.update(meas(slip=0.6, v=2.4, applied_torque_nm=0.0, wheel_accel_mps2=0.0))
    assert c.state == "low_speed_hold"
    held = [c.update(meas(slip=0.3, v=2.3 - 0.001 * k, applied_torque_nm=400.0))
            for k in range(300)]
    assert held[-1] == pytest.approx(0.97 * carried, rel=0.02)
    assert c.controller_torque_nm == held[-1]  # the log says what is applied
    assert out <= held[-1]


def test_hold_rises_towards_the_driver_while_the_car_does_not_slow() -> None:
    # With the car's speed not falling (deceleration 0 < 0.3 m/s^2) the held torque rises at
    # hold_ramp_nmps (1000 N m/s) up to the driver's demand; while the car decelerates at
    # 2 m/s^2 it stays. Reference: ramp rate x time. Tolerance: one sample's step.
    for decel, rises in ((0.0, True), (2.0, False)):
        c = slip_ctrl(activation={"wheel_inertia_kgm2": J_KGM2, "wheel_radius_m": R_M})
        _releasing_into_hold(c, 300.0)
        v = 2.4
        c.update(meas(slip=0.6, v=v, applied_torque_nm=0.0, wheel_accel_mps2=0.0))
        assert c.state == "low_speed_hold"
        for _ in range(800):  # the deceleration filter (tau 0.1 s) forgets the step to 2.4 m/s
            v -= decel * H
            c.update(meas(slip=0.3, v=v, applied_torque_nm=300.0, wheel_accel_mps2=0.0))
        a = c.update(meas(slip=0.3, v=v, applied_torque_nm=300.0, wheel_accel_mps2=0.0))
        b = c.update(meas(slip=0.3, v=v, applied_torque_nm=300.0, wheel_accel_mps2=0.0))
        if rises:
            assert b - a == pytest.approx(1000.0 * H, abs=1e-9)
            assert b > 0.97 * 300.0 + 100.0  # rising for the last 0.25 s at least
        else:
            assert b == a == pytest.approx(0.97 * 300.0, rel=0.02)
        for _ in range(3000):
            c.update(meas(slip=0.3, v=v, applied_torque_nm=300.0, wheel_accel_mps2=0.0))
        assert c.controller_torque_nm <= T_DR + 1e-9


def test_activation_starts_from_the_torque_the_road_carries() -> None:
    # At activation the regulator starts from T_road = T_b + (J/r) dv_w/dt, not from the
    # driver's ramp: with 1500 N m applied and the wheel decelerating at 60 m/s^2 the road
    # carries 1500 - (1.7/0.344) 60 = 1203 N m (computed here). Tolerance 1e-6 N m; the
    # output itself falls from the previous command at the release rate limit.
    c = slip_ctrl(activation={"wheel_inertia_kgm2": J_KGM2, "wheel_radius_m": R_M,
                              "road_torque_filter_s": 0.0})
    for _ in range(50):
        c.update(meas(slip=0.05, t_dr=1500.0, applied_torque_nm=1500.0, wheel_accel_mps2=-9.0))
    assert c.state == "off"
    c.update(meas(slip=0.25, t_dr=1500.0, applied_torque_nm=1500.0, wheel_accel_mps2=-60.0))
    assert c.state == "active"
    road = 1500.0 - J_KGM2 / R_M * 60.0
    assert c.controller_torque_nm == pytest.approx(road, abs=1e-6)
