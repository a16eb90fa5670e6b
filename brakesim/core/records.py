"""The records that pass between components in a step, one row per wheel.

Each component keeps its own parameter and state records in its own module (e.g.
``brakesim.sensors.SENSOR_PARAMS``); these are the interfaces between them:

- :data:`CONTACT_OUT`: what the tyre-road contact computed this step (the truth a sensor
  measures and the log records);
- :data:`MEASUREMENT`: what the sensors report to a controller at a sample;
- :data:`CONTROL_INPUT`: what else a controller is told at a sample;
- :data:`TELEMETRY`: what a controller reports back for the log;
- :data:`IMU_MEASUREMENT`: what the inertial sensor reports at a sample (brakesim.sensors);
- :data:`ESTIMATE`, :data:`ESTIMATE_WHEEL`: what the vehicle-speed estimator
  (brakesim.estimation) reports at a sample, for the vehicle and per wheel.

Sign conventions: ``slip`` is the braking-control literature's lambda, positive when
braking, 1 when locked; angles are positive left (ISO-W z up); torques are magnitudes
``>= 0`` opposing the spin.
"""

from __future__ import annotations

import numpy as np

f8, i8 = np.float64, np.int64

#: one wheel's contact this step (brakesim.contact); every field is logged
CONTACT_OUT = np.dtype([
    ("omega_radps", f8),  # wheel spin rate, positive rolling forward
    ("v_long_mps", f8),  # speed of the wheel centre along the wheel heading
    ("slip", f8),  # kinematic slip (v - omega r) / max(|v|, floor), positive braking
    ("alpha_rad", f8),  # transient slip angle, brakesim sign: positive gives fy > 0
    ("fx_n", f8),  # longitudinal tyre force, positive forward
    ("fy_n", f8),  # lateral tyre force, positive left
    ("fz_n", f8),  # vertical load >= 0
    ("surface", f8),  # index of the road surface under the patch (brakesim.road)
    ("px_m", f8), ("py_m", f8), ("pz_m", f8),  # wheel centre, world frame
    ("v_slip_mps", f8),  # longitudinal slip velocity v - omega r
    ("v_lat_mps", f8),  # lateral velocity of the wheel centre in the wheel frame
])

#: one wheel's measured signals at a controller sample (brakesim.sensors)
MEASUREMENT = np.dtype([
    ("omega_radps", f8),  # measured spin rate (after quantisation and noise)
    ("wheel_speed_mps", f8),  # omega * rolling radius
    ("vehicle_speed_mps", f8),  # true or estimated vehicle speed at this wheel
    ("slip", f8),  # (v - omega r) / max(v, v_min), positive braking
    ("wheel_accel_mps2", f8),  # d(omega r)/dt of the measured signal, braking < 0
])

#: what a controller is told besides the measurement, at a sample
CONTROL_INPUT = np.dtype([
    ("t_s", f8),  # time of the sample
    ("driver_torque_nm", f8),  # T_bDr, what the driver asks on this wheel (>= 0)
    ("applied_torque_nm", f8),  # the EMB's torque now (its estimate, for anti-windup)
    ("steer_rad", f8),  # road-wheel steering angle of this wheel, positive left
    ("front_omega_radps", f8),  # measured spin of the same-side front wheel (own if front)
    ("front_slip", f8),  # measured slip of that front wheel
    ("demand_nm", f8),  # the wheel's demand held since the previous sample (>= 0)
])

#: what a controller reports at a sample (logged as brakesim.result.ControlSeries)
TELEMETRY = np.dtype([
    ("mode", i8),  # index into the controller kind's MODES (FSM state or phase)
    ("active", i8),  # 1 while the controller, not the driver, sets the torque
    ("setpoint", f8),  # set-point of the regulated variable
    ("measured", f8),  # the regulated variable as measured
    ("driver_torque_nm", f8),  # T_bDr seen
    ("controller_torque_nm", f8),  # what the regulator computes (also while inactive)
])

#: the inertial sensor at a sample, chassis frame (x forward, y left, z up; brakesim.sensors)
IMU_MEASUREMENT = np.dtype([
    ("ax_mps2", f8), ("ay_mps2", f8), ("az_mps2", f8),  # specific force (accel - gravity)
    ("roll_rate_radps", f8),  # about +x
    ("pitch_rate_radps", f8),  # about +y (y left: positive is nose DOWN)
    ("yaw_rate_radps", f8),  # about +z, positive turning left
])

#: the vehicle-speed estimate at a sample (brakesim.estimation)
ESTIMATE = np.dtype([
    ("vehicle_speed_mps", f8),  # longitudinal speed of the chassis reference point
    ("accel_mps2", f8),  # estimated longitudinal acceleration (braking < 0)
    ("accel_bias_mps2", f8),  # estimated accelerometer bias (0 when not estimated)
    ("pitch_rad", f8),  # estimated pitch change since the start, positive nose up
    ("anchor_wheel", i8),  # wheel being under-braked to re-anchor the estimate, -1 none
    ("trusted_wheels", i8),  # wheels whose speed the estimate used at this sample
])

#: one wheel's part in the estimate at a sample
ESTIMATE_WHEEL = np.dtype([
    ("trust", f8),  # 0..1: the weight of this wheel's speed in the estimate
    ("speed_at_cog_mps", f8),  # this wheel's measured speed brought to the reference point
    ("torque_cap", f8),  # 0..1: factor on this wheel's demand (1 = none; < 1 re-anchoring)
])
