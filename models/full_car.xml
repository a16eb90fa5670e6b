<!--
  brakesim full car: a passenger car on a free joint (6-DOF chassis), four suspension slides
  with spring and damper, steerable front wheels and four wheel hinges. Tyre forces (computed
  by brakesim at the contact patch, not by MuJoCo contacts) are the only link to the road, so
  load transfer comes out of the chassis pitch, roll and the suspension.

  Parameters: CommonRoad vehicle parameter set 2 (BMW 320i; Althoff & Wuersching,
  "CommonRoad: Vehicle Models", 2020, table 6; parameters_vehicle2.yaml of
  commonroad-vehicle-models). CommonRoad name in brackets.
    sprung mass          965.71 kg (m_s)          unsprung mass 31.90 kg per wheel (m_uf/2, m_ur/2)
    total mass           1093.30 kg (m)
    sprung inertia       roll 207.27 (I_Phi_s), pitch 1565.82 (I_y_s) kg m^2;
                         yaw 1773.0 kg m^2 (I_z = 1791.6 lowered 1 % to satisfy the inertia
                         triangle inequality Ixx + Iyy >= Izz, which the set violates)
    a (sprung CoG to front axle) 1.1562 m (a), b 1.4227 m (b), wheelbase 2.5789 m
    track front 1.38684 m (T_f), rear 1.36398 m (T_r)
    sprung CoG height    0.6137 m at rest (h_s); total CoG ~0.58 m (h_cg = 0.5749)
    suspension springs   front 24453.14 N/m (K_sf), rear 19635.50 N/m (K_sr), per wheel
    suspension dampers   front 1786.24 N s/m (K_sdf), rear 1649.08 N s/m (K_sdr)
    springref            front -0.10686 m, rear -0.10815 m: the springs carry the static
                         sprung load m_s g b/L/2, m_s g a/L/2 at zero suspension travel
    wheel inertia J      1.7 kg m^2 (I_y_w), rolling radius 0.344 m (R_w)
    tyre radial stiffness 158294 N/m (K_zt); unloaded radius 0.3625 m (R_w + static deflection)
    tyre radial damping  200 N s/m (the suspension dampers damp the wheel hop)
  Steering: both front wheels turn by the same road-wheel angle (no Ackermann), through
  position servos (kp 20 kN m/rad, kv 300 N m s/rad). Units SI, angles in radians.
-->
<mujoco model="full_car">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="0.001" integrator="implicitfast" gravity="0 0 -9.81">
    <flag contact="disable"/>
  </option>

  <custom>
    <text name="brakesim_wheels" data="FL FR RL RR"/>
    <numeric name="brakesim_rolling_radius_m" data="0.344"/>
    <numeric name="brakesim_unloaded_radius_m" data="0.3625"/>
    <numeric name="brakesim_wheel_width_m" data="0.205"/>
    <numeric name="brakesim_tyre_radial_stiffness_npm" data="158294"/>
    <numeric name="brakesim_tyre_radial_damping_nspm" data="200"/>
    <numeric name="brakesim_chassis_size_m" data="4.508 1.61 1.0"/>
  </custom>

  <worldbody>
    <light pos="0 0 6" dir="0 0 -1"/>
    <body name="chassis" pos="0 0 0.6137">
      <freejoint name="chassis"/>
      <inertial pos="0 0 0" mass="965.71" diaginertia="207.27 1565.82 1773.0"/>
      <site name="imu" pos="0 0 0"/>  <!-- the inertial sensor, at the chassis centre of mass -->
      <geom type="box" size="2.254 0.805 0.35" pos="-0.13 0 0.15" mass="0" contype="0"
            conaffinity="0" rgba="0.3 0.4 0.7 0.6"/>
      <body name="corner_FL" pos="1.15620 0.69342 -0.2697">
        <joint name="susp_FL" type="slide" axis="0 0 1" stiffness="24453.14"
               springref="-0.10686" damping="1786.24" range="-0.12 0.12"/>
        <inertial pos="0 0 0" mass="10.9" diaginertia="0.3 0.3 0.3"/>
        <body name="steer_FL">
          <joint name="steer_FL" type="hinge" axis="0 0 1" range="-0.6 0.6" damping="5"
                 armature="0.2"/>
          <inertial pos="0 0 0" mass="1" diaginertia="0.05 0.05 0.05"/>
          <body name="wheel_FL">
            <joint name="spin_FL" type="hinge" axis="0 1 0" solreffriction="0.002 1" solimpfriction="0.999 0.9999 0.001"/>
            <inertial pos="0 0 0" mass="20" diaginertia="1.0 1.7 1.0"/>
            <geom type="cylinder" size="0.344 0.1025" euler="1.5707963 0 0" mass="0"
                  contype="0" conaffinity="0" rgba="0.1 0.1 0.1 1"/>
          </body>
        </body>
      </body>
      <body name="corner_FR" pos="1.15620 -0.69342 -0.2697">
        <joint name="susp_FR" type="slide" axis="0 0 1" stiffness="24453.14"
               springref="-0.10686" damping="1786.24" range="-0.12 0.12"/>
        <inertial pos="0 0 0" mass="10.9" diaginertia="0.3 0.3 0.3"/>
        <body name="steer_FR">
          <joint name="steer_FR" type="hinge" axis="0 0 1" range="-0.6 0.6" damping="5"
                 armature="0.2"/>
          <inertial pos="0 0 0" mass="1" diaginertia="0.05 0.05 0.05"/>
          <body name="wheel_FR">
            <joint name="spin_FR" type="hinge" axis="0 1 0" solreffriction="0.002 1" solimpfriction="0.999 0.9999 0.001"/>
            <inertial pos="0 0 0" mass="20" diaginertia="1.0 1.7 1.0"/>
            <geom type="cylinder" size="0.344 0.1025" euler="1.5707963 0 0" mass="0"
                  contype="0" conaffinity="0" rgba="0.1 0.1 0.1 1"/>
          </body>
        </body>
      </body>
      <body name="corner_RL" pos="-1.42270 0.68199 -0.2697">
        <joint name="susp_RL" type="slide" axis="0 0 1" stiffness="19635.5"
               springref="-0.10815" damping="1649.08" range="-0.12 0.12"/>
        <inertial pos="0 0 0" mass="11.9" diaginertia="0.3 0.3 0.3"/>
        <body name="wheel_RL">
          <joint name="spin_RL" type="hinge" axis="0 1 0" solreffriction="0.002 1" solimpfriction="0.999 0.9999 0.001"/>
          <inertial pos="0 0 0" mass="20" diaginertia="1.0 1.7 1.0"/>
          <geom type="cylinder" size="0.344 0.1025" euler="1.5707963 0 0" mass="0"
                contype="0" conaffinity="0" rgba="0.1 0.1 0.1 1"/>
        </body>
      </body>
      <body name="corner_RR" pos="-1.42270 -0.68199 -0.2697">
        <joint name="susp_RR" type="slide" axis="0 0 1" stiffness="19635.5"
               springref="-0.10815" damping="1649.08" range="-0.12 0.12"/>
        <inertial pos="0 0 0" mass="11.9" diaginertia="0.3 0.3 0.3"/>
        <body name="wheel_RR">
          <joint name="spin_RR" type="hinge" axis="0 1 0" solreffriction="0.002 1" solimpfriction="0.999 0.9999 0.001"/>
          <inertial pos="0 0 0" mass="20" diaginertia="1.0 1.7 1.0"/>
          <geom type="cylinder" size="0.344 0.1025" euler="1.5707963 0 0" mass="0"
                contype="0" conaffinity="0" rgba="0.1 0.1 0.1 1"/>
        </body>
      </body>
    </body>
  </worldbody>

  <actuator>
    <general name="emb_FL" joint="spin_FL" gear="0" dyntype="filterexact"
             dynprm="0.0142857143" delay="0.010" nsample="10"/>
    <general name="emb_FR" joint="spin_FR" gear="0" dyntype="filterexact"
             dynprm="0.0142857143" delay="0.010" nsample="10"/>
    <general name="emb_RL" joint="spin_RL" gear="0" dyntype="filterexact"
             dynprm="0.0142857143" delay="0.010" nsample="10"/>
    <general name="emb_RR" joint="spin_RR" gear="0" dyntype="filterexact"
             dynprm="0.0142857143" delay="0.010" nsample="10"/>
    <position name="steer_FL" joint="steer_FL" kp="20000" kv="300" ctrlrange="-0.6 0.6"/>
    <position name="steer_FR" joint="steer_FR" kp="20000" kv="300" ctrlrange="-0.6 0.6"/>
  </actuator>

  <sensor>
    <framepos name="chassis_pos" objtype="xbody" objname="chassis"/>
    <framequat name="chassis_quat" objtype="xbody" objname="chassis"/>
    <framelinvel name="chassis_linvel" objtype="xbody" objname="chassis"/>
    <framepos name="wheel_FL_pos" objtype="xbody" objname="wheel_FL"/>
    <framelinvel name="wheel_FL_linvel" objtype="xbody" objname="wheel_FL"/>
    <frameyaxis name="wheel_FL_axis" objtype="xbody" objname="wheel_FL"/>
    <jointvel name="wheel_FL_omega" joint="spin_FL"/>
    <framepos name="wheel_FR_pos" objtype="xbody" objname="wheel_FR"/>
    <framelinvel name="wheel_FR_linvel" objtype="xbody" objname="wheel_FR"/>
    <frameyaxis name="wheel_FR_axis" objtype="xbody" objname="wheel_FR"/>
    <jointvel name="wheel_FR_omega" joint="spin_FR"/>
    <framepos name="wheel_RL_pos" objtype="xbody" objname="wheel_RL"/>
    <framelinvel name="wheel_RL_linvel" objtype="xbody" objname="wheel_RL"/>
    <frameyaxis name="wheel_RL_axis" objtype="xbody" objname="wheel_RL"/>
    <jointvel name="wheel_RL_omega" joint="spin_RL"/>
    <framepos name="wheel_RR_pos" objtype="xbody" objname="wheel_RR"/>
    <framelinvel name="wheel_RR_linvel" objtype="xbody" objname="wheel_RR"/>
    <frameyaxis name="wheel_RR_axis" objtype="xbody" objname="wheel_RR"/>
    <jointvel name="wheel_RR_omega" joint="spin_RR"/>
    <accelerometer name="imu_acc" site="imu"/>
    <gyro name="imu_gyro" site="imu"/>
  </sensor>
</mujoco>
