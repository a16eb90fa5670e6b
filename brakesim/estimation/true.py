"""``true``: the simulator's own speeds, for controllers studied without estimation error.

Every wheel's vehicle speed is the true speed of its centre along its heading,
``meas[i]["vehicle_speed_mps"] = truth[i]["v_long_mps"]`` (copied, the same number). The
reported vehicle speed is the mean of those wheel-centre speeds, ``sum_i v_long_i / n``:
on a straight road it is the chassis speed, on a curve the speed of the mean wheel centre
along the headings (not exactly the reference point's). Its acceleration is the backward
difference of that mean, ``(v_k - v_{k-1}) / dt`` (0 on the first sample or when
``dt <= 0``). Every wheel has trust 1 and torque cap 1; bias and pitch are 0, no wheel is
anchored (-1).
"""

from __future__ import annotations

import math

import numpy as np

from brakesim.core.jit import drop_if_changed, jit
from brakesim.estimation.geometry import speed_at_reference

drop_if_changed(__file__, ("geometry.py",))

f8 = np.float64

#: ``true``'s state of a run
STATE = np.dtype([
    ("v_prev_mps", f8),  # the mean wheel-centre speed of the previous sample
])


@jit
def estimate(s, wheels, first, dt_s, truth, meas, imu, inputs, est, est_wheels):
    """One sample of ``true`` (the module docstring): ``s`` a :data:`STATE` record,
    ``imu`` and ``est`` records (``array[0]``), the others per-wheel arrays."""
    nw = meas.shape[0]
    total = 0.0
    r_z = imu["yaw_rate_radps"]
    for i in range(nw):
        v = truth[i]["v_long_mps"]
        meas[i]["vehicle_speed_mps"] = v
        total += v
        d = inputs[i]["steer_rad"]
        ew = est_wheels[i]
        ew["trust"] = 1.0
        ew["torque_cap"] = 1.0
        ew["speed_at_cog_mps"] = speed_at_reference(
            meas[i]["wheel_speed_mps"], r_z, math.cos(d), math.sin(d), wheels[i]["x_m"],
            wheels[i]["y_m"], 0.0)
    v_mean = total / nw
    accel = 0.0 if (first or dt_s <= 0.0) else (v_mean - s["v_prev_mps"]) / dt_s
    s["v_prev_mps"] = v_mean
    est["vehicle_speed_mps"] = v_mean
    est["accel_mps2"] = accel
    est["accel_bias_mps2"] = 0.0
    est["pitch_rad"] = 0.0
    est["anchor_wheel"] = -1
    est["trusted_wheels"] = nw
