"""Everything that touches MuJoCo, and nothing that decides, and nothing task-specific.

scene (composition of our MJCF with dm_control's Jaco, items, containers), controllers (Cartesian
arm, fingers, hand proxy, placement IK), executor (plans of primitives run in physics, statuses from
the read-back), readback (where items rest), rest (when a body is at rest: one rule for the settle
and the read-back), recorder (frames for the logger), randomization (seeded scene perturbations,
sensing noise and the hand proxy's fumbles). Imports go one way: rest <- readback, scene <-
controllers, readback <- executor; randomization needs only scene. The task scenes (office,
kitchen, goal reaching) are built
beside their domains in cirl_mujoco/domains on top of these.
"""
