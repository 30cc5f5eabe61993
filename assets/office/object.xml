<!-- One of R's items in the mixed object set (scene.objects = "mixed", sim/objects.py): the office
     scene replaces the shell's type and size by the drawn box, cylinder or sphere and scales its
     mass to the drawn one (scene.compose_scene). "shell_visual" is a visual copy of the shell, as in
     crate.xml, for viewers that draw visual geoms only. -->
<mujoco model="object">
  <worldbody>
    <geom name="shell" type="box" size="0.02 0.02 0.02" mass="0.1" rgba="0.6 0.6 0.6 1"/>
    <geom name="shell_visual" type="box" size="0.02 0.02 0.02" contype="0" conaffinity="0" mass="0" rgba="0.6 0.6 0.6 1"/>
  </worldbody>
</mujoco>
