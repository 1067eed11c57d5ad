<mujoco model="aqua">
  <!-- The Aqua hexapod AUV: hull with six hip-driven flipper plates. Robot only; see scene.xml.
       Frames follow REP 103: x forward, y left, z up. Units SI. Sizes, masses and inertias:
       README.md in this folder. Hydrodynamics (buoyancy, drag, thrust) are applied from Python
       (aqua_sim/hydro.py, aqua_sim/thrust.py), so MuJoCo's own fluid model stays off. -->
  <compiler angle="radian" meshdir="meshes" autolimits="true"/>

  <option timestep="0.004" integrator="implicitfast" density="0" viscosity="0"/>

  <asset>
    <mesh name="hull" file="hull.stl"/>
    <mesh name="dome" file="dome.stl"/>
    <mesh name="flipper" file="flipper.stl"/>
    <material name="shell" rgba="0.95 0.75 0.08 1" specular="0.4" shininess="0.5"/>
    <material name="dome_glass" rgba="0.15 0.2 0.25 0.85" specular="0.9" shininess="0.9"/>
    <material name="leg" rgba="0.2 0.2 0.22 1" specular="0.2"/>
    <material name="flipper" rgba="0.06 0.06 0.07 1" specular="0.3" shininess="0.3"/>
  </asset>

  <default>
    <default class="aqua">
      <geom contype="0" conaffinity="0" group="2" density="0"/>
      <default class="shell">
        <geom type="mesh" material="shell"/>
      </default>
      <default class="leg">
        <geom type="cylinder" size="0.018 0.0225" material="leg" zaxis="0 1 0"/>
      </default>
      <default class="flipper">
        <joint type="hinge" axis="0 1 0" damping="0.002" armature="0.0005"/>
        <geom type="mesh" mesh="flipper" material="flipper"/>
        <position kp="4" kv="0.02"/>
      </default>
    </default>
  </default>

  <worldbody>
    <body name="hull" childclass="aqua" pos="0 0 -2">
      <freejoint name="root"/>
      <!-- Shell 14.4 kg + six hip motors 0.27 kg at (x_hip, +-0.127, 0); see README.md.
           The centre of mass is trimmed 3.3 mm forward so that the robot's total centre of mass
           (flippers included) lies under its centre of buoyancy, and 8 mm low for righting. -->
      <inertial pos="0.0033 0 -0.008" mass="16.02" diaginertia="0.0963 0.579 0.640"/>
      <geom name="hull_shell" class="shell" mesh="hull"/>
      <geom name="camera_dome" class="shell" mesh="dome" material="dome_glass" pos="0.315 0 0"/>
      <geom name="leg_front_left" class="leg" pos="0.254 0.1275 0"/>
      <geom name="leg_mid_left" class="leg" pos="0 0.1275 0"/>
      <geom name="leg_hind_left" class="leg" pos="-0.254 0.1275 0"/>
      <geom name="leg_front_right" class="leg" pos="0.254 -0.1275 0"/>
      <geom name="leg_mid_right" class="leg" pos="0 -0.1275 0"/>
      <geom name="leg_hind_right" class="leg" pos="-0.254 -0.1275 0"/>
      <site name="imu" pos="0 0 0" size="0.01" group="4"/>
      <site name="front_camera" pos="0.335 0 0" zaxis="1 0 0" size="0.01" group="4"/>
      <camera name="front" pos="0.345 0 0" xyaxes="0 -1 0 0 0 1" fovy="70"/>
      <camera name="track" mode="trackcom" pos="-2.2 -1.2 0.8" xyaxes="0.479 -0.878 0 0.267 0.146 0.953" fovy="45"/>

      <body name="flipper_front_left" childclass="flipper" pos="0.254 0.15 0">
        <joint name="hip_front_left"/>
        <inertial pos="-0.08 0 0" mass="0.065" diaginertia="1.36e-5 1.387e-4 1.52e-4"/>
        <geom name="flipper_front_left_plate"/>
        <site name="thrust_front_left" pos="0 0 0" size="0.005" group="4"/>
      </body>
      <body name="flipper_mid_left" childclass="flipper" pos="0 0.15 0">
        <joint name="hip_mid_left"/>
        <inertial pos="-0.08 0 0" mass="0.065" diaginertia="1.36e-5 1.387e-4 1.52e-4"/>
        <geom name="flipper_mid_left_plate"/>
        <site name="thrust_mid_left" pos="0 0 0" size="0.005" group="4"/>
      </body>
      <body name="flipper_hind_left" childclass="flipper" pos="-0.254 0.15 0">
        <joint name="hip_hind_left"/>
        <inertial pos="-0.08 0 0" mass="0.065" diaginertia="1.36e-5 1.387e-4 1.52e-4"/>
        <geom name="flipper_hind_left_plate"/>
        <site name="thrust_hind_left" pos="0 0 0" size="0.005" group="4"/>
      </body>
      <body name="flipper_front_right" childclass="flipper" pos="0.254 -0.15 0">
        <joint name="hip_front_right"/>
        <inertial pos="-0.08 0 0" mass="0.065" diaginertia="1.36e-5 1.387e-4 1.52e-4"/>
        <geom name="flipper_front_right_plate"/>
        <site name="thrust_front_right" pos="0 0 0" size="0.005" group="4"/>
      </body>
      <body name="flipper_mid_right" childclass="flipper" pos="0 -0.15 0">
        <joint name="hip_mid_right"/>
        <inertial pos="-0.08 0 0" mass="0.065" diaginertia="1.36e-5 1.387e-4 1.52e-4"/>
        <geom name="flipper_mid_right_plate"/>
        <site name="thrust_mid_right" pos="0 0 0" size="0.005" group="4"/>
      </body>
      <body name="flipper_hind_right" childclass="flipper" pos="-0.254 -0.15 0">
        <joint name="hip_hind_right"/>
        <inertial pos="-0.08 0 0" mass="0.065" diaginertia="1.36e-5 1.387e-4 1.52e-4"/>
        <geom name="flipper_hind_right_plate"/>
        <site name="thrust_hind_right" pos="0 0 0" size="0.005" group="4"/>
      </body>
    </body>
  </worldbody>

  <actuator>
    <position name="hip_front_left" class="flipper" joint="hip_front_left"/>
    <position name="hip_mid_left" class="flipper" joint="hip_mid_left"/>
    <position name="hip_hind_left" class="flipper" joint="hip_hind_left"/>
    <position name="hip_front_right" class="flipper" joint="hip_front_right"/>
    <position name="hip_mid_right" class="flipper" joint="hip_mid_right"/>
    <position name="hip_hind_right" class="flipper" joint="hip_hind_right"/>
  </actuator>

  <sensor>
    <framequat name="hull_quat" objtype="site" objname="imu"/>
    <gyro name="hull_gyro" site="imu"/>
    <velocimeter name="hull_velocity" site="imu"/>
  </sensor>

  <keyframe>
    <key name="home" qpos="0 0 -2 1 0 0 0 0 0 0 0 0 0" ctrl="0 0 0 0 0 0"/>
  </keyframe>
</mujoco>
