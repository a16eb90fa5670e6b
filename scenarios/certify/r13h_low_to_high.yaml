# UN R13-H Annex 6, differing adhesion: the car brakes fully on snow and runs onto dry
# asphalt (k_H / k_L = 1.17 / 0.19 >= 2) at x = 15 m; the controlled wheels must not lock
# and the deceleration must rise to the high-adhesion level.
name: r13h_low_to_high
description: R13-H Annex 6 transition, ABS stop from 50 km/h, snow then dry asphalt from x = 15 m
model: full_car
tyre: {model: burckhardt}
road:
  surface: snow
  patches:
    - {x_start_m: 15.0, x_end_m: 100000.0, surface: dry_asphalt}
v0_kmh: 50
driver:
  brake: {profile: step, level: 1.0, start_s: 0.2, ramp_s: 0.05, front_torque_nm: 2500, rear_torque_nm: 1200}
control:
  kind: slip_pid
  params: {setpoint: 0.17, pid: car_scheduled, activation: {v_on_mps: 4.17, lambda2_th: 0.07}}  # hand over at 15 km/h
sim: {duration_s: 20, settle_s: 2.5}
