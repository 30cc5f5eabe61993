"""Everything that touches MuJoCo, and nothing that decides: scene, controllers, executor, abstraction."""
