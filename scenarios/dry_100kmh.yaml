# The headline: full car, panic stop from 100 km/h on dry asphalt, wheel-slip control
# (PID (3.17) with the activation logic of Table 3.1) on all four wheels.
name: dry_100kmh
description: Full car, ABS panic stop from 100 km/h on dry asphalt, slip PID on all wheels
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
  kind: slip_pid
  params:
    setpoint: 0.17          # slip set-point (see README: why not the chapter's 0.09)
    pid: car_scheduled      # (3.17)'s zeros and pole, K = 24000 v / 15 m/s (README: low speed)
    activation: {v_on_mps: 4.17, lambda2_th: 0.07}  # hand over at 15 km/h; first cycle
sim: {duration_s: 12}
