# Robustness of slip control: every surface, 40-160 km/h, EMB delay 5-50 ms, bandwidth
# 10-100 rad/s, vehicle mass +-20 %. Which combinations lock a wheel or lose stability?
# 7 surfaces x 40 seeded random samples = 280 stops.
name: robustness
description: slip_pid on every surface, 40-160 km/h, delay 5-50 ms, 10-100 rad/s, mass +-20 %
base: ../dry_100kmh.yaml       # the headline ABS stop: slip_pid, set-point 0.17, car_scheduled
set:
  sim.duration_s: 100         # long enough for a 160 km/h stop on ice (~90 s)
grid:
  road.surface: [dry_asphalt, dry_concrete, cobblestone, wet_asphalt, wet_cobblestone, snow, ice]
random:
  samples: 40
  seed: 2026
  params:
    v0_kmh: {low: 40, high: 160}
    actuator.delay_s: {low: 0.005, high: 0.050, step: 0.001}   # whole timesteps (dt 1 ms)
    actuator.bandwidth_radps: {low: 10, high: 100}
    vehicle.mass_kg: {scale: {low: 0.8, high: 1.2}}            # x the model's 1093.3 kg
