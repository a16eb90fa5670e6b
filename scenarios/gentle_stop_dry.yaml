# Full car, gentle stop from 50 km/h on dry asphalt (about 0.3 g): no wheel comes near locking.
name: gentle_stop_dry
description: Full car, gentle 0.3 g stop from 50 km/h on dry asphalt, no ABS needed
model: full_car
road: {surface: dry_asphalt}
v0_kmh: 50
driver:
  brake: {profile: ramp, level: 1.0, start_s: 0.2, ramp_s: 0.5, front_torque_nm: 400, rear_torque_nm: 170}
control: {kind: none}
sim: {duration_s: 15}
