# Full car braking on dry asphalt that turns to snow at x = 20 m: the controller must
# find the new, much lower lock torque without locking the wheels.
name: mu_jump_dry_to_snow
description: Full car, ABS stop from 100 km/h, dry asphalt then snow from x = 20 m
model: full_car
road:
  surface: dry_asphalt
  patches:
    - {x_start_m: 20.0, x_end_m: 100000.0, surface: snow}
v0_kmh: 100
driver:
  brake: {profile: step, level: 1.0, start_s: 0.2, ramp_s: 0.05, front_torque_nm: 2500, rear_torque_nm: 1200}
control:
  kind: slip_pid
  params: {setpoint: 0.17, pid: car_scheduled, activation: {v_on_mps: 4.17, lambda2_th: 0.07}}  # hand over at 15 km/h (README: low speed)
sim:
  duration_s: 30
  settle_s: 2.5             # rolling before t = 0: the speed estimate learns the IMU's offset
