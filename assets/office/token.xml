<!-- One single-unit item made by the human (a paperclip or a staple): a 3 x 3 x 1.6 cm box of 10 g,
     carried by the hand proxy. The office scene attaches one copy per stocked token on a free joint
     and colours it by kind. -->
<mujoco model="token">
  <worldbody>
    <geom name="shell" type="box" size="0.015 0.015 0.008" mass="0.01" rgba="0.6 0.6 0.6 1"/>
  </worldbody>
</mujoco>
