# Full car on a split-mu road (left wheels on dry asphalt, right wheels on ice), no ABS.
# The locked car spins and slides onto the icy half, so it takes long to stop.
name: split_mu_no_abs
description: Full car, 80 km/h, left dry asphalt / right ice, no ABS
model: full_car
road: {surface: dry_asphalt, right: ice}
v0_kmh: 80
driver:
  brake: {profile: step, level: 1.0, start_s: 0.2, ramp_s: 0.05, front_torque_nm: 2500, rear_torque_nm: 1200}
control: {kind: none}
sim: {duration_s: 40}
