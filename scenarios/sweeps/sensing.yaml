# Robustness of slip control to what the car measures: the headline ABS stop on the
# production sensing chain (tone ring + IMU + speed estimator), on dry, wet and snow,
# 60-130 km/h, tone rings of 29-100 teeth with pitch errors up to 0.5 %, edge timers of
# 1-20 us, accelerometer bias +-0.5 m/s^2 and noise up to 0.2 m/s^2. Where does a wheel
# lock? `brakesim sweep` prints the locked runs inside and outside the safe box
# (|bias| <= 0.3 m/s^2, >= 40 teeth) and draws them in locks.png.
# 3 surfaces x 300 seeded random samples = 900 stops (a few minutes on two cores).
name: sensing
description: slip_pid on production sensing, dry/wet/snow, 60-130 km/h, teeth, pitch error, timer, IMU bias and noise
base: ../dry_100kmh.yaml      # the headline ABS stop: slip_pid on four wheels, car_scheduled
set:
  sensors.preset: production
  sim.duration_s: 40          # a 130 km/h stop on snow (mu 0.19) with locked wheels: ~25 s
grid:
  road.surface: [dry_asphalt, wet_asphalt, snow]
random:
  samples: 300
  seed: 2027
  params:
    v0_kmh: {low: 60, high: 130}
    sensors.encoder_teeth: {low: 29, high: 100, step: 1}         # a whole number of teeth
    sensors.tooth_pitch_error: {low: 0.0, high: 0.005}           # std of the relative pitch error
    sensors.timer_resolution_s: {low: 1.0e-6, high: 20.0e-6}     # edge time stamp resolution
    sensors.accel_bias_mps2: {low: -0.5, high: 0.5}              # longitudinal accelerometer bias
    sensors.accel_noise_mps2: {low: 0.0, high: 0.2}              # std of the accelerometer noise
