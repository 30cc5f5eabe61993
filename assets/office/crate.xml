<!-- A crate of many units made by the robot (its stated unit count lives in the scene config, not here):
     a 4 x 4 x 4 cm box of 150 g, sized for the Jaco hand's fingers (docs/physics.md), with a
     lighter lid so its orientation is visible. The office scene attaches one copy per crate on a
     free joint, colours it by kind (every geom whose name starts with "shell") and gives its
     colliding geom the item contact settings (scene.compose_scene). -->
<mujoco model="crate">
  <worldbody>
    <geom name="shell" type="box" size="0.02 0.02 0.02" mass="0.15" rgba="0.6 0.6 0.6 1"/>
    <!-- A visual copy of the shell: a viewer that draws a body's visual geoms in place of its collision
         geoms (rerun-loader-mjcf does) then shows the crate, not only its lid. No mass, no contacts. -->
    <geom name="shell_visual" type="box" size="0.02 0.02 0.02" contype="0" conaffinity="0" mass="0" rgba="0.6 0.6 0.6 1"/>
    <geom name="lid" type="box" pos="0 0 0.0205" size="0.017 0.017 0.0005" contype="0" conaffinity="0" mass="0" rgba="0.95 0.95 0.95 1"/>
  </worldbody>
</mujoco>
