"""Sensor model: ideal = truth, encoder bound, seeded noise, reference-speed estimator.

References: the truth fed in, the one-tooth-per-window bound of an edge counter, the
parameter std for the noise, and the closed-form slopes of the rate-limited estimator.
"""

from __future__ import annotations

import math
import statistics

import pytest

from brakesim.sensors import SensorParams, Sensors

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
    s = Sensors(SensorParams(encoder_teeth=teeth, encoder_window_s=window_s), FRONT)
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
    s = Sensors(SensorParams(encoder_teeth=48), FRONT)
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
