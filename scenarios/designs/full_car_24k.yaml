# The full car's front corner (models/full_car.xml: CommonRoad vehicle parameter set 2) with
# the fixed-gain slip PID `car_24k` of brakesim.control.PID_TUNINGS ((3.17) with twice its
# gain), which the full-car ABS stops used before car_scheduled, on the same two
# linearisations as full_car_scheduled.yaml (the worst case on dry asphalt and the slip
# set-point 0.17), for comparison with the scheduled tuning.
# Run: brakesim analyze scenarios/designs/full_car_24k.yaml --out out/full_car_24k
name: full_car_24k
description: Full car front corner, fixed-gain slip PID car_24k, worst case and set-point.

vehicle:            # the front corner of models/full_car.xml
  m_kg: 273.33      # mass share: a quarter of the model's 1093.31 kg (Vehicle("full_car")
                    # .geometry()["mass_kg"]); it enters gamma only via (1 - lambda)/m, 3 %
  j_kgm2: 1.7       # wheel spin inertia (wheel_FL diaginertia; Vehicle.wheel_spin("FL"))
  r_m: 0.344        # rolling radius (brakesim_rolling_radius_m; Vehicle.wheel_spin("FL"))
  load_factor: 1.64 # N = Fz/(m g): a front wheel of dry_100kmh carries 4404 N on average at
                    # 5-25 m/s (1.16 g); the static front share 0.5456 (Vehicle
                    # .static_load_split) with the CoG 0.582 m high on the 2.5789 m
                    # wheelbase gives 2 (0.5456 + 1.16 0.582/2.5789) = 1.61
operating_point:    # the design plant: the fastest unstable pole (3.3) on dry asphalt
  surface: dry_asphalt
  slip: worst       # 0.4265 for this corner (the analysis writes it in vehicle.operating_point)
compare_operating_points:
  - surface: dry_asphalt
    slip: 0.17      # the shipped stops' set-point (scenarios/dry_100kmh.yaml); the
                    # Burckhardt peak of dry asphalt is at 0.17001: mu1 ~ 1e-4, G ~ rho/s
    label: set-point 0.17

actuator:           # EMB of the shipped scenarios (section 3.5)
  bandwidth_radps: 70.0
  delay_s: 0.010

controller:
  tuning: car_24k

speeds_mps: [2.5, 4.17, 6, 10, 15, 25, 40]

requirements:
  bandwidth_hz: [1.0, 10.0]   # section 3.6: closed-loop bandwidth for all admissible speeds
  v_on_mps: 4.17              # the shipped hand-over speed (15 km/h, activation.v_on_mps)
  v_max_mps: 40.0             # highest admissible speed (144 km/h), where the sweep starts

bode:
  unstable_speeds_mps: [4.17, 10, 25, 40]   # figure 3.7 on this corner
  stable_speeds_mps: [40, 4.17, 2.5]        # figure 3.8: gamma sign flipped
