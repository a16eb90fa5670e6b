# UN R13-H Annex 6 para 5.3.1: the full force suddenly applied on the control device, at
# 40 km/h and at a high initial speed (0.8 v_max, at most 120 km/h on high adhesion, 80 km/h
# on low), on the high- and the low-adhesion surface; the controlled wheels must not lock.
# brakesim certify runs it at each speed on each surface with the controller of
# --controller; on its own it is the 40 km/h stop on dry asphalt.
name: r13h_sudden
description: R13-H Annex 6 para 5.3.1, full force suddenly applied from 40 km/h on dry asphalt
model: full_car
tyre: {model: burckhardt}
road: {surface: dry_asphalt}
v0_kmh: 40
driver:
  brake: {profile: step, level: 1.0, start_s: 0.2, ramp_s: 0.02, front_torque_nm: 2500, rear_torque_nm: 1200}
control:
  kind: slip_pid
  params: {setpoint: 0.17, pid: car_scheduled, activation: {v_on_mps: 4.17, lambda2_th: 0.07}}  # hand over at 15 km/h
sim: {duration_s: 20, settle_s: 2.5}
