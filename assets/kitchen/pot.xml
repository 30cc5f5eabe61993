<!-- The ChefWorld pot: a square steel pot, 18 x 18 cm inside, rim 5 cm above the table, two handles,
     2 kg. A free body: a push moves it, and the read-back follows it. Only the floor touches the
     table (the walls and handles stand 1 mm above it). The kitchen scene merges it into its root and
     moves the body to the configured (and randomised) pose; the counting region is read from the
     floor geom "pot_floor" at every read, the rim height from the walls. Every geom collides (see
     common/workspace.xml for why there are no visual-only geoms in a colliding body). -->
<mujoco model="pot">
  <asset>
    <material name="pot_steel" rgba="0.58 0.60 0.64 1"/>
    <material name="pot_inside" rgba="0.30 0.31 0.34 1"/>
    <material name="pot_handle" rgba="0.15 0.15 0.15 1"/>
  </asset>

  <default>
    <default class="pot">
      <geom type="box" condim="3" friction="0.8 0.005 0.0001" material="pot_steel"/>
    </default>
  </default>

  <worldbody>
    <body name="pot" pos="0.58 0 0">
      <freejoint/>
      <geom name="pot_floor" class="pot" pos="0 0 0.0025" size="0.09 0.09 0.0025" mass="1.0" material="pot_inside"/>
      <geom name="pot_wall_px" class="pot" pos="0.095 0 0.0255" size="0.005 0.1 0.0245" mass="0.2"/>
      <geom name="pot_wall_nx" class="pot" pos="-0.095 0 0.0255" size="0.005 0.1 0.0245" mass="0.2"/>
      <geom name="pot_wall_py" class="pot" pos="0 0.095 0.0255" size="0.09 0.005 0.0245" mass="0.2"/>
      <geom name="pot_wall_ny" class="pot" pos="0 -0.095 0.0255" size="0.09 0.005 0.0245" mass="0.2"/>
      <geom name="pot_handle_py" class="pot" pos="0 0.125 0.04" size="0.03 0.025 0.006" mass="0.1" material="pot_handle"/>
      <geom name="pot_handle_ny" class="pot" pos="0 -0.125 0.04" size="0.03 0.025 0.006" mass="0.1" material="pot_handle"/>
    </body>
  </worldbody>
</mujoco>
