<!-- Office-supply workspace: floor, table, the two trays, stock pads, lights and camera. This is the
     root model of the scene: cirl_mujoco/sim/scene.py loads it, merges in the
     human-hand proxy (common/hand_proxy.xml, shared with the kitchen) and attaches the Jaco arm (from
     the installed dm_control package) and one item model per stocked item.
     World frame: the table top is the plane z = 0, the robot base sits at the origin and faces +x,
     the human stands across the table at x ~ 1.1. Lengths in metres. -->
<mujoco model="office">
  <option timestep="0.004" integrator="implicitfast" cone="elliptic"/>

  <visual>
    <headlight ambient="0.35 0.35 0.35" diffuse="0.5 0.5 0.5"/>
    <global offwidth="1280" offheight="720"/>
  </visual>

  <asset>
    <texture name="grid" type="2d" builtin="checker" rgb1="0.82 0.82 0.80" rgb2="0.72 0.72 0.70" width="256" height="256"/>
    <material name="floor" texture="grid" texrepeat="6 6"/>
    <material name="wood" rgba="0.62 0.47 0.33 1"/>
    <material name="paperclip_tray" rgba="0.25 0.45 0.85 1"/>
    <material name="staple_tray" rgba="0.85 0.30 0.25 1"/>
    <material name="stock_pad" rgba="0.35 0.35 0.35 0.35"/>
  </asset>

  <default>
    <default class="tray">
      <geom type="box" condim="3" friction="0.8 0.005 0.0001"/>
    </default>
    <default class="pad">
      <geom type="box" contype="0" conaffinity="0" group="1" material="stock_pad"/>
    </default>
  </default>

  <worldbody>
    <light name="key" pos="0.4 -0.6 2.2" dir="0 0.3 -1" diffuse="0.6 0.6 0.6" castshadow="false"/>
    <camera name="overview" pos="1.9 -1.4 1.5" xyaxes="0.6 0.8 0 -0.38 0.28 0.88"/>
    <!-- Floor and table in static bodies of their own (collision geoms only), apart from the
         world body's visual-only stock pads: a viewer that draws a body's visual geoms in place of
         its collision geoms (rerun-loader-mjcf does) then still draws them. -->
    <body name="floor">
      <geom name="floor" type="plane" pos="0 0 -0.75" size="3 3 0.1" material="floor"/>
    </body>
    <body name="table">
      <geom name="table_top" type="box" pos="0.45 0 -0.02" size="0.70 0.65 0.02" material="wood"/>
    </body>

    <!-- Trays: free bodies (a push moves them, and the read-back follows them), 1.2 kg each. The
         floor geom spans exactly the inner area (30 cm x 30 cm) and is the only geom touching the
         table; the walls stand outside that area, 1 mm above the table. The domain moves each
         body to its configured (and randomised) pose; the counting region is read from the floor
         geom's pose at every read. -->
    <body name="paperclip_tray" pos="0.50 -0.21 0">
      <freejoint/>
      <geom name="paperclip_tray_floor" class="tray" pos="0 0 0.0025" size="0.15 0.15 0.0025" mass="0.8" material="paperclip_tray"/>
      <geom name="paperclip_tray_wall_px" class="tray" pos="0.155 0 0.0185" size="0.005 0.16 0.0175" mass="0.1" material="paperclip_tray"/>
      <geom name="paperclip_tray_wall_nx" class="tray" pos="-0.155 0 0.0185" size="0.005 0.16 0.0175" mass="0.1" material="paperclip_tray"/>
      <geom name="paperclip_tray_wall_py" class="tray" pos="0 0.155 0.0185" size="0.15 0.005 0.0175" mass="0.1" material="paperclip_tray"/>
      <geom name="paperclip_tray_wall_ny" class="tray" pos="0 -0.155 0.0185" size="0.15 0.005 0.0175" mass="0.1" material="paperclip_tray"/>
    </body>
    <body name="staple_tray" pos="0.50 0.21 0">
      <freejoint/>
      <geom name="staple_tray_floor" class="tray" pos="0 0 0.0025" size="0.15 0.15 0.0025" mass="0.8" material="staple_tray"/>
      <geom name="staple_tray_wall_px" class="tray" pos="0.155 0 0.0185" size="0.005 0.16 0.0175" mass="0.1" material="staple_tray"/>
      <geom name="staple_tray_wall_nx" class="tray" pos="-0.155 0 0.0185" size="0.005 0.16 0.0175" mass="0.1" material="staple_tray"/>
      <geom name="staple_tray_wall_py" class="tray" pos="0 0.155 0.0185" size="0.15 0.005 0.0175" mass="0.1" material="staple_tray"/>
      <geom name="staple_tray_wall_ny" class="tray" pos="0 -0.155 0.0185" size="0.15 0.005 0.0175" mass="0.1" material="staple_tray"/>
    </body>

    <!-- Stock pads: visual markers only (no collision) under the robot's crates and the human's tokens. -->
    <geom name="robot_paperclip_stock" class="pad" pos="0.18 -0.47 0.0005" size="0.13 0.06 0.0005"/>
    <geom name="robot_staple_stock" class="pad" pos="0.18 0.47 0.0005" size="0.13 0.06 0.0005"/>
    <geom name="human_paperclip_stock" class="pad" pos="0.90 -0.21 0.0005" size="0.04 0.10 0.0005"/>
    <geom name="human_staple_stock" class="pad" pos="0.90 0.21 0.0005" size="0.04 0.10 0.0005"/>

  </worldbody>
</mujoco>
