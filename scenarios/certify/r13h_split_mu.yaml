# UN R13-H Annex 6, split adhesion: left wheels on dry asphalt, right wheels on snow
# (k_H / k_L = 1.17 / 0.19 >= 2), full pedal from 50 km/h; the controlled wheels must not
# lock. The rear axle brakes select-low and the driver model holds the heading.
name: r13h_split_mu
description: R13-H Annex 6 split adhesion, ABS stop from 50 km/h, left dry asphalt / right snow
model: full_car
tyre: {model: burckhardt}
road: {surface: dry_asphalt, right: snow}
v0_kmh: 50
driver:
  brake: {profile: step, level: 1.0, start_s: 0.2, ramp_s: 0.05, front_torque_nm: 2500, rear_torque_nm: 1200}
  steer: {profile: yaw_hold, yaw_gain: 2.0, yaw_rate_gain_s: 0.3}
control:
  kind: slip_pid
  params: {setpoint: 0.17, pid: car_scheduled, activation: {v_on_mps: 4.17, lambda2_th: 0.07}}  # hand over at 15 km/h
  select_low_rear: true
sim: {duration_s: 15}
