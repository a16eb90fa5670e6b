# Repeated panic applications and releases on dry asphalt from 100 km/h (the activation
# logic's test of figure 3.11): each application activates the controller, each release
# switches it off, and every stop starts from a clean controller state.
name: repeated_braking_dry
description: Full car, three ABS applications and releases from 100 km/h on dry asphalt
model: full_car
road: {surface: dry_asphalt}
v0_kmh: 100
driver:
  brake:
    profile: pulses
    level: 1.0
    start_s: 0.2
    ramp_s: 0.05
    on_s: 0.6        # each application lasts 0.6 s ...
    period_s: 1.2    # ... and the pedal is free for 0.6 s between them
    count: 3
    front_torque_nm: 2500
    rear_torque_nm: 1200
control:
  kind: slip_pid
  params: {setpoint: 0.17, pid: car_scheduled, activation: {v_on_mps: 4.17, lambda2_th: 0.07}}  # hand over at 15 km/h (README: low speed)
sim: {duration_s: 4.0, stop_speed_mps: 0.01, expect_stop: false}  # still moving after its last release, on purpose
