# Full car, panic stop from 100 km/h on dry asphalt, no ABS: the front wheels lock.
name: dry_100kmh_no_abs
description: Full car, panic stop from 100 km/h on dry asphalt, no ABS (wheels lock)
model: full_car
tyre: {model: burckhardt}
road: {surface: dry_asphalt}
v0_kmh: 100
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
sim: {duration_s: 12}
