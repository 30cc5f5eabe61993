<!-- The shared workspace of the kitchen and goal-reaching scenes: physics options, floor, table, light
     and camera. A task builder (cirl_mujoco/sim/kitchen.py, reach.py) starts from this root, merges its
     own containers or markers into it, and scene.compose_scene attaches the Jaco.
     World frame: the table top is the plane z = 0, the robot base sits at the origin facing +x, the
     human stands across the table at x ~ 1.1. Lengths in metres.
     Floor and table each sit in a static body of their own, holding only collision geoms: a viewer
     that draws a body's visual geoms in place of its collision geoms (rerun-loader-mjcf does) then
     still draws them. Boxes, not planes (that loader skips untextured planes). -->
<mujoco model="workspace">
  <option timestep="0.004" integrator="implicitfast" cone="elliptic"/>

  <visual>
    <headlight ambient="0.35 0.35 0.35" diffuse="0.5 0.5 0.5"/>
    <global offwidth="1280" offheight="720"/>
  </visual>

  <asset>
    <texture name="grid" type="2d" builtin="checker" rgb1="0.82 0.82 0.80" rgb2="0.72 0.72 0.70" width="256" height="256"/>
    <material name="floor" texture="grid" texrepeat="6 6"/>
    <material name="wood" rgba="0.62 0.47 0.33 1"/>
  </asset>

  <worldbody>
    <light name="key" pos="0.4 -0.6 2.2" dir="0 0.3 -1" diffuse="0.6 0.6 0.6" castshadow="false"/>
    <camera name="overview" pos="1.9 -1.4 1.5" xyaxes="0.6 0.8 0 -0.38 0.28 0.88"/>
    <body name="floor">
      <geom name="floor" type="box" pos="0 0 -0.76" size="3 3 0.01" material="floor"/>
    </body>
    <body name="table">
      <geom name="table_top" type="box" pos="0.45 0 -0.02" size="0.70 0.65 0.02" material="wood"/>
    </body>
  </worldbody>
</mujoco>
