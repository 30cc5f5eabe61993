<!-- One single-unit item made by the human (a paperclip or a staple): a small box. scene.py attaches one
     copy per stocked token on a free joint and sets its colour by kind. -->
<mujoco model="token">
  <worldbody>
    <geom name="shell" type="box" size="0.015 0.015 0.008" mass="0.01" condim="3" friction="0.9 0.005 0.0001" rgba="0.6 0.6 0.6 1"/>
  </worldbody>
</mujoco>
