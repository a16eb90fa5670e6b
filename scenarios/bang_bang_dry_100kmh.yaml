# The headline stop of dry_100kmh.yaml with the threshold (bang-bang) ABS of MATLAB's
# sldemo_absbrake on all four wheels: the torque rises at 5000 N m/s while the slip is below
# the set-point 0.10 and falls at that rate above set-point + hysteresis (0.12).
name: bang_bang_dry_100kmh
description: Full car, ABS panic stop from 100 km/h on dry asphalt, bang-bang slip ABS on all wheels
model: full_car
tyre: {model: burckhardt}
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
  kind: bang_bang
  params:
    setpoint: 0.10          # slip set-point: on the stable side of the friction peak; with
                            # the EMB's 10 ms delay and lag a relay at 0.17 locks the wheels
    rate_nmps: 5000         # torque rise/fall rate, N m/s: the EMB's rate limit
    hysteresis: 0.02        # the torque falls above slip 0.12
sim: {duration_s: 12}
