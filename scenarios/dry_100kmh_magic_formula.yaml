# The headline stop with a Magic Formula 6.2 tyre read from a .tir file instead of the
# Burckhardt curve: slip control on all four wheels.
name: dry_100kmh_magic_formula
description: Full car, ABS panic stop from 100 km/h on dry asphalt, Magic Formula 6.2 tyre
model: full_car
tyre: {model: magic_formula, tir: MagicFormula62_Parameters.tir}   # MF 6.2, 260 kPa
road: {surface: dry_asphalt}
v0_kmh: 100
driver:
  brake:
    profile: step
    level: 1.0
    start_s: 0.2
    ramp_s: 0.05
    front_torque_nm: 2500   # per wheel at full pedal: above the lock torque
    rear_torque_nm: 1200
actuator:                   # EMB of section 3.5
  bandwidth_radps: 70
  delay_s: 0.010
  rate_limit_nmps: 5000
control:
  kind: slip_pid
  params:
    setpoint: 0.17          # slip set-point (see README: why not the chapter's 0.09)
    pid: car_scheduled      # (3.17)'s zeros and pole, K = 24000 v / 15 m/s (README: low speed)
    activation: {v_on_mps: 4.17, lambda2_th: 0.07}  # hand over at 15 km/h; first cycle
sim: {duration_s: 12}
