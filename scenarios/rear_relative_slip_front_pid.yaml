# Car double corner (half of the full car: front and rear wheel on a pitching body), front
# wheel on slip control and rear wheel on relative-slip control (omega_f - omega_r -> 0,
# section 3.8.2): the hard-braking case of figure 3.16 of the design chapter.
name: rear_relative_slip_front_pid
description: Car double corner, 100 km/h on dry asphalt, front slip PID, rear relative slip
model: double_corner
road: {surface: dry_asphalt}
v0_kmh: 100
driver:
  brake:
    profile: step
    level: 1.0
    start_s: 0.2
    ramp_s: 0.05
    front_torque_nm: 2500   # more than the front can take: the front slip PID limits it
    rear_torque_nm: 1200    # more than the unloaded rear wheel can take
control:
  kind: slip_pid            # front: slip control (figure 3.16)
  params: {setpoint: 0.17, pid: seed_3_17, activation: {v_on_mps: 4.17}}  # hand over at 15 km/h (README: low speed)
  rear: {kind: relative_slip, params: {activation: {v_on_mps: 4.17, lambda2_th: 0.05, lambda1_th: 0.1}}}
sim: {duration_s: 12}
