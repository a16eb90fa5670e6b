"""``reference`` (alias ``estimated``): the classic production-ABS reference speed.

One reference speed for all wheels from the measured wheel speeds (e.g. Bosch Automotive
Handbook, "reference speed")::

    v_ref[k] = max(0, min( max( max_i v_wheel_i, v_ref[k-1] - a_dec dt ),
                           v_ref[k-1] + a_acc dt ))

with ``v_wheel_i = meas[i]["wheel_speed_mps"]``; ``v_ref[0]`` is the fastest wheel speed
of the first sample. It follows the fastest wheel, but cannot fall faster than ``a_dec``
(``decel_max_mps2``, a bit above what the tyres can give) nor rise faster than ``a_acc``
(``accel_max_mps2``). When all wheels slip it extrapolates with slope ``-a_dec``; it knows
neither the yaw rate (on a curve the outer wheels are faster) nor the accelerometer.
Every wheel's ``vehicle_speed_mps`` is ``v_ref``. (These are, operation for operation, the
arithmetic brakesim's sensors used for ``speed_source = "estimated"``.)

Reported: ``vehicle_speed_mps = v_ref``; ``accel_mps2 = (v_ref[k] - v_ref[k-1]) / dt``
(0 on the first sample or when ``dt <= 0``); bias and pitch 0; no wheel anchored (-1).
Trust is 1 for the wheel ``v_ref`` equals (the first of the fastest, when the slope limits
did not act), 0 for the others (all 0 while a limit acts); ``trusted_wheels`` counts the
ones. Torque caps are 1. ``speed_at_cog_mps`` is each wheel speed brought to the reference
point with the yaw rate and steering, lateral speed 0 (:mod:`brakesim.estimation.geometry`),
for the log: the law above does not use it.
"""

from __future__ import annotations

import math

import numpy as np

from brakesim.core.jit import drop_if_changed, jit
from brakesim.estimation.geometry import speed_at_reference

drop_if_changed(__file__, ("geometry.py",))

f8 = np.float64

#: ``reference``'s constants
PARAMS = np.dtype([
    ("decel_max_mps2", f8),  # a_dec: fastest fall of the estimate, > 0
    ("accel_max_mps2", f8),  # a_acc: fastest rise of the estimate, > 0
])

#: ``reference``'s state of a run
STATE = np.dtype([
    ("v_ref_mps", f8),  # the reference speed of the previous sample
])


@jit
def estimate(p, s, wheels, first, dt_s, meas, imu, inputs, est, est_wheels):
    """One sample of ``reference`` (the module docstring): ``p``, ``s`` :data:`PARAMS` /
    :data:`STATE` records, ``imu`` and ``est`` records (``array[0]``), the others per-wheel
    arrays."""
    nw = meas.shape[0]
    dt = dt_s
    top = meas[0]["wheel_speed_mps"]
    at = 0
    for i in range(1, nw):
        if meas[i]["wheel_speed_mps"] > top:
            top = meas[i]["wheel_speed_mps"]
            at = i
    v_prev = s["v_ref_mps"]
    if first:
        v_ref = top
    else:
        v_ref = s["v_ref_mps"]
        lo = v_ref - p["decel_max_mps2"] * dt
        hi = v_ref + p["accel_max_mps2"] * dt
        v_ref = lo if top < lo else (hi if top > hi else top)
    if v_ref < 0.0:
        v_ref = 0.0
    s["v_ref_mps"] = v_ref
    followed = v_ref == top
    r_z = imu["yaw_rate_radps"]
    for i in range(nw):
        meas[i]["vehicle_speed_mps"] = v_ref
        d = inputs[i]["steer_rad"]
        ew = est_wheels[i]
        ew["trust"] = 1.0 if (followed and i == at) else 0.0
        ew["torque_cap"] = 1.0
        ew["speed_at_cog_mps"] = speed_at_reference(
            meas[i]["wheel_speed_mps"], r_z, math.cos(d), math.sin(d), wheels[i]["x_m"],
            wheels[i]["y_m"], 0.0)
    est["vehicle_speed_mps"] = v_ref
    est["accel_mps2"] = 0.0 if (first or dt <= 0.0) else (v_ref - v_prev) / dt
    est["accel_bias_mps2"] = 0.0
    est["pitch_rad"] = 0.0
    est["anchor_wheel"] = -1
    est["trusted_wheels"] = 1 if followed else 0
