<!--
  brakesim double corner: the front and the rear wheel of one side of a car on a body that
  moves in x and z and pitches about y (the double-corner model of braking-control design).
  Load transfer comes out of the pitch and the tyre springs; nothing in brakesim computes it
  from a formula.

  Parameters: half of CommonRoad vehicle parameter set 2 (BMW 320i; Althoff & Wuersching,
  "CommonRoad: Vehicle Models", 2020, table 6; file parameters_vehicle2.yaml of
  commonroad-vehicle-models):
    body mass            482.86 kg  (sprung mass m_s = 965.71 kg / 2)
    wheel mass           31.90 kg each (unsprung m_uf = m_ur = 63.79 kg per axle / 2)
    total mass           546.65 kg  (m = 1093.30 kg / 2)
    pitch inertia        782.91 kg m^2 (I_y_s = 1565.82 / 2); roll 103.6, yaw 886.5
                         (yaw cannot move here; set to satisfy the inertia triangle inequality)
    a (CoG to front)     1.1562 m   (LENA), b (CoG to rear) 1.4227 m (LENB), L = 2.5789 m
    body CoG height      0.6137 m   (h_s); total CoG height ~0.58 m (h_cg = 0.5749)
    wheel inertia J      1.7 kg m^2 (I_y_w), rolling radius r 0.344 m (R_w)
    tyre radial stiffness 158.294 kN/m (K_zt); unloaded radius 0.3625 m (r + static deflection)
    tyre radial damping  2500 N s/m (no suspension: the tyres damp bounce and pitch, zeta ~0.2)
  No suspension: the body is rigid on its tyres.
-->
<mujoco model="double_corner">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="0.001" integrator="implicitfast" gravity="0 0 -9.81">
    <flag contact="disable"/>
  </option>

  <custom>
    <text name="brakesim_wheels" data="F R"/>
    <numeric name="brakesim_rolling_radius_m" data="0.344"/>
    <numeric name="brakesim_unloaded_radius_m" data="0.3625"/>
    <numeric name="brakesim_wheel_width_m" data="0.205"/>
    <numeric name="brakesim_tyre_radial_stiffness_npm" data="158294"/>
    <numeric name="brakesim_tyre_radial_damping_nspm" data="2500"/>
    <numeric name="brakesim_chassis_size_m" data="4.5 0.8 1.0"/>
  </custom>

  <worldbody>
    <light pos="0 0 5" dir="0 0 -1"/>
    <body name="chassis" pos="0 0 0.6137">
      <joint name="x" type="slide" axis="1 0 0"/>
      <joint name="z" type="slide" axis="0 0 1"/>
      <joint name="pitch" type="hinge" axis="0 1 0"/>
      <inertial pos="0 0 0" mass="482.86" diaginertia="103.6 782.91 886.5"/>
      <site name="imu" pos="0 0 0"/>  <!-- the inertial sensor, at the chassis centre of mass -->
      <geom type="box" size="2.25 0.4 0.4" pos="-0.13 0 0.1" mass="0" contype="0"
            conaffinity="0" rgba="0.3 0.4 0.7 0.6"/>
      <body name="wheel_F" pos="1.1562 0 -0.2697">
        <joint name="spin_F" type="hinge" axis="0 1 0" solreffriction="0.002 1" solimpfriction="0.999 0.9999 0.001"/>
        <inertial pos="0 0 0" mass="31.90" diaginertia="1.0 1.7 1.0"/>
        <geom type="cylinder" size="0.344 0.1025" euler="1.5707963 0 0" mass="0"
              contype="0" conaffinity="0" rgba="0.1 0.1 0.1 1"/>
      </body>
      <body name="wheel_R" pos="-1.4227 0 -0.2697">
        <joint name="spin_R" type="hinge" axis="0 1 0" solreffriction="0.002 1" solimpfriction="0.999 0.9999 0.001"/>
        <inertial pos="0 0 0" mass="31.90" diaginertia="1.0 1.7 1.0"/>
        <geom type="cylinder" size="0.344 0.1025" euler="1.5707963 0 0" mass="0"
              contype="0" conaffinity="0" rgba="0.1 0.1 0.1 1"/>
      </body>
    </body>
  </worldbody>

  <actuator>
    <general name="emb_F" joint="spin_F" gear="0" dyntype="filterexact" dynprm="0.0142857143"
             delay="0.010" nsample="10"/>
    <general name="emb_R" joint="spin_R" gear="0" dyntype="filterexact" dynprm="0.0142857143"
             delay="0.010" nsample="10"/>
  </actuator>

  <sensor>
    <framepos name="chassis_pos" objtype="xbody" objname="chassis"/>
    <framequat name="chassis_quat" objtype="xbody" objname="chassis"/>
    <framelinvel name="chassis_linvel" objtype="xbody" objname="chassis"/>
    <framepos name="wheel_F_pos" objtype="xbody" objname="wheel_F"/>
    <framelinvel name="wheel_F_linvel" objtype="xbody" objname="wheel_F"/>
    <frameyaxis name="wheel_F_axis" objtype="xbody" objname="wheel_F"/>
    <jointvel name="wheel_F_omega" joint="spin_F"/>
    <framepos name="wheel_R_pos" objtype="xbody" objname="wheel_R"/>
    <framelinvel name="wheel_R_linvel" objtype="xbody" objname="wheel_R"/>
    <frameyaxis name="wheel_R_axis" objtype="xbody" objname="wheel_R"/>
    <jointvel name="wheel_R_omega" joint="spin_R"/>
    <accelerometer name="imu_acc" site="imu"/>
    <gyro name="imu_gyro" site="imu"/>
  </sensor>
</mujoco>
