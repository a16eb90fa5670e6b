# Full car, panic stop from 50 km/h on snow, no ABS.
name: snow_50kmh_no_abs
description: Full car, panic stop from 50 km/h on snow, no ABS
model: full_car
tyre: {model: burckhardt}
road: {surface: snow}
v0_kmh: 50
driver:
  brake:
    profile: step        # pedal to full in ramp_s and held
    level: 1.0
    start_s: 0.2
    ramp_s: 0.05
    front_torque_nm: 2500  # per wheel at full pedal (above the lock torque)
    rear_torque_nm: 1200
actuator:                # the EMB of the design chapter (section 3.5)
  bandwidth_radps: 70
  delay_s: 0.010
  rate_limit_nmps: 5000
control: {kind: none}
sim: {duration_s: 20}
