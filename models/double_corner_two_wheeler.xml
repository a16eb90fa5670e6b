<!--
  brakesim double corner, two-wheeler proportions: high centre of mass and short wheelbase,
  so that braking transfers most of the load to the front wheel (h / L = 0.46: at 1 g the
  rear wheel is close to lifting). For studying rear-wheel relative-slip control.

  Illustrative parameters in the range of a sport motorcycle with rider (not a specific
  vehicle; cf. the data tables of V. Cossalter, Motorcycle Dynamics, 2nd ed. 2006, ch. 1):
    body mass 250 kg, wheel mass 10 kg each (total 270 kg)
    pitch inertia 120 kg m^2
    wheelbase L = 1.40 m, a (CoG to front axle) = 0.70 m, b = 0.70 m
    CoG height of the body 0.68 m (total ~0.65 m)
    wheel inertia J 0.7 kg m^2, rolling radius 0.30 m
    tyre radial stiffness 150 kN/m, unloaded radius 0.3088 m (r + static deflection)
    tyre radial damping 1500 N s/m
  The motion is planar (x, z, pitch): there is no roll, so this is a braking model, not a
  motorcycle handling model.
-->
<mujoco model="double_corner_two_wheeler">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="0.001" integrator="implicitfast" gravity="0 0 -9.81">
    <flag contact="disable"/>
  </option>

  <custom>
    <text name="brakesim_wheels" data="F R"/>
    <numeric name="brakesim_rolling_radius_m" data="0.30"/>
    <numeric name="brakesim_unloaded_radius_m" data="0.3088"/>
    <numeric name="brakesim_wheel_width_m" data="0.16"/>
    <numeric name="brakesim_tyre_radial_stiffness_npm" data="150000"/>
    <numeric name="brakesim_tyre_radial_damping_nspm" data="1500"/>
    <numeric name="brakesim_chassis_size_m" data="1.8 0.4 0.8"/>
  </custom>

  <worldbody>
    <light pos="0 0 5" dir="0 0 -1"/>
    <body name="chassis" pos="0 0 0.68">
      <joint name="x" type="slide" axis="1 0 0"/>
      <joint name="z" type="slide" axis="0 0 1"/>
      <joint name="pitch" type="hinge" axis="0 1 0"/>
      <inertial pos="0 0 0" mass="250" diaginertia="30 120 100"/>
      <site name="imu" pos="0 0 0"/>  <!-- the inertial sensor, at the chassis centre of mass -->
      <geom type="box" size="0.7 0.15 0.25" pos="0 0 0.0" mass="0" contype="0"
            conaffinity="0" rgba="0.7 0.2 0.2 0.6"/>
      <body name="wheel_F" pos="0.70 0 -0.38">
        <joint name="spin_F" type="hinge" axis="0 1 0" solreffriction="0.002 1" solimpfriction="0.999 0.9999 0.001"/>
        <inertial pos="0 0 0" mass="10" diaginertia="0.4 0.7 0.4"/>
        <geom type="cylinder" size="0.30 0.08" euler="1.5707963 0 0" mass="0"
              contype="0" conaffinity="0" rgba="0.1 0.1 0.1 1"/>
      </body>
      <body name="wheel_R" pos="-0.70 0 -0.38">
        <joint name="spin_R" type="hinge" axis="0 1 0" solreffriction="0.002 1" solimpfriction="0.999 0.9999 0.001"/>
        <inertial pos="0 0 0" mass="10" diaginertia="0.4 0.7 0.4"/>
        <geom type="cylinder" size="0.30 0.08" euler="1.5707963 0 0" mass="0"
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
