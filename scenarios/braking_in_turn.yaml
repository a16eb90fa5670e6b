# Full car braking in a left-hand curve on dry asphalt (section 3.8.3): the slip set-point
# is lowered with the steering angle so that the tyres keep lateral grip for the curve.
name: braking_in_turn
description: Full car, ABS stop from 80 km/h in a left-hand curve, set-point adapted to steering
model: full_car
road: {surface: dry_asphalt}
v0_kmh: 80
driver:
  brake: {profile: step, level: 1.0, start_s: 1.0, ramp_s: 0.05, front_torque_nm: 2500, rear_torque_nm: 1200}
  steer: {profile: ramp, angle_deg: 1.5, start_s: 0.0, ramp_s: 0.8}   # ~0.5 g lateral at 80 km/h
control:
  kind: slip_pid
  params:
    setpoint: 0.17
    pid: car_scheduled      # (3.17)'s zeros and pole, K = 24000 v / 15 m/s (README: low speed)
    activation: {v_on_mps: 4.17, lambda2_th: 0.07}  # hand over at 15 km/h; first cycle
    curve_gain_per_rad: 6.0   # set-point x max(floor, 1 - 6 |delta|): 0.84 at 1.5 deg
    curve_floor: 0.5
sim: {duration_s: 12}
