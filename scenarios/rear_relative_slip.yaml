# Double corner with two-wheeler proportions (large load transfer), the rear wheel on
# relative-slip control (omega_f - omega_r -> 0, section 3.8.2) and the front wheel either
# driver-controlled (this file; figure 3.15) or slip-controlled
# (rear_relative_slip_front_pid.yaml; figure 3.16).
name: rear_relative_slip
description: Two-wheeler double corner, 100 km/h on dry asphalt, rear on relative-slip control
model: double_corner_two_wheeler
road: {surface: dry_asphalt}
v0_kmh: 100
driver:
  brake:
    profile: ramp
    level: 1.0
    start_s: 0.2
    ramp_s: 0.8
    front_torque_nm: 600    # the driver's front brake: hard, but short of locking
    rear_torque_nm: 500     # more than the unloaded rear wheel can take
control:
  kind: none                # front: open loop, the driver's torque
  rear: {kind: relative_slip, params: {activation: {v_on_mps: 4.17, lambda2_th: 0.05, lambda1_th: 0.1}}}  # hand over at 15 km/h (README: low speed)
sim: {duration_s: 12}
