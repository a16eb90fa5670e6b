"""The driver's kernels (brakesim.driver) against the plain-Python oracle (tests/oracle/driver.py).

Reference: the oracle, the closures and class brakesim used before its kernels. Tolerance:
exact equality (``==``) everywhere: both sides evaluate the same expressions in the same
order on IEEE doubles (``math.sin`` and ``math.atan2`` of the same C library), so any
difference is a change of the law. Times are the stepping loop's own (a sum of 1 ms steps
from -0.5 s) and random ones; 4000 or more per profile.
"""

from __future__ import annotations

import math
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from oracle import driver as oracle

from brakesim import driver as drv
from brakesim.scenario import BrakeProfile, SteerProfile

ROOT = Path(__file__).resolve().parent.parent

PEDALS = [
    BrakeProfile(),
    BrakeProfile(profile="ramp", ramp_s=0.7, start_s=0.3, level=0.8, release_s=1.6),
    BrakeProfile(profile="step", ramp_s=0.0, release_s=0.9),
    BrakeProfile(profile="step", level=0.35, start_s=1.0, ramp_s=0.2, release_s=0.5),
    BrakeProfile(profile="pulses", start_s=0.2, period_s=0.9, on_s=0.4, count=3,
                 ramp_s=0.05, level=0.6),
    BrakeProfile(profile="pulses", start_s=0.0, period_s=0.5, on_s=0.5, count=2, ramp_s=0.3),
    BrakeProfile(profile="none"),
]
STEERS = [
    SteerProfile(),
    SteerProfile(profile="constant", angle_deg=3.0),
    SteerProfile(profile="ramp", angle_deg=-4.0, start_s=0.5, ramp_s=1.5),
    SteerProfile(profile="ramp", angle_deg=2.0, start_s=0.2, ramp_s=0.0),
    SteerProfile(profile="sine", angle_deg=5.0, start_s=0.3, frequency_hz=0.7),
    SteerProfile(profile="sine", angle_deg=0.0, frequency_hz=2.0),
    SteerProfile(profile="yaw_hold", angle_deg=1.5),
]


def loop_times(n: int = 4000, dt: float = 0.001, t0: float = -0.5) -> list[float]:
    """The times the stepping loop reaches: ``t - t_start`` with ``t += dt`` each step."""
    out, t = [], 0.0
    for _ in range(n):
        out.append(t + t0)
        t += dt
    return out


def random_times(n: int = 4000, seed: int = 0) -> list[float]:
    return [float(x) for x in np.random.default_rng(seed).uniform(-1.0, 6.0, n)]


@pytest.mark.parametrize("profile", PEDALS, ids=lambda p: f"{p.profile}-{p.ramp_s}-{p.level}")
def test_pedal_kernel_is_the_oracle(profile):
    pedal, ref = drv.Pedal.from_profile(profile), oracle.pedal_profile(profile)
    for t in loop_times() + random_times():
        assert pedal(t) == ref(t), t


def test_driver_brake_is_pedal_times_full_torque_and_reuses_its_list():
    profile = BrakeProfile(profile="ramp", ramp_s=0.5, start_s=0.1, release_s=2.0)
    full = (2500.0, 2500.0, 1200.0, 1200.0)
    brake = drv.DriverBrake(drv.Pedal.from_profile(profile), full)
    ref = oracle.pedal_profile(profile)
    assert brake.full_torque_nm == full and isinstance(brake.pedal, drv.Pedal)
    last = None
    for t in loop_times(3000):
        got = brake(t)
        assert got == [ref(t) * q for q in full], t
        if last is not None and ref(t) == ref(t - 0.001):
            assert got is last  # the pedal did not move: the same list
        last = got


def test_pedal_record_holds_the_profile():
    p = drv.Pedal.from_profile(BrakeProfile(profile="pulses", ramp_s=0.0, count=4))
    row = p.record()
    assert row.dtype == drv.PEDAL and row.shape == (1,)
    rec = row[0]
    assert rec["profile"] == drv.PEDAL_PULSES and rec["count"] == 4
    assert rec["ramp_s"] == 1e-9 and math.isnan(rec["release_s"])
    rec["level"] = 0.0  # a copy: the pedal keeps its level
    assert p(0.5) == 1.0


@pytest.mark.parametrize("profile", STEERS, ids=lambda p: f"{p.profile}-{p.angle_deg}")
def test_steering_kernel_is_the_oracle(profile):
    steer, ref = drv.Steering.from_profile(profile), oracle.steer_profile(profile)
    for t in loop_times() + random_times(seed=1):
        assert steer(t) == ref(t), t


def test_straight():
    assert drv.STRAIGHT.profile == "straight" and drv.STRAIGHT(3.0) == 0.0
    zero_sine = drv.Steering.from_profile(SteerProfile(profile="sine", angle_deg=0.0))
    assert zero_sine.profile == "straight"
    assert drv.Steering("constant", angle_rad=0.1).profile == "constant"
    assert drv.STRAIGHT.record()[0]["profile"] == drv.STEER_STRAIGHT
    y = drv.YawHoldDriver(k_yaw=1.0, k_rate=0.5, max_angle_rad=0.2).record()
    assert y.dtype == drv.YAW_HOLD and y.shape == (1,)
    assert (y[0]["k_yaw"], y[0]["k_rate_s"], y[0]["max_angle_rad"]) == (1.0, 0.5, 0.2)


def random_quaternions(n: int, seed: int) -> np.ndarray:
    """Chassis attitudes: yaw sweeping through +-pi several times, small roll and pitch."""
    rng = np.random.default_rng(seed)
    yaw = np.cumsum(rng.normal(0.0, 0.05, n)) + np.linspace(0.0, 6 * math.pi, n)
    roll, pitch = rng.normal(0.0, 0.02, n), rng.normal(0.0, 0.02, n)
    cy, sy = np.cos(yaw / 2), np.sin(yaw / 2)
    cp, sp = np.cos(pitch / 2), np.sin(pitch / 2)
    cr, sr = np.cos(roll / 2), np.sin(roll / 2)
    return np.stack([cr * cp * cy + sr * sp * sy, sr * cp * cy - cr * sp * sy,
                     cr * sp * cy + sr * cp * sy, cr * cp * sy - sr * sp * cy], axis=1)


def test_heading_is_the_oracle():
    for q in random_quaternions(4000, 2).tolist():
        assert drv.heading_rad(*q) == oracle.heading(*q)


@pytest.mark.parametrize("steer", [STEERS[0], STEERS[4], STEERS[6]], ids=lambda p: p.profile)
def test_yaw_hold_driver_is_the_oracle(steer):
    """The driver as the per-step loop calls it: heading and wrapped rate from the loop,
    the law from the driver; the clip at +-max_angle is reached (large gains)."""
    base = drv.Steering.from_profile(steer)
    ours = drv.YawHoldDriver(base, k_yaw=2.0, k_rate=0.3, max_angle_rad=math.radians(17))
    ref = oracle.YawHoldDriver(oracle.steer_profile(steer), k_yaw=2.0, k_rate=0.3,
                               max_angle_rad=math.radians(17))
    assert ours.feedback and (ours.record()[0]["k_yaw"], ours.record()[0]["k_rate_s"]) == (2.0, 0.3)
    assert ours.base is base
    clipped = 0
    for run in range(2):  # a second run after reset() takes a new reference heading
        ours.reset()
        ref.reset()
        rate = oracle.YawRate()
        for t, q in zip(loop_times(3000), random_quaternions(3000, 3 + run).tolist(),
                        strict=True):
            yaw = oracle.heading(*q)
            r = rate(yaw, 0.001)
            got = ours(t, yaw, r)
            assert got == ref(t, yaw, r), t
            clipped += abs(got) == math.radians(17)
    assert clipped > 0


def test_yaw_hold_step_on_records_is_the_per_step_driver():
    """:func:`yaw_hold_step` (rate then law, the compiled loop's order) on records in an
    array equals the oracle's rate and driver; the state lands in the array."""
    params = np.zeros(1, drv.YAW_HOLD)
    params[0]["k_yaw"], params[0]["k_rate_s"], params[0]["max_angle_rad"] = 1.5, 0.2, 0.25
    state = np.zeros(1, drv.YAW_HOLD_STATE)
    ref = oracle.YawHoldDriver(lambda t: 0.01, k_yaw=1.5, k_rate=0.2, max_angle_rad=0.25)
    rate = oracle.YawRate()
    for q in random_quaternions(4000, 5).tolist():
        yaw = drv.heading_rad(*q)
        got = drv.yaw_hold_step(params[0], state[0], 0.01, yaw, 0.001)
        assert got == ref(0.0, yaw, rate(yaw, 0.001))
        assert state[0]["has_prev"] and state[0]["yaw_prev_rad"] == yaw
    assert state[0]["has_ref"] and state[0]["ref_rad"] == ref._ref


def test_kernels_run_as_plain_python_without_numba(tmp_path):
    """``NUMBA_DISABLE_JIT=1``: the same functions on numpy records give the oracle's
    numbers (exactly)."""
    script = tmp_path / "plain.py"
    script.write_text(f"""
import sys
sys.path.insert(0, {str(ROOT / "tests")!r})
from brakesim import driver as drv
from brakesim.scenario import BrakeProfile, SteerProfile
from oracle import driver as oracle
assert not hasattr(drv.pedal_level, "py_func"), "numba is on"
b = BrakeProfile(profile="pulses", start_s=0.2, period_s=0.9, on_s=0.4, count=3, level=0.6)
s = SteerProfile(profile="sine", angle_deg=5.0, start_s=0.3)
p, st = drv.Pedal.from_profile(b), drv.Steering.from_profile(s)
po, so = oracle.pedal_profile(b), oracle.steer_profile(s)
y, yo = drv.YawHoldDriver(st, k_yaw=3.0), oracle.YawHoldDriver(so, k_yaw=3.0)
for i in range(500):
    t = -0.5 + 0.007 * i
    assert p(t) == po(t) and st(t) == so(t), t
    assert y(t, 0.01 * i % 6.0 - 3.0, 0.1) == yo(t, 0.01 * i % 6.0 - 3.0, 0.1), t
print("ok")
""")
    env = {**os.environ, "NUMBA_DISABLE_JIT": "1"}
    proc = subprocess.run([sys.executable, str(script)], capture_output=True, text=True,
                          env=env, timeout=120)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.strip() == "ok"
