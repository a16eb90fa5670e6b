# Full car on a split-mu road: left wheels on dry asphalt, right wheels on ice.
# Slip control on every wheel keeps all four rolling. The unequal brake forces yaw the
# car: the rear axle brakes select-low (both rear wheels get the lower demand, so the axle
# keeps its lateral grip) and the driver counter-steers to hold the heading.
name: split_mu
description: Full car, ABS stop from 80 km/h, left dry asphalt / right ice
model: full_car
road: {surface: dry_asphalt, right: ice}
v0_kmh: 80
driver:
  brake: {profile: step, level: 1.0, start_s: 0.2, ramp_s: 0.05, front_torque_nm: 2500, rear_torque_nm: 1200}
  steer: {profile: yaw_hold, yaw_gain: 2.0, yaw_rate_gain_s: 0.3}
control:
  kind: slip_pid
  params: {setpoint: 0.17, pid: car_scheduled, activation: {v_on_mps: 4.17, lambda2_th: 0.07}}  # hand over at 15 km/h (README: low speed)
  select_low_rear: true
sim: {duration_s: 15}
