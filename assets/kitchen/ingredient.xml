<!-- One unit of one ingredient: a 3.6 x 3.6 x 3 cm box of 40 g, sized for the Jaco hand's fingers
     (docs/physics.md) and for the hand proxy. The kitchen scene attaches one copy per stocked unit
     on a free joint, names it "<ingredient>_<unit>", colours it by ingredient and gives it the item
     contact settings (scene.compose_scene). A single colliding geom, so viewers draw it as it
     collides. -->
<mujoco model="ingredient">
  <worldbody>
    <geom name="shell" type="box" size="0.018 0.018 0.015" mass="0.04" rgba="0.6 0.6 0.6 1"/>
  </worldbody>
</mujoco>
