"""Everything that touches MuJoCo, and nothing that decides, and nothing task-specific.

scene (composition of our MJCF with dm_control's Jaco, items, containers), controllers (Cartesian
arm, fingers, hand proxy, placement IK), executor (plans of primitives run in physics, statuses from
the read-back), readback (where items rest), recorder (frames for the logger), randomization (seeded
scene perturbations and sensing noise). Imports go one way: scene <- controllers, readback <-
executor; randomization needs only scene. The task scenes (office, kitchen, goal reaching) are built
beside their domains in cirl_mujoco/domains on top of these.
"""
