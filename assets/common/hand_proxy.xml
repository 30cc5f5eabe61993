<!-- The human-hand proxy: a mocap body (moved kinematically by the hand controller) with no collision,
     so it carries items by a weld constraint without shoving other items. Its origin is the palm
     centre; items are held just below it. scene.include_hand_proxy merges this file into a scene's
     root (office and kitchen); scene.compose_scene finds the body by its name "hand_proxy" and gives the
     scene a "hand" carrier. -->
<mujoco model="hand_proxy">
  <asset>
    <material name="skin" rgba="0.93 0.76 0.62 1"/>
  </asset>
  <worldbody>
    <body name="hand_proxy" mocap="true" pos="1.05 0 0.25">
      <geom name="hand_palm" type="box" size="0.045 0.035 0.012" pos="0 0 0.015" contype="0" conaffinity="0" material="skin"/>
      <geom name="hand_forearm" type="capsule" fromto="0.04 0 0.02 0.30 0 0.10" size="0.028" contype="0" conaffinity="0" material="skin"/>
    </body>
  </worldbody>
</mujoco>
