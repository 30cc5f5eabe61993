"""Range checks of a physical scene's config (the spec's `scene` table, after every override).

The type of every key is checked by the spec loader against the defaults; this checks that the
values make a simulation that can run: a positive, sane timestep and control period, an installed
QP solver and a known cone name, positive speeds and gains, item properties physics accepts, a valid randomization
table. Each failure names the dotted key, so `--set scene.physics.timestep=-1` is one clear line.
"""

from __future__ import annotations

import importlib.util
import math

from cirl_mujoco.domains.spec import require
from cirl_mujoco.sim.objects import OBJECT_SETS
from cirl_mujoco.sim.randomization import check_randomization
from cirl_mujoco.sim.rest import MIN_WINDOW
from cirl_mujoco.sim.scene import CONES, CONTROLLERS, DEFAULT_IK_SOLVER

# MuJoCo timesteps a scene may use: above 5 ms the Jaco's stiff contacts (solref 0.01) go unstable,
# below 0.1 ms an episode needs over 40 times the default's physics steps.
TIMESTEP_RANGE = (1e-4, 5e-3)


def _positive(value) -> bool:
    return isinstance(value, (int, float)) and math.isfinite(value) and value > 0


def _default_solver_installed(solver: str) -> bool:
    """Whether `solver` is the default IK solver (daqp, a dependency through mink's qpsolvers) and
    its module is there, found without importing it or qpsolvers."""
    return solver == DEFAULT_IK_SOLVER and importlib.util.find_spec(DEFAULT_IK_SOLVER) is not None


def check_scene(scene: dict, where: str) -> None:
    controller = scene["controller"]
    require(controller in CONTROLLERS, where, "scene.controller",
            f"must be one of {', '.join(CONTROLLERS)}, got '{controller}'")
    physics = scene["physics"]
    low, high = TIMESTEP_RANGE
    step = physics["timestep"]
    require(low <= step <= high, where, "scene.physics.timestep", f"must lie in [{low:g}, {high:g}] s, got {step!r}")
    period = physics["control_period"]
    require(
        step <= period <= 1.0, where, "scene.physics.control_period",
        f"must lie in [timestep, 1] s = [{step:g}, 1], got {period!r}",
    )
    cone = physics["cone"]
    require(cone in CONES, where, "scene.physics.cone", f"must be one of {', '.join(CONES)}, got '{cone}'")
    require(_positive(physics["impratio"]), where, "scene.physics.impratio", f"must be > 0, got {physics['impratio']}")
    require(
        0 <= physics["noslip_iterations"] <= 1000, where, "scene.physics.noslip_iterations",
        f"must be in [0, 1000], got {physics['noslip_iterations']}",
    )
    require(
        0 <= physics["settle_at_build"] <= 60 and math.isfinite(physics["settle_at_build"]), where,
        "scene.physics.settle_at_build", f"must be in [0, 60] s, got {physics['settle_at_build']}",
    )
    ik = scene["ik"]
    if not _default_solver_installed(ik["solver"]):
        import qpsolvers  # half a second of imports, so only for a solver other than the default

        solvers = qpsolvers.available_solvers
        message = f"must be an installed QP solver ({', '.join(solvers)}), got '{ik['solver']}'"
        require(ik["solver"] in solvers, where, "scene.ik.solver", message)
    iters = ik["max_iters"]
    require(1 <= iters <= 10_000, where, "scene.ik.max_iters", f"must be in [1, 10000], got {iters}")
    for key in ("tolerance", "damping"):
        require(_positive(ik[key]), where, f"scene.ik.{key}", f"must be > 0, got {ik[key]}")
    for section in ("arm", "fingers", "hand", "grasp", "executor", "readback"):
        for key, value in scene.get(section, {}).items():
            if isinstance(value, bool) or not isinstance(value, (int, float)):
                continue
            if key in ("open",):
                ok = math.isfinite(value) and value < 0
                require(ok, where, f"scene.{section}.{key}", f"must be < 0, got {value}")
            elif key == "record_every":
                require(0 <= value <= 10_000, where, f"scene.{section}.{key}", f"must be in [0, 10000], got {value}")
            elif key == "min_finger_contacts":
                require(1 <= value <= 6, where, f"scene.{section}.{key}", f"must be in [1, 6], got {value}")
            else:
                require(_positive(value), where, f"scene.{section}.{key}", f"must be > 0 and finite, got {value}")
    human = scene.get("human")
    if human is not None:
        rate = human["fumble_rate"]
        require(
            isinstance(rate, (int, float)) and 0 <= rate <= 1, where, "scene.human.fumble_rate",
            f"must lie in [0, 1], got {rate}",
        )
    readback = scene.get("readback")
    if readback is not None:
        window = readback["rest_window"]
        require(
            MIN_WINDOW <= window <= 1.0, where, "scene.readback.rest_window",
            f"must lie in [{MIN_WINDOW}, 1] s (shorter windows alias with contact vibration), got {window}",
        )
        tilt = readback["upright_tilt_deg"]
        require(0 < tilt < 90, where, "scene.readback.upright_tilt_deg", f"must lie in (0, 90) degrees, got {tilt}")
    if "objects" in scene:
        chosen = scene["objects"]
        message = f"must be one of {', '.join(OBJECT_SETS)}, got '{chosen}'"
        require(chosen in OBJECT_SETS, where, "scene.objects", message)
    items = scene.get("items")
    if items is None:
        return
    require(
        _positive(items["friction"]) and items["friction"] <= 10, where, "scene.items.friction",
        f"must be in (0, 10], got {items['friction']}",
    )
    require(
        _positive(items["mass_scale"]) and items["mass_scale"] <= 1e4, where, "scene.items.mass_scale",
        f"must be in (0, 10000], got {items['mass_scale']}",
    )
    if "randomization" in scene:
        problem = check_randomization(scene["randomization"])
        require(problem is None, where, "scene.randomization", problem or "")
