<!-- The human-hand proxy: a mocap body moved kinematically by the hand controller. It stands in for
     a person, so it keeps a kinematic attachment (a weld to the item it carries, switched on by the
     executor), but it collides: its palm and forearm push whatever they touch, and what it lets go
     of falls and settles under physics. Its origin is the palm centre; a carried item hangs a few
     millimetres below the palm, clear of it. scene.include_hand_proxy merges this file into a
     scene's root (office and kitchen); scene.compose_scene finds the body by its name "hand_proxy". -->
<mujoco model="hand_proxy">
  <asset>
    <material name="skin" rgba="0.93 0.76 0.62 1"/>
  </asset>
  <worldbody>
    <body name="hand_proxy" mocap="true" pos="1.05 0 0.25">
      <geom name="hand_palm" type="box" size="0.045 0.035 0.012" pos="0 0 0.015" material="skin"/>
      <geom name="hand_forearm" type="capsule" fromto="0.06 0 0.045 0.30 0 0.12" size="0.025" material="skin"/>
    </body>
  </worldbody>
</mujoco>
