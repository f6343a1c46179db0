<!--
  KHR-3 (HUBO), KAIST 2004-2006: the built-in robot of hubowalk.

  No CAD of KHR-3 is public. Lengths, masses and limits and their sources are in README.md
  beside this file; "estimated" there means estimated, with the reason. The robot has the
  12 leg joints of the paper (6 per leg: hip yaw, roll, pitch, knee, ankle pitch, roll) with
  position servos, a compliant ankle (F/T sensor and harmonic drive, Fig. 8 of the paper)
  between each ankle and its sole, 3-axis F/T sensors, and a torso IMU. Torso, head and arms
  are rigid and carry their mass.

  Frames: the root body "pelvis" is on a free joint; its origin, the pelvis point, is midway
  between the hip centres (where the hip roll and pitch axes intersect). The ankle point of
  a leg is the origin of its ankle roll body (*AR_link), where the ankle pitch and roll axes
  intersect. Pitch axes are +Y (positive knee: flexion), roll axes +X, yaw axes +Z.

  This file holds the robot only; scene.xml adds the floor and light.
-->
<mujoco model="khr3">
  <compiler angle="radian" autolimits="true"/>
  <option timestep="0.001" integrator="implicitfast"/>

  <default>
    <default class="khr3">
      <geom type="capsule" contype="0" conaffinity="0" group="2" density="0" rgba="0.78 0.78 0.82 1"/>
      <joint type="hinge" damping="1" frictionloss="0.2"/>
      <site group="4" size="0.01"/>
      <!-- position servos: the PD servo of every joint (paper, Fig. 7). kp is the joint
           stiffness of the servo loop (N m/rad), kv its damping (N m s/rad); armature is the
           rotor inertia seen through the gear, J_rotor N^2 with J_rotor = 6.8e-6 kg m^2. -->
      <position kp="3000" kv="60" forcerange="-400 400"/>
      <default class="hip_yaw">
        <joint axis="0 0 1" range="-1.5708 1.5708" armature="0.42"/>
        <position kp="2000" kv="40" ctrlrange="-1.5708 1.5708"/>
      </default>
      <default class="hip_roll">
        <joint axis="1 0 0" range="-0.5236 0.5236" armature="1.74"/>
        <position ctrlrange="-0.5236 0.5236"/>
      </default>
      <default class="hip_pitch">
        <joint axis="0 1 0" range="-1.4835 1.6057" armature="0.27"/>
        <position ctrlrange="-1.4835 1.6057"/>
      </default>
      <default class="knee">
        <joint axis="0 1 0" range="-0.0698 2.6005" armature="0.17"/>
        <position ctrlrange="-0.0698 2.6005"/>
      </default>
      <default class="ankle_pitch">
        <joint axis="0 1 0" range="-1.2915 1.6930" armature="0.42"/>
        <position kp="2000" kv="40" ctrlrange="-1.2915 1.6930"/>
      </default>
      <default class="ankle_roll">
        <joint axis="1 0 0" range="-0.1920 0.1920" armature="0.68"/>
        <position kp="2000" kv="40" ctrlrange="-0.1920 0.1920"/>
      </default>
      <!-- the ankle's compliance (F/T sensor and harmonic drive), passive springs about the
           ankle point: stiffness K (N m/rad) and a little damping (N m s/rad) -->
      <default class="compliance">
        <joint stiffness="1200" damping="4" armature="0.002" frictionloss="0" range="-0.2 0.2"/>
        <default class="compliance_pitch">
          <joint axis="0 1 0" stiffness="1500"/>
        </default>
        <default class="compliance_roll">
          <joint axis="1 0 0"/>
        </default>
      </default>
      <default class="sole">
        <geom type="box" size="0.117 0.07 0.01" pos="0.036 0 -0.073" contype="1"
              conaffinity="1" group="3" condim="3" friction="1.0 0.02 0.001"
              solref="0.004 1" solimp="0.95 0.99 0.001" rgba="0.25 0.25 0.28 1"/>
      </default>
    </default>
  </default>

  <worldbody>
    <body name="pelvis" pos="0 0 0.64" childclass="khr3">
      <freejoint name="root"/>
      <inertial pos="0 0 0.02" mass="5.5" diaginertia="0.033 0.014 0.038"/>
      <geom type="box" size="0.07 0.12 0.05" pos="0 0 0.03"/>
      <site name="pelvis" pos="0 0 0"/>

      <body name="torso" pos="0 0 0.09">
        <inertial pos="-0.01 0 0.16" mass="18.5" diaginertia="0.42 0.36 0.22"/>
        <geom type="box" size="0.1 0.15 0.16" pos="-0.01 0 0.17"/>
        <geom type="sphere" size="0.09" pos="0 0 0.39"/>
        <site name="imu" pos="0 0 0.15"/>
        <body name="left_arm" pos="0 0.2 0.28">
          <inertial pos="0 0.02 -0.2" mass="3.5" diaginertia="0.05 0.05 0.004"/>
          <geom size="0.035" fromto="0 0.02 0 0 0.02 -0.5"/>
        </body>
        <body name="right_arm" pos="0 -0.2 0.28">
          <inertial pos="0 -0.02 -0.2" mass="3.5" diaginertia="0.05 0.05 0.004"/>
          <geom size="0.035" fromto="0 -0.02 0 0 -0.02 -0.5"/>
        </body>
      </body>

      <body name="RHY_link" pos="0 -0.0885 0">
        <joint name="RHY" class="hip_yaw"/>
        <inertial pos="0 0 0.05" mass="0.6" diaginertia="0.0015 0.0015 0.001"/>
        <geom size="0.03" fromto="0 0 0.091 0 0 0.02"/>
        <body name="RHR_link">
          <joint name="RHR" class="hip_roll"/>
          <inertial pos="0 0 0" mass="3.2" diaginertia="0.008 0.008 0.006"/>
          <geom type="box" size="0.05 0.045 0.05"/>
          <body name="RHP_link">
            <joint name="RHP" class="hip_pitch"/>
            <inertial pos="0 0 -0.19" mass="3.8" diaginertia="0.045 0.045 0.006"/>
            <geom size="0.045" fromto="0 0 -0.03 0 0 -0.27"/>
            <body name="RKN_link" pos="0 0 -0.3">
              <joint name="RKN" class="knee"/>
              <inertial pos="0 0 -0.15" mass="1.9" diaginertia="0.017 0.017 0.002"/>
              <geom size="0.04" fromto="0 0 -0.02 0 0 -0.27"/>
              <body name="RAP_link" pos="0 0 -0.3">
                <joint name="RAP" class="ankle_pitch"/>
                <inertial pos="0 0 0" mass="1.2" diaginertia="0.002 0.002 0.002"/>
                <geom type="box" size="0.04 0.04 0.035"/>
                <body name="RAR_link">
                  <joint name="RAR" class="ankle_roll"/>
                  <inertial pos="0 0 -0.02" mass="0.6" diaginertia="0.001 0.001 0.001"/>
                  <body name="RAP_comp_link">
                    <joint name="RAP_comp" class="compliance_pitch"/>
                    <inertial pos="0 0 -0.04" mass="0.05" diaginertia="1e-5 1e-5 1e-5"/>
                    <body name="right_foot">
                      <joint name="RAR_comp" class="compliance_roll"/>
                      <inertial pos="0.03 0 -0.06" mass="0.65" diaginertia="0.0012 0.0035 0.0042"/>
                      <geom class="sole" name="right_sole"/>
                      <site name="right_ft" pos="0 0 -0.045"/>
                      <site name="right_sole" pos="0 0 -0.083"/>
                    </body>
                  </body>
                </body>
              </body>
            </body>
          </body>
        </body>
      </body>
      <body name="LHY_link" pos="0 0.0885 0">
        <joint name="LHY" class="hip_yaw"/>
        <inertial pos="0 0 0.05" mass="0.6" diaginertia="0.0015 0.0015 0.001"/>
        <geom size="0.03" fromto="0 0 0.091 0 0 0.02"/>
        <body name="LHR_link">
          <joint name="LHR" class="hip_roll"/>
          <inertial pos="0 0 0" mass="3.2" diaginertia="0.008 0.008 0.006"/>
          <geom type="box" size="0.05 0.045 0.05"/>
          <body name="LHP_link">
            <joint name="LHP" class="hip_pitch"/>
            <inertial pos="0 0 -0.19" mass="3.8" diaginertia="0.045 0.045 0.006"/>
            <geom size="0.045" fromto="0 0 -0.03 0 0 -0.27"/>
            <body name="LKN_link" pos="0 0 -0.3">
              <joint name="LKN" class="knee"/>
              <inertial pos="0 0 -0.15" mass="1.9" diaginertia="0.017 0.017 0.002"/>
              <geom size="0.04" fromto="0 0 -0.02 0 0 -0.27"/>
              <body name="LAP_link" pos="0 0 -0.3">
                <joint name="LAP" class="ankle_pitch"/>
                <inertial pos="0 0 0" mass="1.2" diaginertia="0.002 0.002 0.002"/>
                <geom type="box" size="0.04 0.04 0.035"/>
                <body name="LAR_link">
                  <joint name="LAR" class="ankle_roll"/>
                  <inertial pos="0 0 -0.02" mass="0.6" diaginertia="0.001 0.001 0.001"/>
                  <body name="LAP_comp_link">
                    <joint name="LAP_comp" class="compliance_pitch"/>
                    <inertial pos="0 0 -0.04" mass="0.05" diaginertia="1e-5 1e-5 1e-5"/>
                    <body name="left_foot">
                      <joint name="LAR_comp" class="compliance_roll"/>
                      <inertial pos="0.03 0 -0.06" mass="0.65" diaginertia="0.0012 0.0035 0.0042"/>
                      <geom class="sole" name="left_sole"/>
                      <site name="left_ft" pos="0 0 -0.045"/>
                      <site name="left_sole" pos="0 0 -0.083"/>
                    </body>
                  </body>
                </body>
              </body>
            </body>
          </body>
        </body>
      </body>

    </body>
  </worldbody>

  <actuator>
    <position name="RHY" joint="RHY" class="hip_yaw"/>
    <position name="RHR" joint="RHR" class="hip_roll"/>
    <position name="RHP" joint="RHP" class="hip_pitch"/>
    <position name="RKN" joint="RKN" class="knee"/>
    <position name="RAP" joint="RAP" class="ankle_pitch"/>
    <position name="RAR" joint="RAR" class="ankle_roll"/>
    <position name="LHY" joint="LHY" class="hip_yaw"/>
    <position name="LHR" joint="LHR" class="hip_roll"/>
    <position name="LHP" joint="LHP" class="hip_pitch"/>
    <position name="LKN" joint="LKN" class="knee"/>
    <position name="LAP" joint="LAP" class="ankle_pitch"/>
    <position name="LAR" joint="LAR" class="ankle_roll"/>
  </actuator>

  <sensor>
    <force name="left_ft_force" site="left_ft"/>
    <torque name="left_ft_torque" site="left_ft"/>
    <force name="right_ft_force" site="right_ft"/>
    <torque name="right_ft_torque" site="right_ft"/>
    <gyro name="imu_gyro" site="imu"/>
    <accelerometer name="imu_accel" site="imu"/>
    <framequat name="imu_quat" objtype="site" objname="imu"/>
  </sensor>
</mujoco>
