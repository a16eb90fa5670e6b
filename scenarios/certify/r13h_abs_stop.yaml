# UN R13-H Annex 6 Appendix 2 (z_AL): a full-pedal stop with the anti-lock system working,
# timed from 45 to 15 km/h. brakesim certify runs it on the high- and the low-adhesion
# surface with the controller of --controller; the torques are above the lock torque.
name: r13h_abs_stop
description: R13-H App. 2 z_AL test, full car ABS stop from 55 km/h on dry asphalt
model: full_car
tyre: {model: burckhardt}
road: {surface: dry_asphalt}
v0_kmh: 55
driver:
  brake: {profile: step, level: 1.0, start_s: 0.2, ramp_s: 0.05, front_torque_nm: 2500, rear_torque_nm: 1200}
control:
  kind: slip_pid
  params: {setpoint: 0.17, pid: car_scheduled, activation: {v_on_mps: 4.17, lambda2_th: 0.07}}  # hand over at 15 km/h
sim: {duration_s: 20, settle_s: 2.5}
