# Full car on a split-mu road: left wheels on dry asphalt, right wheels on ice.
# Slip control on every wheel keeps all four rolling; the yaw moment of the unequal
# brake forces is the driver's to correct (steering is held straight here).
name: split_mu
description: Full car, ABS stop from 80 km/h, left dry asphalt / right ice
model: full_car
road: {surface: dry_asphalt, right: ice}
v0_kmh: 80
driver:
  brake: {profile: step, level: 1.0, start_s: 0.2, ramp_s: 0.05, front_torque_nm: 2500, rear_torque_nm: 1200}
control:
  kind: slip_pid
  params: {setpoint: 0.17, pid: seed_3_17}
sim: {duration_s: 15}
