"""The inertial sensor: MuJoCo's accelerometer and gyro on the models' ``imu`` site, and
brakesim.sensors.imu_measure (bias, noise, missing sensors).

References and tolerances:

- MuJoCo's own trajectory: the full car stepped by MuJoCo directly (RK4, dt = 0.25 ms,
  forces at the wheels and pitch/roll torques on the chassis, no brakesim code), the
  site's acceleration from the second difference of its world positions and the pitch
  from the chassis quaternion. The accelerometer's x axis equals
  ``a_x(body) + g sin(pitch_up)`` within 0.01 m/s^2 (the second difference under forces
  held over each step is off by O(dt x jerk): 0.005 m/s^2 measured) while ``g sin(pitch)``
  reaches 0.5 m/s^2 and the opposite sign would be off by > 1 m/s^2; the whole vector
  ``R^T (a + g e_z)`` to the same tolerance; the gyro equals the body rate from the
  quaternion's central difference within 1e-5 rad/s (1e-6 measured) and its y axis is
  minus the nose-up pitch rate within 0.01 rad/s (roll couples the two at 2 % here).
- The one-step-old reading: after ``mj_step1`` the accelerometer holds exactly (bit for
  bit) what the previous ``mj_step2`` wrote, not what a fresh forward pass gives.
- The physics does not change: the full car with and without the site and the two sensors,
  the same forces: qpos and qvel bit for bit after 400 steps.
- imu_measure against the plain-Python oracle (``tests/oracle/sensors.py``): bit for bit
  (the same sums in the same order); the bias is the mean offset of ax within 4 standard
  errors, and the noise's sample std over 20000 draws matches the parameter within 3 %
  (the standard error of a sample std is 0.5 % there).
"""

from __future__ import annotations

import math
import random
import re
from pathlib import Path

import mujoco
import numpy as np
import pytest
from oracle.sensors import imu_reading

from brakesim.core.records import IMU_MEASUREMENT
from brakesim.sensors import (
    IMU_NOISE_COLUMNS,
    NoiseDraws,
    SensorParams,
    imu_measure,
    sensor_records,
)
from brakesim.vehicle import MODEL_NAMES, Vehicle

MODELS = Path(__file__).resolve().parent.parent / "models"
G = 9.81


def _adr(m, name: str) -> int:
    return int(m.sensor_adr[mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SENSOR, name)])


def _brake_and_rock(m, d, wheels, mass_kg: float) -> None:
    """Forces for the next step: each wheel held up by a quarter of the weight and braked
    at 0.8 g (ramped in over 0.2 s); the chassis's pitch driven nose up to 3-4.5 deg and its
    roll to +-1.7 deg by spring-damper torques, a small yaw torque."""
    t = d.time
    ramp = min(1.0, t / 0.2)
    chassis = d.xfrc_applied[1]
    d.xfrc_applied[:] = 0.0
    for b in wheels:
        d.xfrc_applied[b, 0] = -0.8 * mass_kg * G / 4 * ramp
        d.xfrc_applied[b, 2] = mass_kg * G / 4
    qw, qx, qy, qz = d.qpos[3:7]
    roll = math.atan2(2 * (qw * qx + qy * qz), 1 - 2 * (qx * qx + qy * qy))
    pitch_about_y = math.asin(2 * (qw * qy - qz * qx))
    wx, wy, _ = d.qvel[3:6]  # body frame
    roll_target = 0.03 * math.sin(2 * math.pi * 2.1 * t)
    pitch_target = -0.06 * ramp * (1 + 0.3 * math.sin(2 * math.pi * 1.5 * t))  # nose up
    chassis[3] = -4e4 * (roll - roll_target) - 4e3 * wx
    chassis[4] = -2e5 * (pitch_about_y - pitch_target) - 2e4 * wy
    chassis[5] = 800 * math.sin(2 * math.pi * 0.7 * t)


def _full_car(path: Path = MODELS / "full_car.xml"):
    m = mujoco.MjModel.from_xml_path(str(path))
    d = mujoco.MjData(m)
    assert mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, "chassis") == 1
    wheels = [mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, f"wheel_{w}")
              for w in ("FL", "FR", "RL", "RR")]
    return m, d, wheels, float(m.body_subtreemass[1])


def _qmul(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    w1, x1, y1, z1 = a.T
    w2, x2, y2, z2 = b.T
    return np.stack([w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2,
                     w1 * x2 + x1 * w2 + y1 * z2 - z1 * y2,
                     w1 * y2 - x1 * z2 + y1 * w2 + z1 * x2,
                     w1 * z2 + x1 * y2 - y1 * x2 + z1 * w2], axis=1)


def test_accelerometer_reads_the_acceleration_plus_g_sin_pitch():
    m, d, wheels, mass = _full_car()
    m.opt.integrator = mujoco.mjtIntegrator.mjINT_RK4  # explicit: qacc is the acceleration
    m.opt.timestep = dt = 0.00025
    site = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, "imu")
    acc, gyro, quat = _adr(m, "imu_acc"), _adr(m, "imu_gyro"), _adr(m, "chassis_quat")
    d.qvel[0] = 20.0
    pos, reading, rate, q, rot = [], [], [], [], []
    for _ in range(4000):
        _brake_and_rock(m, d, wheels, mass)
        mujoco.mj_step(m, d)  # sensors and site_xpos: the state at the step's start
        pos.append(d.site_xpos[site].copy())
        reading.append(d.sensordata[acc:acc + 3].copy())
        rate.append(d.sensordata[gyro:gyro + 3].copy())
        q.append(d.sensordata[quat:quat + 4].copy())
        rot.append(d.site_xmat[site].reshape(3, 3).copy())
    pos, reading, rate, q, rot = map(np.array, (pos, reading, rate, q, rot))
    mid = slice(1, -1)
    a_world = (pos[2:] - 2 * pos[1:-1] + pos[:-2]) / dt**2
    w, x, y, z = q[mid].T
    pitch_up = np.arcsin(2 * (x * z - w * y))  # the chassis x axis' z component
    a_x = np.einsum("ij,ij->i", a_world, rot[mid][:, :, 0])
    ax = reading[mid][:, 0]
    assert np.abs(ax - (a_x + G * np.sin(pitch_up))).max() < 0.01
    assert np.abs(G * np.sin(pitch_up)).max() > 0.5 and a_x.min() < -7.0
    assert np.abs(ax - (a_x - G * np.sin(pitch_up))).max() > 1.0  # the sign matters
    specific = np.einsum("nji,nj->ni", rot[mid], a_world + [0.0, 0.0, G])
    assert np.abs(reading[mid] - specific).max() < 0.01
    # the gyro: the body rate, from the quaternion's central difference
    body_rate = 2 * _qmul(q[mid] * [1, -1, -1, -1], (q[2:] - q[:-2]) / (2 * dt))[:, 1:]
    assert np.abs(rate[mid] - body_rate).max() < 1e-5
    assert np.abs(rate[mid]).max(axis=0).min() > 0.1  # every axis turns
    # y left: a nose-up pitch rate reads negative
    nose_up_rate = np.gradient(pitch_up, dt)
    assert np.abs(rate[mid][:, 1] + nose_up_rate).max() < 0.01
    assert nose_up_rate.max() > 0.2


def test_the_accelerometer_seen_after_mj_step1_is_one_step_old():
    m, d, wheels, mass = _full_car()
    acc = _adr(m, "imu_acc")
    d.qvel[0] = 20.0
    fresh = mujoco.MjData(m)
    last = None
    differs = 0
    for _ in range(300):
        _brake_and_rock(m, d, wheels, mass)
        mujoco.mj_step1(m, d)
        seen = d.sensordata[acc:acc + 3].copy()
        if last is not None:
            assert np.array_equal(seen, last)  # what the previous mj_step2 computed
            mujoco.mj_copyData(fresh, m, d)
            mujoco.mj_forward(m, fresh)  # this step's state and forces
            differs += not np.allclose(fresh.sensordata[acc:acc + 3], seen, atol=1e-6)
        mujoco.mj_step2(m, d)
        last = d.sensordata[acc:acc + 3].copy()
    assert differs > 250


def _without_imu(text: str) -> str:
    text = re.sub(r"\s*<site name=\"imu\"[^\n]*", "", text)
    return re.sub(r"\s*<(accelerometer|gyro) name=\"imu_\w+\"[^\n]*", "", text)


def test_the_imu_does_not_change_the_physics(tmp_path):
    plain = tmp_path / "full_car_no_imu.xml"
    plain.write_text(_without_imu((MODELS / "full_car.xml").read_text()))
    runs = []
    for path in (MODELS / "full_car.xml", plain):
        m, d, wheels, mass = _full_car(path)
        d.qvel[0] = 20.0
        for _ in range(400):
            _brake_and_rock(m, d, wheels, mass)
            mujoco.mj_step(m, d)
        runs.append((d.qpos.copy(), d.qvel.copy(), m.nsensor))
    (q1, v1, n1), (q2, v2, n2) = runs
    assert n1 == n2 + 2
    assert np.array_equal(q1, q2) and np.array_equal(v1, v2)


# --- the model contract ----------------------------------------------------------------

@pytest.mark.parametrize("name", MODEL_NAMES)
def test_every_shipped_model_has_the_imu_at_the_chassis_centre_of_mass(name):
    v = Vehicle(name)
    m = v.model
    assert v.imu_acc_adr >= 0 and v.imu_gyro_adr >= 0
    # last in sensordata, after every sensor brakesim already read
    assert v.imu_gyro_adr == v.imu_acc_adr + 3 == m.nsensordata - 3
    d = mujoco.MjData(m)
    mujoco.mj_forward(m, d)
    site = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, "imu")
    np.testing.assert_allclose(d.site_xpos[site], d.xipos[v.chassis_body], atol=1e-12)
    np.testing.assert_array_equal(d.site_xmat[site], d.xmat[v.chassis_body])


def test_wheel_positions_from_the_imu_site():
    """The full car's wheel centres from the file: corners at (1.1562, +-0.69342) and
    (-1.4227, +-0.68199) from the chassis origin, where the site is."""
    v = Vehicle("full_car")
    got = {w.name: (w.x_m, w.y_m) for w in v.wheels}
    want = {"FL": (1.1562, 0.69342), "FR": (1.1562, -0.69342),
            "RL": (-1.4227, 0.68199), "RR": (-1.4227, -0.68199)}
    for name, (x, y) in want.items():
        assert got[name] == pytest.approx((x, y), abs=1e-9)


def test_a_moved_site_moves_the_wheel_positions(tmp_path):
    text = (MODELS / "full_car.xml").read_text().replace(
        '<site name="imu" pos="0 0 0"/>', '<site name="imu" pos="0.5 0.1 -0.2"/>')
    path = tmp_path / "moved.xml"
    path.write_text(text)
    fl = Vehicle(path).wheels[0]
    assert (fl.x_m, fl.y_m) == pytest.approx((1.1562 - 0.5, 0.69342 - 0.1), abs=1e-9)


def test_a_model_without_the_imu(tmp_path):
    path = tmp_path / "quarter_no_imu.xml"
    path.write_text(_without_imu((MODELS / "quarter_car.xml").read_text()))
    v = Vehicle(path)
    assert v.imu_acc_adr == -1 and v.imu_gyro_adr == -1
    assert (v.wheels[0].x_m, v.wheels[0].y_m) == (0.0, 0.0)


def test_an_imu_sensor_of_another_kind_is_refused(tmp_path):
    path = tmp_path / "velocimeter.xml"
    path.write_text((MODELS / "full_car.xml").read_text().replace(
        '<accelerometer name="imu_acc" site="imu"/>', '<velocimeter name="imu_acc" site="imu"/>'))
    with pytest.raises(ValueError, match="sensor 'imu_acc' must be an <accelerometer>"):
        Vehicle(path)


def test_a_rotated_imu_site_is_refused(tmp_path):
    path = tmp_path / "rotated.xml"
    path.write_text((MODELS / "full_car.xml").read_text().replace(
        '<site name="imu" pos="0 0 0"/>', '<site name="imu" pos="0 0 0" euler="0 0.1 0"/>'))
    with pytest.raises(ValueError, match="site 'imu' must have the chassis frame's axes"):
        Vehicle(path)


# --- imu_measure ------------------------------------------------------------------------

N_WHEELS = 4


def _imu_series(params: SensorParams, sensordata: np.ndarray, acc_adr: int, gyro_adr: int,
                rows: int):
    """imu_measure over ``rows`` samples of a NoiseDraws table; (kernel, oracle) arrays."""
    draws = NoiseDraws(params, N_WHEELS)
    table = np.zeros((rows, max(draws.columns, N_WHEELS + IMU_NOISE_COLUMNS)))
    draws.fill(table)
    p = sensor_records(params, 0.001, N_WHEELS).params[0]
    imu = np.zeros(1, IMU_MEASUREMENT)
    got, want = [], []
    for row in table:
        imu_measure(p, sensordata, acc_adr, gyro_adr, row, N_WHEELS, imu)
        got.append(list(imu[0].tolist()))
        want.append(imu_reading(params, sensordata, acc_adr, gyro_adr, row, N_WHEELS))
    return np.array(got), np.array(want)


SENSORDATA = np.array([0.5, -1.0, 2.0, -3.2, 0.4, 9.7, 0.11, -0.05, 0.02, 7.0])


def test_imu_measure_adds_the_bias_and_the_noise():
    params = SensorParams(accel_bias_mps2=0.1, accel_noise_mps2=0.05, gyro_noise_radps=0.002,
                          omega_noise_std_radps=0.3, seed=17)
    got, want = _imu_series(params, SENSORDATA, 3, 6, 20000)
    np.testing.assert_array_equal(got, want)
    truth = SENSORDATA[[3, 4, 5, 6, 7, 8]]
    err = got - truth
    n = len(err)
    stds = [0.05] * 3 + [0.002] * 3
    bias = [0.1, 0.0, 0.0, 0.0, 0.0, 0.0]
    for k in range(6):
        assert abs(err[:, k].mean() - bias[k]) < 4 * stds[k] / math.sqrt(n), k
        assert err[:, k].std() == pytest.approx(stds[k], rel=0.03), k
    # the axes draw independently
    assert abs(np.corrcoef(err[:, 0], err[:, 1])[0, 1]) < 0.05


def test_imu_measure_without_noise_or_sensors():
    params = SensorParams(accel_bias_mps2=-0.2)
    got, want = _imu_series(params, SENSORDATA, 3, 6, 3)
    np.testing.assert_array_equal(got, want)
    assert got[0].tolist() == [-3.2 - 0.2, 0.4, 9.7, 0.11, -0.05, 0.02]
    got, _ = _imu_series(SensorParams(accel_noise_mps2=1.0, gyro_noise_radps=1.0), SENSORDATA,
                         -1, -1, 2)
    assert not got.any()  # no sensor: zeros, noise or not
    got, want = _imu_series(SensorParams(gyro_noise_radps=0.01), SENSORDATA, -1, 0, 5)
    np.testing.assert_array_equal(got, want)
    assert not got[:, :3].any() and got[:, 3:].any()


def test_noise_draws_put_the_imu_after_each_samples_wheels():
    """Each row is the wheels' draws, the sequence of ``random.Random(seed).gauss(0, std)``
    (exactly, as before the IMU existed), then ax, ay, az, roll, pitch, yaw rate. The IMU's
    columns are zero-mean Gaussians of their std: over 20,000 samples the sample std is
    within 3 % of it (the std of a sample std is std / sqrt(2 n) = 0.5 %) and the mean
    within 5 standard errors of 0; the columns are uncorrelated (|r| < 0.05)."""
    p = SensorParams(omega_noise_std_radps=0.7, accel_noise_mps2=0.05, gyro_noise_radps=0.002,
                     seed=11)
    draws = NoiseDraws(p, 3)
    assert draws.columns == 3 + 6
    n = 20_000
    table = np.full((n, 12), 5.0)  # wider than the draws: the rest is left alone
    draws.fill(table)
    g = random.Random(11).gauss
    assert table[:, :3].ravel().tolist() == [g(0.0, 0.7) for _ in range(3 * n)]
    assert (table[:, 9:] == 5.0).all()
    imu = table[:, 3:9]
    for k, std in enumerate((0.05,) * 3 + (0.002,) * 3):
        assert abs(imu[:, k].std() / std - 1.0) < 0.03
        assert abs(imu[:, k].mean()) < 5 * std / math.sqrt(n)
    r = np.corrcoef(imu.T)
    assert np.abs(r - np.eye(6)).max() < 0.05
    quiet = NoiseDraws(SensorParams(omega_noise_std_radps=0.7, seed=11), 3)
    assert quiet.columns == 3
    table = np.zeros((4, 3))
    quiet.fill(table)
    g = random.Random(11).gauss
    assert table.ravel().tolist() == [g(0.0, 0.7) for _ in range(12)]
