# Full car braking from dry asphalt onto snow 20 m after the start, no ABS.
name: mu_jump_no_abs
description: Full car, 100 km/h, dry asphalt then snow from x = 20 m, no ABS
model: full_car
road:
  surface: dry_asphalt
  patches:
    - {x_start_m: 20.0, x_end_m: 100000.0, surface: snow}
v0_kmh: 100
driver:
  brake: {profile: step, level: 1.0, start_s: 0.2, ramp_s: 0.05, front_torque_nm: 2500, rear_torque_nm: 1200}
control: {kind: none}
sim: {duration_s: 25}
