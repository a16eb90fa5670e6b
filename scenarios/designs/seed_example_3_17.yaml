# The numerical example of the design chapter (sections 3.4-3.6 and 3.8):
# plant (3.4) G = (0.3/v)/(s - 60/v), EMB of section 3.5 (70 rad/s lag, 10 ms delay),
# PID (3.17) R = 12000 (1 + s/20)^2 / (s (1 + s/500)).
# Run: brakesim analyze scenarios/designs/seed_example_3_17.yaml --out out/seed_3_17
name: seed_example_3_17
description: Wheel-slip PID (3.17) on the worst-case linearisation (3.4) with the nominal EMB.

plant:              # G = (rho_v / v) / (s + gamma_v / v), used for every loop below
  rho_v: 0.3        # m/(N m s^2): r/J
  gamma_v: -60.0    # m/s^2: v times minus the open-loop pole (negative = unstable)

vehicle:            # the quarter car of models/quarter_car.xml, front-wheel load
  m_kg: 225.0       # corner mass
  j_kgm2: 1.0       # wheel inertia
  r_m: 0.3          # rolling radius
  load_factor: 1.5  # N = Fz/(m g), as in figure 3.5
operating_point:    # where (3.4) is said to come from (section 3.4)
  surface: dry_asphalt
  slip: 0.62

actuator:           # EMB, section 3.5
  bandwidth_radps: 70.0
  delay_s: 0.010

controller:
  tuning: seed_3_17 # PID K 12000 N m/s, tau1 = tau2 = 0.05 s, T = 0.002 s

speeds_mps: [2, 5, 10, 20, 30, 40]

requirements:
  bandwidth_hz: [1.0, 10.0]   # section 3.6: closed-loop bandwidth for all admissible speeds
  v_on_mps: 2.5               # activation threshold of table 3.1

nyquist_example:    # figure 3.6: P controller, nominal and degraded actuators
  K: 1000.0
  v_mps: 10.0
  actuators:
    - {bandwidth_radps: 70.0, delay_s: 0.010}
    - {bandwidth_radps: 70.0, delay_s: 0.050}
    - {bandwidth_radps: 10.0, delay_s: 0.010}

bode:
  unstable_speeds_mps: [10, 20, 30, 40]   # figure 3.7
  stable_speeds_mps: [40, 2]              # figure 3.8, gamma sign flipped

double_corner:      # section 3.8, models/double_corner.xml (half of CommonRoad set 2)
  m_kg: 546.65
  j_kgm2: 1.7
  r_m: 0.344
  a_m: 1.1562
  b_m: 1.4227
  h_m: 0.5749
  lambda_f: 0.05
  lambda_r: 0.05
  surface: dry_asphalt
  speeds_mps: [25, 15, 5]                 # figure 3.14
