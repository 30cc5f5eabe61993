<!-- One unit of one ingredient: a 3.2 x 3.2 x 1.6 cm box, 10 g. cirl_mujoco/sim/kitchen.py attaches one
     copy per stocked unit on a free joint, names it "<ingredient>_<unit>" and colours it by
     ingredient. A single colliding geom, so viewers draw it as it collides. -->
<mujoco model="ingredient">
  <worldbody>
    <geom name="shell" type="box" size="0.016 0.016 0.008" mass="0.01" condim="3" friction="0.9 0.005 0.0001" rgba="0.6 0.6 0.6 1"/>
  </worldbody>
</mujoco>
