"""Everything that touches MuJoCo, and nothing that decides: scene, controllers, executor, abstraction.

Scenes, all composed by scene.compose_scene on the same Jaco, controllers and executor: the office
(scene.build_scene, office.py plans), the ChefWorld kitchen (kitchen.py) and goal reaching (reach.py;
reach_executor.py adapts it to the navigation game's PathExecutor). timing.py prints wall-clock figures.
"""
