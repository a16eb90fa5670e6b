# Quarter car (single corner), locked-wheel stop from 100 km/h on dry asphalt.
name: quarter_car_dry_100kmh_no_abs
description: Quarter car, 100 km/h on dry asphalt, no ABS (the wheel locks)
model: quarter_car
road: {surface: dry_asphalt}
v0_kmh: 100
driver:
  brake: {profile: step, level: 1.0, start_s: 0.2, ramp_s: 0.05, front_torque_nm: 1500}
control: {kind: none}
sim: {duration_s: 12}
