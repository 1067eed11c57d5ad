<mujoco model="aqua scene">
  <!-- The Aqua robot in a plain 12 x 12 x 4 m tank, water surface at z = 0. For viewing and tests. -->
  <include file="aqua.xml"/>

  <statistic center="0 0 -2" extent="2.5"/>

  <visual>
    <headlight diffuse="0.5 0.55 0.6" ambient="0.25 0.3 0.35" specular="0 0 0"/>
    <rgba haze="0.1 0.35 0.45 1" fog="0.1 0.35 0.45 1"/>
    <map fogstart="1.5" fogend="5"/>
    <global azimuth="140" elevation="-15" offwidth="640" offheight="512"/>
    <quality shadowsize="2048"/>
  </visual>

  <asset>
    <texture name="tiles" type="2d" builtin="checker" rgb1="0.55 0.75 0.8" rgb2="0.42 0.62 0.7"
      width="512" height="512" mark="edge" markrgb="0.3 0.45 0.5"/>
    <material name="tiles" texture="tiles" texrepeat="12 12" reflectance="0.05"/>
    <material name="wall" rgba="0.45 0.65 0.72 1"/>
  </asset>

  <worldbody>
    <light name="sun" pos="0 0 6" dir="0 0 -1" directional="true" diffuse="0.7 0.75 0.8" castshadow="true"/>
    <geom name="floor" type="plane" pos="0 0 -4" size="6 6 0.05" material="tiles"/>
    <geom name="wall_north" type="box" pos="6 0 -2" size="0.05 6 2" material="wall"/>
    <geom name="wall_south" type="box" pos="-6 0 -2" size="0.05 6 2" material="wall"/>
    <geom name="wall_east" type="box" pos="0 -6 -2" size="6 0.05 2" material="wall"/>
    <geom name="wall_west" type="box" pos="0 6 -2" size="6 0.05 2" material="wall"/>
    <camera name="tank_view" pos="3 -2.5 -1.2" xyaxes="0.64 0.77 0 -0.15 0.12 0.98" fovy="50"/>
  </worldbody>
</mujoco>
