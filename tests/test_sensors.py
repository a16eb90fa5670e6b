"""Sensor model: ideal = truth, encoder bound, seeded noise, reference-speed estimator.

References: the truth fed in, the one-tooth-per-window bound of an edge counter, the
parameter std for the noise, and the closed-form slopes of the rate-limited estimator.
The compiled law (:func:`brakesim.sensors.tone_ring_step`,
:func:`~brakesim.sensors.measure_wheels`, the speed estimator and
:func:`~brakesim.sensors.slips`, through :class:`Sensors`) is also compared with
the plain-Python oracle ``tests/oracle/sensors.py`` on a long synthetic stop with lock-ups,
in every sensor mode (the edge counter, the tone ring timed edge by edge with pitch errors,
the production preset): 1e-12 relative, 1e-12 absolute (m/s, rad/s, m/s^2, slip),
pass-through inputs exactly; and with itself run under ``NUMBA_DISABLE_JIT=1`` (same
tolerance: compiled and interpreted ``expm1``/division may round differently). The tone
ring's physics (timer bound, pitch pattern) is checked in ``tests/test_tone_ring.py``, the
inertial sensor in ``tests/test_imu.py``.
"""

from __future__ import annotations

import dataclasses
import json
import math
import os
import random
import statistics
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from oracle.sensors import OracleSensors, modelled

from brakesim import sensors as sensor_module
from brakesim.core.records import (
    CONTACT_OUT,
    CONTROL_INPUT,
    ESTIMATE,
    ESTIMATE_WHEEL,
    IMU_MEASUREMENT,
    MEASUREMENT,
    TELEMETRY,
)
from brakesim.estimation import estimate, estimator_records
from brakesim.sensors import PRESETS, NoiseDraws, SensorParams, Sensors, sensor_records

H = 0.001
FRONT = (0, 1, 0, 1)  # FL, FR, RL, RR
R = (0.3, 0.3, 0.31, 0.31)
Z = (0.0, 0.0, 0.0, 0.0)


def test_ideal_measurement_equals_truth() -> None:
    s = Sensors(SensorParams(), FRONT)
    omegas = (70.0, 71.0, 60.0, 65.0)
    v = (22.0, 22.5, 21.9, 22.4)
    out = s.measure(
        0.0, omegas, R, v, (1000.0, 1001.0, 500.0, 501.0), (990.0,) * 4, (0.1, 0.1, 0.0, 0.0)
    )
    for i, m in enumerate(out):
        assert m.omega_radps == omegas[i]
        assert m.wheel_speed_mps == omegas[i] * R[i]
        assert m.vehicle_speed_mps == v[i]
        assert m.slip == pytest.approx((v[i] - omegas[i] * R[i]) / v[i], rel=1e-15)
        assert m.front_omega_radps == omegas[FRONT[i]]
        assert m.front_slip == out[FRONT[i]].slip
        assert m.wheel_accel_mps2 == 0.0  # no history on the first sample
    assert out[2].driver_torque_nm == 500.0 and out[0].steering_rad == 0.1
    assert out[3].applied_torque_nm == 990.0


def test_wheel_accel_is_backward_difference_of_wheel_speed() -> None:
    s = Sensors(SensorParams(), FRONT)
    slope = -150.0  # rad/s^2
    for k in range(5):
        w = 80.0 + slope * k * H
        out = s.measure(k * H, (w,) * 4, R, (25.0,) * 4, Z, Z, Z)
    assert out[0].wheel_accel_mps2 == pytest.approx(slope * R[0], rel=1e-9)
    assert out[3].wheel_accel_mps2 == pytest.approx(slope * R[3], rel=1e-9)


def test_slip_denominator_floor() -> None:
    s = Sensors(SensorParams(slip_speed_min_mps=0.1), FRONT)
    out = s.measure(0.0, (0.0,) * 4, R, (0.05,) * 4, Z, Z, Z)
    assert out[0].slip == pytest.approx(0.05 / 0.1)


@pytest.mark.parametrize("window_s", [0.0, 0.01])
@pytest.mark.parametrize("given_angles", [False, True])
def test_quantisation_error_below_one_tooth_per_window(window_s: float, given_angles: bool) -> None:
    teeth = 48
    pitch = 2.0 * math.pi / teeth
    s = Sensors(SensorParams(encoder_teeth=teeth, encoder_window_s=window_s,
                             encoder_mode="count"), FRONT)
    w_samples = max(1, round(window_s / H))
    angles = [0.3, 1.0, 2.0, 0.0]
    hist = []
    for k in range(600):
        t = k * H
        omegas = [80.0 - 50.0 * t + 3.0 * i for i in range(4)]  # decelerating wheels
        if k:
            angles = [a + w * H for a, w in zip(angles, omegas, strict=True)]
        hist.append(list(angles))
        out = s.measure(
            t, omegas, R, (25.0,) * 4, Z, Z, Z, spin_angles_rad=angles if given_angles else None
        )
        if k >= w_samples:
            for i in range(4):
                mean_rate = (angles[i] - hist[k - w_samples][i]) / (w_samples * H)
                err = abs(out[i].omega_radps - mean_rate)
                assert err < pitch / (w_samples * H) + 1e-9
                if not given_angles:
                    continue
                # counting edges: the measurement is a whole number of teeth per window
                n = out[i].omega_radps * w_samples * H / pitch
                assert abs(n - round(n)) < 1e-6


def test_quantisation_is_really_applied() -> None:
    s = Sensors(SensorParams(encoder_teeth=48, encoder_mode="count"), FRONT)
    seen = set()
    for k in range(50):
        seen.add(round(s.measure(k * H, (80.0,) * 4, R, (25.0,) * 4, Z, Z, Z)[0].omega_radps, 6))
    assert seen - {80.0}  # values are multiples of the tooth rate, not 80 rad/s
    assert all(
        abs(x / (2 * math.pi / 48 / H) - round(x / (2 * math.pi / 48 / H))) < 1e-6
        for x in seen - {80.0}
    )


def test_seeded_noise_is_reproducible_and_has_the_std() -> None:
    def run(seed: int) -> list[float]:
        s = Sensors(SensorParams(omega_noise_std_radps=0.5, seed=seed), FRONT)
        vals = []
        for k in range(5000):
            vals.extend(
                m.omega_radps - 80.0 for m in s.measure(k * H, (80.0,) * 4, R, (25.0,) * 4, Z, Z, Z)
            )
        return vals

    a, b, c = run(7), run(7), run(8)
    assert a == b
    assert a != c
    # 20000 draws: the sample std is within 3 % of 0.5 (its standard error is ~0.5 %)
    assert statistics.pstdev(a) == pytest.approx(0.5, rel=0.03)
    assert abs(statistics.fmean(a)) < 0.02


def test_reset_restarts_the_noise_sequence() -> None:
    s = Sensors(SensorParams(omega_noise_std_radps=1.0, seed=1), FRONT)
    first = s.measure(0.0, (80.0,) * 4, R, (25.0,) * 4, Z, Z, Z)
    s.measure(H, (80.0,) * 4, R, (25.0,) * 4, Z, Z, Z)
    s.reset()
    assert s.measure(0.0, (80.0,) * 4, R, (25.0,) * 4, Z, Z, Z) == first


def test_estimate_follows_free_rolling_wheels() -> None:
    # Vehicle decelerating at 8 m/s^2 < a_dec with wheels rolling: estimate = wheel speed.
    p = SensorParams(speed_source="estimated", estimate_decel_max_mps2=12.0)
    s = Sensors(p, FRONT)
    for k in range(1000):
        v = 25.0 - 8.0 * k * H
        out = s.measure(k * H, [v / r for r in R], R, (99.0,) * 4, Z, Z, Z)
        assert out[0].vehicle_speed_mps == pytest.approx(v, rel=1e-12)
        assert out[0].slip == pytest.approx(0.0, abs=1e-12)


def test_estimate_falls_at_a_dec_when_all_wheels_lock() -> None:
    p = SensorParams(speed_source="estimated", estimate_decel_max_mps2=12.0)
    s = Sensors(p, FRONT)
    s.measure(0.0, [25.0 / r for r in R], R, Z, Z, Z, Z)
    for k in range(1, 500):
        out = s.measure(k * H, Z, R, Z, Z, Z, Z)  # all wheels locked
        assert out[0].vehicle_speed_mps == pytest.approx(25.0 - 12.0 * k * H, rel=1e-9)
        assert out[0].slip == pytest.approx(1.0)


def test_estimate_rise_is_rate_limited_and_never_above_fastest_wheel() -> None:
    p = SensorParams(
        speed_source="estimated", estimate_accel_max_mps2=5.0, estimate_decel_max_mps2=12.0
    )
    s = Sensors(p, FRONT)
    prev = None
    for k in range(400):
        # wheels dip (ABS cycle) and recover above the estimate
        wheel_v = 20.0 - (6.0 if 100 <= k < 200 else 0.0) + (2.0 if k >= 300 else 0.0)
        out = s.measure(k * H, [wheel_v / r for r in R], R, Z, Z, Z, Z)
        v_est = out[0].vehicle_speed_mps
        top = max(m.wheel_speed_mps for m in out)
        if prev is not None:
            assert v_est <= prev + 5.0 * H + 1e-12
            assert v_est >= prev - 12.0 * H - 1e-12
            assert v_est <= max(top, prev - 12.0 * H) + 1e-12
        prev = v_est
    # closed form: 100 samples falling at 12 m/s^2, then 200 rising at 5 m/s^2
    assert prev == pytest.approx(20.0 - 100 * 12.0 * H + 200 * 5.0 * H, abs=1e-9)


@pytest.mark.parametrize(
    "kwargs, field",
    [
        ({"omega_noise_std_radps": -1.0}, "omega_noise_std_radps"),
        ({"encoder_teeth": -2}, "encoder_teeth"),
        ({"encoder_teeth": 2.5}, "encoder_teeth"),
        ({"speed_source": "gps"}, "speed_source"),
        ({"estimate_decel_max_mps2": 0.0}, "estimate_decel_max_mps2"),
        ({"encoder_window_s": math.inf}, "encoder_window_s"),
        ({"encoder_mode": "edges"}, "encoder_mode"),
        ({"timer_resolution_s": -1e-6}, "timer_resolution_s"),
        ({"timer_resolution_s": math.nan}, "timer_resolution_s"),
        ({"tooth_pitch_error": -0.01}, "tooth_pitch_error"),
        ({"tooth_pitch_error": 0.5}, "tooth_pitch_error"),
        ({"wheel_speed_min_mps": -0.1}, "wheel_speed_min_mps"),
        ({"accel_bias_mps2": math.inf}, "accel_bias_mps2"),
        ({"accel_noise_mps2": -0.1}, "accel_noise_mps2"),
        ({"gyro_noise_radps": math.nan}, "gyro_noise_radps"),
        ({"preset": "race"}, "preset"),
        ({"tooth_learning_revs": 0.5}, "tooth_learning_revs"),
        ({"tooth_learning_revs": -1.0}, "tooth_learning_revs"),
        ({"tooth_learning_revs": float("nan")}, "tooth_learning_revs"),
        ({"tooth_learning_gate": 0.0}, "tooth_learning_gate"),
        ({"tooth_learning_gate": float("inf")}, "tooth_learning_gate"),
    ],
)
def test_invalid_sensor_params(kwargs: dict, field: str) -> None:
    with pytest.raises(ValueError, match=field):
        SensorParams(**kwargs)


def test_bad_front_index() -> None:
    with pytest.raises(ValueError, match=r"front_index\[2\]"):
        Sensors(SensorParams(), (0, 1, 7, 1))


def test_default_sensors_take_front_index_at_measure_time() -> None:
    s = Sensors()
    with pytest.raises(ValueError, match="front_index"):
        s.measure(0.0, (80.0,) * 4, R, (25.0,) * 4, Z, Z, Z)
    front = [0, 1, 0, 1]
    out = s.measure(0.0, (80.0, 81.0, 70.0, 71.0), R, (25.0,) * 4, Z, Z, Z, front_index=front)
    assert out[3].front_omega_radps == 81.0 and out[2].omega_radps == 70.0
    assert s.measure(H, (80.0,) * 4, R, (25.0,) * 4, Z, Z, Z, front_index=front)[0].t_s == H


# --- the compiled law against the plain-Python oracle ----------------------------------

RTOL = ATOL = 1e-12


def synthetic_stop(h: float = H, duration_s: float = 3.6, jitter: bool = False):
    """Truth of a 4-wheel stop from 30 m/s at 9 m/s^2 to standstill: per sample
    (t, spins, wheel-centre speeds, spin angles, driver torques, applied torques, steer).

    The wheels cycle in slip (0..0.25, different phases), each locks alone once
    (omega = 0 for 80 ms), all four lock together in 2.0..2.15 s, and the outer wheels run
    2 % faster (a curve). Angles: trapezoid integral of the spin. ``jitter`` moves the
    sample times by up to 20 us (dt not constant).
    """
    rows = []
    angles = [0.1, 2.0, 4.0, 5.5]
    prev = None
    for k in range(round(duration_s / h)):
        t = k * h + (2e-5 * math.sin(7.3 * k) if jitter else 0.0)
        v_car = max(0.0, 30.0 - 9.0 * t)
        speeds, spins = [], []
        for i in range(4):
            v = v_car * (1.02 if i % 2 else 1.0)
            slip = 0.125 * (1.0 - math.cos(2 * math.pi * (3.1 + 0.4 * i) * t + i))
            if 0.5 + 0.35 * i <= t < 0.58 + 0.35 * i or 2.0 <= t < 2.15:
                slip = 1.0
            speeds.append(v)
            spins.append(v * (1.0 - slip) / R[i])
        if prev is not None:
            dt = t - prev[0]
            pairs = zip(angles, spins, prev[1], strict=True)
            angles = [a + 0.5 * (w + w0) * dt for a, w, w0 in pairs]
        prev = (t, spins)
        drv = [1200.0 - 100.0 * i for i in range(4)]
        applied = [900.0 + 10.0 * i + 50.0 * math.sin(3 * t) for i in range(4)]
        steer = [0.02 * math.sin(t), 0.021 * math.sin(t), 0.0, 0.0]
        rows.append((t, spins, speeds, list(angles), drv, applied, steer))
    return rows


def run_sensor(s, rows, given_angles: bool) -> list:
    """Every sample's measurements of ``s`` (a Sensors or an OracleSensors)."""
    return [
        s.measure(t, w, R, v, drv, app, st, spin_angles_rad=ang if given_angles else None)
        for t, w, v, ang, drv, app, st in rows
    ]


COUNT = {"encoder_mode": "count"}
#: the production tone ring as the oracle times it: its edges, pitch errors, timer and
#: minimum speed (no read-out filter between edges, the true vehicle speed)
PRODUCTION_TIMING = modelled(PRESETS["production"])
MODES = {  # name: (parameters, controller period in s)
    "ideal": (SensorParams(), H),
    "noise": (SensorParams(omega_noise_std_radps=0.5, seed=3), H),
    "encoder48": (SensorParams(encoder_teeth=48, **COUNT), H),
    "encoder100_w5ms": (SensorParams(encoder_teeth=100, encoder_window_s=0.005, **COUNT), H),
    "encoder48_w10ms": (SensorParams(encoder_teeth=48, encoder_window_s=0.010, **COUNT), H),
    "encoder60_w3.4ms": (SensorParams(encoder_teeth=60, encoder_window_s=0.0034, **COUNT), H),
    "encoder48_h2ms_w6ms": (
        SensorParams(encoder_teeth=48, encoder_window_s=0.006, **COUNT), 0.002),
    "period48": (SensorParams(encoder_teeth=48), H),
    "period100_w5ms_pitch": (
        SensorParams(encoder_teeth=100, encoder_window_s=0.005, tooth_pitch_error=0.01,
                     seed=4), H),
    "period60_h2ms_vmin": (
        SensorParams(encoder_teeth=60, encoder_window_s=0.006, timer_resolution_s=2e-6,
                     wheel_speed_min_mps=1.0), 0.002),
    "production": (PRODUCTION_TIMING, H),
    "production_noisy_estimated": (
        dataclasses.replace(PRODUCTION_TIMING, omega_noise_std_radps=0.3, seed=12,
                            speed_source="estimated", accel_filter_s=0.004), H),
    "estimated": (SensorParams(speed_source="estimated"), H),
    "estimated_tight": (
        SensorParams(speed_source="estimated", estimate_decel_max_mps2=8.0,
                     estimate_accel_max_mps2=2.0, slip_speed_min_mps=0.5), H),
    "filtered": (SensorParams(accel_filter_s=0.005), H),
    "noise_estimated": (
        SensorParams(omega_noise_std_radps=1.0, seed=9, speed_source="estimated"), H),
    "encoder_filtered": (
        SensorParams(encoder_teeth=100, encoder_window_s=0.003, accel_filter_s=0.01,
                     **COUNT), H),
    "everything": (
        SensorParams(omega_noise_std_radps=0.2, seed=5, encoder_teeth=48,
                     encoder_window_s=0.01, speed_source="estimated", accel_filter_s=0.004,
                     **COUNT),
        H),
    "everything_h2ms": (
        SensorParams(omega_noise_std_radps=0.3, seed=6, encoder_teeth=80,
                     speed_source="estimated", accel_filter_s=0.02, **COUNT), 0.002),
}
_STOPS: dict = {}


def _stop(h: float, jitter: bool):
    if (h, jitter) not in _STOPS:
        _STOPS[h, jitter] = synthetic_stop(h, jitter=jitter)
    return _STOPS[h, jitter]


def _assert_close(got: list, want: list) -> None:
    a = np.array(got, dtype=float)  # samples x wheels x fields
    b = np.array(want, dtype=float)
    assert a.shape == b.shape
    np.testing.assert_allclose(a, b, rtol=RTOL, atol=ATOL)


#: the tone ring timed edge by edge: simulator angles with jittered sample times, and angles
#: integrated here at a constant period (the other two combinations add nothing to it)
TIMED = {name for name, (p, _) in MODES.items() if p.encoder_teeth and p.encoder_mode == "period"}
ORACLE_CASES = [(mode, given, jitter) for mode in sorted(MODES)
                for given in (True, False) for jitter in (False, True)
                if mode not in TIMED or given == jitter]


@pytest.mark.parametrize("mode, given_angles, jitter", ORACLE_CASES)
def test_compiled_law_matches_the_plain_oracle(mode: str, given_angles: bool, jitter: bool):
    params, h = MODES[mode]
    rows = _stop(h, jitter)
    got = run_sensor(Sensors(params, FRONT, sample_time_s=h), rows, given_angles)
    want = run_sensor(OracleSensors(params, FRONT, sample_time_s=h), rows, given_angles)
    _assert_close(got, want)
    # the inputs passed through, exactly
    assert [m[6:9] for ms in got for m in ms] == [m[6:9] for ms in want for m in ms]
    # the stop really visits lock-ups and standstill
    slips = np.array([[m.slip for m in ms] for ms in want])
    assert slips.max() > 0.9 and rows[-1][2][0] == 0.0


def test_oracle_comparison_sees_every_mode_at_work():
    """The modes differ from the truth where they should (the comparison is not vacuous)."""
    rows = _stop(H, False)
    ideal = np.array(run_sensor(Sensors(MODES["ideal"][0], FRONT), rows, True), dtype=float)
    for mode in ("noise", "encoder48", "estimated", "filtered", "period48", "production"):
        other = np.array(run_sensor(Sensors(MODES[mode][0], FRONT), rows, True), dtype=float)
        assert np.abs(other - ideal).max() > 1e-3, mode


def _loop_calls(params: SensorParams, h: float, rows, wheel_x_m=Z, wheel_y_m=Z,
                rear=(False,) * 4):
    """The stepping loop's calls on fresh records (tone_ring_step at the samples here,
    measure_wheels, brakesim.estimation.estimate, slips; CONTACT_OUT truth, rows of a
    NoiseDraws table, the rows' torques and steering as the inputs, the applied torque as
    the demand, zero IMU reading and telemetry), each sample's MEASUREMENT rows."""
    rec = sensor_records(params, h, 4)
    est = estimator_records(
        params.speed_source, decel_max_mps2=params.estimate_decel_max_mps2,
        accel_max_mps2=params.estimate_accel_max_mps2, kalman=params.kalman,
        sample_time_s=h, wheel_x_m=wheel_x_m, wheel_y_m=wheel_y_m, rear=rear)
    p, s = rec.params[0], rec.state[0]
    draws = NoiseDraws(params, 4)
    table = np.zeros((64, draws.columns))
    truth = np.zeros(4, dtype=CONTACT_OUT)
    meas = np.zeros(4, dtype=MEASUREMENT)
    imu, inputs = np.zeros(1, IMU_MEASUREMENT), np.zeros(4, CONTROL_INPUT)
    tel, out, out_w = np.zeros(4, TELEMETRY), np.zeros(1, ESTIMATE), np.zeros(4, ESTIMATE_WHEEL)
    radius = np.array(R)
    got = []
    for k, (t, w, v, ang, drv, app, steer) in enumerate(rows):
        if k % len(table) == 0:
            draws.fill(table)
        truth["omega_radps"] = w
        truth["v_long_mps"] = v
        inputs["t_s"], inputs["driver_torque_nm"] = t, drv
        inputs["applied_torque_nm"], inputs["demand_nm"], inputs["steer_rad"] = app, app, steer
        first = s["first_sample"] != 0
        dt = h if first else t - s["t_prev_s"]
        angles = np.array(ang)
        sensor_module.tone_ring_step(p, rec.wheels, rec.edges, rec.teeth, t, angles)
        sensor_module.measure_wheels(p, s, rec.wheels, rec.ring, rec.edges, t, truth, angles,
                                     table[k % len(table)], radius, meas)
        estimate(est.params[0], est.state[0], est.wheels, first, dt, truth, meas, imu, inputs,
                 tel, out, out_w)
        sensor_module.slips(p, meas)
        got.append(meas.tolist())
    return got


@pytest.mark.parametrize("mode", ["everything", "production_noisy_estimated", "production",
                                  "encoder48"])
def test_loop_kernels_give_the_class_results(mode):
    """The calls of the stepping loop give what Sensors gives, bit for bit (the same
    kernels: the class holds no law of its own), in count and period mode, with the true,
    the reference and (production) the kalman speed."""
    params, h = MODES[mode]
    if mode == "production":
        params = PRESETS["production"]
    rows = _stop(h, False)[:600]
    want = run_sensor(Sensors(params, FRONT, sample_time_s=h), rows, True)
    got = _loop_calls(params, h, rows)
    for k in range(len(rows)):
        assert got[k] == [m[1:6] for m in want[k]]


def test_sensors_speed_is_the_estimators():
    """Sensors' vehicle speed comes from brakesim.estimation with the parameters' source
    and the given wheel geometry and IMU reading: a kalman estimate on production sensing
    with an accelerometer reading of -8 m/s^2 while the wheels decelerate at 8 m/s^2
    stays within 1 % of the wheels' speed (they are free rolling: no torque), and a
    constant +3 m/s^2 reading with wheels at a constant speed (the reading is wrong) pulls
    the estimate above the wheels (the Kalman filter weighs both: the estimate must
    differ from the wheels', which it would not if the IMU were ignored); the geometry is
    checked for length."""
    prod = PRESETS["production"]
    geo = dict(wheel_x_m=(1.3, 1.3, -1.4, -1.4), wheel_y_m=(0.8, -0.8, 0.8, -0.8),
               rear=(False, False, True, True))
    s = Sensors(prod, FRONT, **geo)
    for k in range(800):
        v = 25.0 - 8.0 * k * H
        out = s.measure(k * H, [v / r for r in R], R, Z, Z, Z, Z,
                        imu=(-8.0 + prod.accel_bias_mps2, 0.0, 9.81, 0.0, 0.0, 0.0))
    assert out[0].vehicle_speed_mps == pytest.approx(v, rel=0.01)
    assert s.estimate[0]["vehicle_speed_mps"] == pytest.approx(v, rel=0.01)
    s = Sensors(prod, FRONT, **geo)
    for k in range(300):
        out = s.measure(k * H, [20.0 / r for r in R], R, Z, Z, Z, Z,
                        imu=(3.0, 0.0, 9.81, 0.0, 0.0, 0.0))
    assert out[0].vehicle_speed_mps > 20.0 + 1e-3
    with pytest.raises(ValueError, match="wheel_x_m"):
        Sensors(prod, FRONT, wheel_x_m=(0.0, 0.0))


def test_noise_draws_are_the_seeded_gauss_sequence():
    p = SensorParams(omega_noise_std_radps=0.7, seed=11)
    table = np.zeros((5, 3))
    NoiseDraws(p, 3).fill(table)
    g = random.Random(11).gauss
    assert table.ravel().tolist() == [g(0.0, 0.7) for _ in range(15)]


def test_sensor_records_pack_the_parameters():
    p = SensorParams(omega_noise_std_radps=0.1, encoder_teeth=50, encoder_window_s=0.0,
                     speed_source="estimated", accel_filter_s=0.003)
    rec = sensor_records(p, 0.002, 2)
    row = rec.params[0]
    assert row["encoder_pitch_rad"] == 2.0 * math.pi / 50
    assert row["encoder_window_samples"] == 1 and rec.ring.shape == (2, 2, 2)
    assert row["sample_time_s"] == 0.002
    assert rec.state[0]["first_sample"] == 1
    assert row["encoder_period"] == 1 and row["encoder_window_time_s"] == 0.002
    assert row["timer_resolution_s"] == 1e-6 and row["wheel_speed_min_mps"] == 0.0
    # edges of a window and a period at 400 rad/s: 50 * 400 / (2 pi) * 0.004 = 12.7, + 2
    assert rec.edges.shape == (2, 15) and rec.teeth.shape == (2, 51)
    np.testing.assert_allclose(np.diff(rec.teeth, axis=1), 2 * math.pi / 50, rtol=1e-12)
    ideal = sensor_records(SensorParams(), H, 4)
    assert ideal.params[0]["encoder_pitch_rad"] == 0.0 and ideal.edges.shape == (4, 0)
    q = sensor_records(PRESETS["production"], H, 1).params[0]
    assert (q["accel_bias_mps2"], q["accel_noise_mps2"], q["gyro_noise_radps"]) == (
        0.1, 0.05, 0.002)
    assert (q["tooth_pitch_error"], q["wheel_speed_min_mps"]) == (0.002, 0.1)
    assert sensor_records(SensorParams(encoder_teeth=50, encoder_mode="count"), H,
                          1).params[0]["encoder_period"] == 0
    assert row["tooth_learning_revs"] == 0.0 and row["edge_ring_size"] == 15


def test_sensor_records_hold_the_learned_teeth_after_the_edge_times():
    """With tooth learning a row of the edge ring is E edge times (E at least three
    revolutions, 3 N + 1), then N widths at 1 / N and N update counts at 0; the width sum
    is 1 (to rounding); off (or counted edges) the ring is the plain one."""
    p = SensorParams(encoder_teeth=50, tooth_learning_revs=8.0, tooth_learning_gate=0.002)
    rec = sensor_records(p, H, 3)
    row = rec.params[0]
    e = row["edge_ring_size"]
    assert e == 151 and row["encoder_teeth"] == 50 and rec.edges.shape == (3, 151 + 100)
    assert (row["tooth_learning_revs"], row["tooth_learning_gate"]) == (8.0, 0.002)
    assert (rec.edges[:, e:e + 50] == 1 / 50).all() and (rec.edges[:, e + 50:] == 0).all()
    assert rec.wheels["tooth_width_sum"] == pytest.approx(1.0, abs=1e-15)
    counted = sensor_records(dataclasses.replace(p, encoder_mode="count"), H, 3)
    assert counted.params[0]["tooth_learning_revs"] == 0.0
    assert counted.edges.shape == sensor_records(
        dataclasses.replace(p, encoder_mode="count", tooth_learning_revs=0.0), H, 3).edges.shape


def test_tooth_pitch_errors_are_seeded_per_wheel_and_close_the_ring():
    """Widths ``d (1 + e_j)``: their relative spread is the parameter (48 x 4 draws: within
    25 %), they sum to 2 pi exactly, differ per wheel and per seed, repeat per seed."""
    p = SensorParams(encoder_teeth=48, tooth_pitch_error=0.01, seed=5)
    teeth = sensor_records(p, H, 4).teeth
    assert (teeth[:, 0] == 0.0).all() and (teeth[:, -1] == 2 * math.pi).all()
    e = np.diff(teeth, axis=1) / (2 * math.pi / 48) - 1.0
    assert np.abs(e.mean(axis=1)).max() < 1e-12
    assert e.std() == pytest.approx(0.01, rel=0.25)
    assert not np.allclose(e[0], e[1])
    np.testing.assert_array_equal(teeth, sensor_records(p, H, 4).teeth)
    other = sensor_records(dataclasses.replace(p, seed=6), H, 4).teeth
    assert not np.allclose(teeth, other)


def test_presets():
    assert PRESETS["ideal"] == SensorParams()
    prod = PRESETS["production"]
    assert prod.preset == "production" and prod.encoder_mode == "period"
    assert (prod.encoder_teeth, prod.encoder_window_s, prod.timer_resolution_s) == (
        48, 0.0, 1e-6)
    assert (prod.tooth_pitch_error, prod.wheel_speed_min_mps, prod.omega_noise_std_radps) == (
        0.002, 0.1, 0.0)
    assert (prod.accel_bias_mps2, prod.accel_noise_mps2, prod.gyro_noise_radps) == (
        0.1, 0.05, 0.002)
    assert (prod.tooth_learning_revs, prod.tooth_learning_gate) == (20.0, 0.001)
    assert SensorParams().tooth_learning_revs == 0.0  # off unless asked for
    # the name only records where the parameters started from
    assert dataclasses.replace(SensorParams(), preset="production").encoder_teeth == 0


_INTERPRETED = """
import json, sys
sys.path.insert(0, sys.argv[1])
import numba
from brakesim import sensors
from test_sensors import FRONT, MODES, run_sensor, synthetic_stop
assert not isinstance(sensors.measure_wheels, numba.core.dispatcher.Dispatcher)
params, h = MODES[sys.argv[2]]
rows = synthetic_stop(h, duration_s=0.4, jitter=True)
out = run_sensor(sensors.Sensors(params, FRONT, sample_time_s=h), rows, False)
print(json.dumps([[list(m) for m in ms] for ms in out]))
"""


@pytest.mark.parametrize("mode", ["everything", "production_noisy_estimated"])
def test_numba_disable_jit_runs_the_same_law_as_plain_python(mode):
    env = dict(os.environ, NUMBA_DISABLE_JIT="1")
    here = str(Path(__file__).parent)
    done = subprocess.run([sys.executable, "-c", _INTERPRETED, here, mode], env=env,
                          check=True, capture_output=True, text=True, timeout=120)
    interpreted = json.loads(done.stdout)
    params, h = MODES[mode]
    rows = synthetic_stop(h, duration_s=0.4, jitter=True)
    compiled = run_sensor(Sensors(params, FRONT, sample_time_s=h), rows, False)
    _assert_close(interpreted, compiled)
