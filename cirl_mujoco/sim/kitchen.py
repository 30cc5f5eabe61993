"""The physical ChefWorld kitchen (issue 4): ingredient bins, a pot, the Jaco for R, the hand proxy for H.

Layout (all in the config, see `default_kitchen_config`): one bin per ingredient kind in a row along y
between the robot and the pot, each stocked with `units_per_bin` single-unit items lying flat in a
grid (real free bodies, named "<ingredient>_<unit>"); the pot (assets/kitchen/pot.xml) behind them,
towards the human. Either agent may take any unit. An abstract "add ingredient i" is one
pick-and-place: the carrier (arm for R, hand proxy for H) lifts the first unit still in bin i to the
carry height, moves over the pot slot with the fewest items near it, lowers to just above the rim,
lets go (the unit drops a few centimetres into the pot), and goes home; then everything settles.
Waiting is `wait_plan` (only settles) or simply no plan.

The pot's contents are read from physics only: `pot_contents` counts, per ingredient, the items whose
origin lies in the pot region (the pot's inner floor area extended 15 cm up). A unit that misses the
pot, bounces out or is knocked out of its bin shows there and in the executor's status ("dropped").
Nothing here is random: the same config gives the same scene and, run through the executor, the same
physics, bit for bit.
"""

from __future__ import annotations

import copy
import math
from dataclasses import dataclass

import mujoco
import numpy as np

from cirl_mujoco.sim.abstraction import region_of
from cirl_mujoco.sim.executor import (
    MoveArmHome,
    MoveHand,
    Plan,
    PlanError,
    Primitive,
    Settle,
    pick_and_place,
)
from cirl_mujoco.sim.scene import (
    Item,
    ItemSpec,
    Region,
    Scene,
    common_config,
    compose_scene,
    floor_region,
    include_hand_proxy,
    jaco_layout,
    load_root,
)

MIN_INGREDIENTS, MAX_INGREDIENTS = 2, 7
ACTORS = {"human": "hand", "robot": "arm"}
POT = "pot"
# Default ingredient names and colours, in ingredient-index order.
INGREDIENTS = (
    ("tomato", (0.86, 0.18, 0.14, 1.0)),
    ("carrot", (0.96, 0.55, 0.10, 1.0)),
    ("corn", (0.96, 0.86, 0.22, 1.0)),
    ("pea", (0.30, 0.72, 0.25, 1.0)),
    ("blueberry", (0.25, 0.40, 0.85, 1.0)),
    ("eggplant", (0.47, 0.24, 0.58, 1.0)),
    ("mushroom", (0.62, 0.47, 0.33, 1.0)),
)
_TEMPLATE = "kitchen/ingredient.xml"
_FLOOR, _WALL, _WALL_HEIGHT, _MARGIN = 0.005, 0.005, 0.02, 0.004


def default_kitchen_config(num_ingredients: int = 4, units_per_bin: int = 6) -> dict:
    """Every tunable of the kitchen, as plain TOML-friendly data.

    Sections as in scene.default_scene_config (physics, ik, arm, hand, grasp, executor shared), plus:
    layout: arm base and home pose, hand home, `ingredients` (names, one per kind, index order),
      `units_per_bin`, `bins` (x, y centre of each ingredient's bin), `bin_columns` (units per row of
      a bin, along y), `item_pitch` (spacing of units in a bin), `pot_xy` (pot centre);
    plan: `carry_height` (pinch-site / palm height while carrying), `arm_clearance` /
      `hand_clearance` (grasp point above an item's top), `rim_clearance` (how far above the pot
      rim the carried unit's bottom is let go), `stack_gap` (gap above an item already under the
      slot), `pot_slots` (drop points relative to the pot centre, in preference order),
      `slot_radius` (an item origin this close, in x-y, occupies a slot).
    Units per bin: an episode of horizon h adds at most h units in all, so units_per_bin >= h is
    always enough.
    """
    if not MIN_INGREDIENTS <= num_ingredients <= MAX_INGREDIENTS:
        raise ValueError(f"num_ingredients must be {MIN_INGREDIENTS} to {MAX_INGREDIENTS}, got {num_ingredients}")
    if units_per_bin < 1:
        raise ValueError(f"units_per_bin must be >= 1, got {units_per_bin}")
    pitch_y = 0.11
    config = common_config()
    # Up to 7 x units_per_bin resting units: with sleeping on, those at rest cost almost nothing
    # (measured ~6x faster add actions with 7 bins of 6 units, same statuses and contents).
    config["physics"]["sleep"] = True
    config["layout"] = {
        # The home pose is well above the bins (the hand passes below it at carry_height).
        **jaco_layout(),
        "hand_home": [1.05, 0.0, 0.25],
        "ingredients": [name for name, _ in INGREDIENTS[:num_ingredients]],
        "units_per_bin": units_per_bin,
        "bins": [[0.34, round((i - (num_ingredients - 1) / 2) * pitch_y, 6)] for i in range(num_ingredients)],
        "bin_columns": 2,
        "item_pitch": 0.04,
        "pot_xy": [0.64, 0.0],
    }
    config["plan"] = {
        "carry_height": 0.14,
        "arm_clearance": 0.008,
        "hand_clearance": 0.004,
        "rim_clearance": 0.012,
        "stack_gap": 0.006,
        # Centre, edge middles, then corners, 4.5 cm apart: each slot keeps a falling unit clear of
        # the walls, and the open Jaco fingers (about 6 cm from the pinch site) stay above the rim.
        "pot_slots": [
            [0.0, 0.0],
            [-0.045, 0.0],
            [0.045, 0.0],
            [0.0, -0.045],
            [0.0, 0.045],
            [-0.045, -0.045],
            [-0.045, 0.045],
            [0.045, -0.045],
            [0.045, 0.045],
        ],
        "slot_radius": 0.025,
    }
    return config


@dataclass(frozen=True)
class KitchenInfo:
    """Kitchen handles (Scene.extra): ingredient names in index order, the region key of each
    ingredient's bin, the pot's region key and rim height (m), and the stocked units per bin."""

    ingredient_names: tuple[str, ...]
    bins: tuple[str, ...]
    pot: str
    rim_z: float
    units_per_bin: int

    @property
    def num_ingredients(self) -> int:
        return len(self.ingredient_names)


def _rgba(index: int, scale: float = 1.0) -> list[float]:
    r, g, b, a = INGREDIENTS[index % len(INGREDIENTS)][1]
    return [r * scale, g * scale, b * scale, a]


def _bin_shape(layout: dict) -> tuple[int, int, float]:
    columns = int(layout["bin_columns"])
    rows = math.ceil(int(layout["units_per_bin"]) / columns)
    return rows, columns, float(layout["item_pitch"])


def _add_bin(root, index: int, xy: list[float], layout: dict) -> None:
    """Bin `index`: a floor spanning the unit grid (plus a small margin) and four low walls outside it."""
    rows, columns, pitch = _bin_shape(layout)
    hx, hy = rows * pitch / 2 + _MARGIN, columns * pitch / 2 + _MARGIN
    name = f"bin_{index}"
    root.asset.add("material", name=name, rgba=_rgba(index, 0.55))
    body = root.worldbody.add("body", name=name, pos=[xy[0], xy[1], 0.0])
    common = {"type": "box", "material": name, "condim": 3, "friction": [0.8, 0.005, 0.0001]}
    body.add("geom", name=f"{name}_floor", pos=[0, 0, _FLOOR / 2], size=[hx, hy, _FLOOR / 2], **common)
    zc, hz = _WALL_HEIGHT / 2, _WALL_HEIGHT / 2
    body.add("geom", name=f"{name}_wall_px", pos=[hx + _WALL / 2, 0, zc], size=[_WALL / 2, hy + _WALL, hz], **common)
    body.add("geom", name=f"{name}_wall_nx", pos=[-hx - _WALL / 2, 0, zc], size=[_WALL / 2, hy + _WALL, hz], **common)
    body.add("geom", name=f"{name}_wall_py", pos=[0, hy + _WALL / 2, zc], size=[hx, _WALL / 2, hz], **common)
    body.add("geom", name=f"{name}_wall_ny", pos=[0, -hy - _WALL / 2, zc], size=[hx, _WALL / 2, hz], **common)


def _check(layout: dict) -> None:
    names = layout["ingredients"]
    n = len(names)
    if not MIN_INGREDIENTS <= n <= MAX_INGREDIENTS:
        raise ValueError(f"the kitchen needs {MIN_INGREDIENTS} to {MAX_INGREDIENTS} ingredients, got {n}")
    if len(set(names)) != n or any(not str(name).isidentifier() for name in names):
        raise ValueError(f"ingredient names must be distinct identifiers, got {names}")
    if len(layout["bins"]) != n:
        raise ValueError(f"layout.bins: one bin per ingredient expected, got {len(layout['bins'])} for {n}")
    if not isinstance(layout["units_per_bin"], int) or layout["units_per_bin"] < 1:
        raise ValueError(f"layout.units_per_bin must be a positive integer, got {layout['units_per_bin']}")


def build_kitchen_scene(config: dict | None = None) -> Scene:
    """Compose, compile and reset the kitchen (default: default_kitchen_config()). Scene.kind is
    "kitchen", Scene.extra a KitchenInfo, Scene.regions holds "pot" and "bin_<i>" per ingredient.
    A missing asset raises cirl_mujoco.paths.MissingAssetError."""
    config = copy.deepcopy(default_kitchen_config() if config is None else config)
    layout = config["layout"]
    _check(layout)
    names = tuple(layout["ingredients"])
    rows, columns, pitch = _bin_shape(layout)

    root = load_root("common/workspace.xml")
    root.model = "kitchen"
    root.include_copy(load_root("kitchen/pot.xml"))
    root.find("body", POT).pos = [layout["pot_xy"][0], layout["pot_xy"][1], 0.0]
    include_hand_proxy(root)
    for i, xy in enumerate(layout["bins"]):
        _add_bin(root, i, xy, layout)

    items = []
    for i, (name, xy) in enumerate(zip(names, layout["bins"], strict=True)):
        for unit in range(layout["units_per_bin"]):
            r, c = divmod(unit, columns)
            items.append(
                ItemSpec(
                    name=f"{name}_{unit}",
                    kind=name,
                    units=1,
                    owner="shared",
                    template=_TEMPLATE,
                    rgba=tuple(_rgba(i)),
                    xy=(xy[0] + (r - (rows - 1) / 2) * pitch, xy[1] + (c - (columns - 1) / 2) * pitch),
                    base_z=_FLOOR,
                )
            )

    def regions(model: mujoco.MjModel, data: mujoco.MjData) -> dict[str, Region]:
        found = {POT: floor_region(model, data, "pot_floor", POT)}
        for i in range(len(names)):
            found[f"bin_{i}"] = floor_region(model, data, f"bin_{i}_floor", f"bin_{i}")
        return found

    def info(model: mujoco.MjModel, data: mujoco.MjData) -> KitchenInfo:
        pot = model.body(POT).id
        geoms = [g for g in range(model.ngeom) if model.geom_bodyid[g] == pot and "wall" in model.geom(g).name]
        rim = max(float(data.geom_xpos[g][2] + model.geom_size[g][2]) for g in geoms)
        return KitchenInfo(names, tuple(f"bin_{i}" for i in range(len(names))), POT, rim, layout["units_per_bin"])

    return compose_scene(root, config, items, regions, kind="kitchen", extra=info)


def _info(scene: Scene) -> KitchenInfo:
    if scene.kind != "kitchen":
        raise ValueError(f"expected a kitchen scene, got the {scene.kind} scene")
    return scene.extra


def ingredient_index(scene: Scene, item: Item) -> int:
    return _info(scene).ingredient_names.index(item.kind)


def stock(scene: Scene, ingredient: int) -> list[Item]:
    """The units of `ingredient` still lying in its bin, in stock order."""
    info = _info(scene)
    name, key = info.ingredient_names[ingredient], info.bins[ingredient]
    return [it for it in scene.items if it.kind == name and region_of(scene, it) == key]


def pot_contents(scene: Scene) -> np.ndarray:
    """Units per ingredient (int64 [num_ingredients], index order) whose origin lies in the pot region,
    read from the present physics state."""
    info = _info(scene)
    region = scene.regions[info.pot]
    counts = np.zeros(info.num_ingredients, dtype=np.int64)
    for item in scene.items:
        if region.contains(scene.data.xpos[item.body_id]):
            counts[info.ingredient_names.index(item.kind)] += item.units
    return counts


def pot_contents_series(scene: Scene, xpos: np.ndarray) -> np.ndarray:
    """pot_contents over recorded frames: xpos (F, nbody, 3) as FrameRecorder gives it -> (F, n) int64."""
    info = _info(scene)
    region = scene.regions[info.pot]
    counts = np.zeros((len(xpos), info.num_ingredients), dtype=np.int64)
    for item in scene.items:
        counts[:, info.ingredient_names.index(item.kind)] += region.contains_many(xpos[:, item.body_id]) * item.units
    return counts


def _slot(scene: Scene, moving: Item) -> tuple[np.ndarray, float]:
    """The pot slot (world x, y) with the fewest item origins within slot_radius (first in the
    configured order on ties), and the height of the highest item top within it (or the pot floor)."""
    cfg = scene.config["plan"]
    region = scene.regions[_info(scene).pot]
    centre = region.centre[:2]
    floor = region.lo[2] + 0.005
    in_pot = [scene.item_pos(it) for it in scene.items if it is not moving and region.contains(scene.item_pos(it))]
    best, best_count, best_top = None, None, floor
    for offset in cfg["pot_slots"]:
        xy = centre + np.asarray(offset, dtype=float)
        near = [p for p in in_pot if np.linalg.norm(p[:2] - xy) < cfg["slot_radius"]]
        if best_count is None or len(near) < best_count:
            best, best_count = xy, len(near)
            best_top = max([floor] + [p[2] + moving.half_height for p in near])
    return best, best_top


def add_plan(scene: Scene, actor: str, ingredient: int) -> Plan:
    """`actor` ("human": the hand proxy, "robot": the Jaco) puts one unit of `ingredient` (index) from
    its bin into the pot, then goes home; the plan ends with a settle. Plan.targets says the unit
    must end in the pot. PlanError when the bin is empty; ValueError for an unknown actor or index."""
    info = _info(scene)
    if actor not in ACTORS:
        raise ValueError(f"actor must be one of {tuple(ACTORS)}, got {actor!r}")
    if not 0 <= ingredient < info.num_ingredients:
        raise ValueError(f"ingredient must be in [0, {info.num_ingredients}), got {ingredient}")
    units = stock(scene, ingredient)
    if not units:
        raise PlanError(f"the {info.ingredient_names[ingredient]} bin is empty")
    item, carrier, cfg = units[0], ACTORS[actor], scene.config["plan"]
    clearance = cfg["arm_clearance" if carrier == "arm" else "hand_clearance"]
    grasp = scene.item_pos(item) + np.array([0.0, 0.0, item.half_height + clearance])
    slot, top = _slot(scene, item)
    bottom = max(info.rim_z + cfg["rim_clearance"], top + cfg["stack_gap"])
    place = np.array([slot[0], slot[1], bottom + 2 * item.half_height + clearance])
    steps: list[Primitive] = pick_and_place(carrier, item.name, grasp, place, transit_z=cfg["carry_height"])
    if carrier == "arm":
        steps.append(MoveArmHome())
    else:
        home = scene.hand_home
        steps.append(MoveHand((float(home[0]), float(home[1]), float(home[2]))))
    steps.append(Settle())
    return Plan(actor=actor, steps=tuple(steps), targets={item.name: info.pot})


def wait_plan(scene: Scene, actor: str) -> Plan:
    """Waiting: nothing moves; the plan only lets the scene settle (at least executor.settle_time)."""
    _info(scene)
    if actor not in ACTORS:
        raise ValueError(f"actor must be one of {tuple(ACTORS)}, got {actor!r}")
    return Plan(actor=actor, steps=(Settle(),))


WAIT = 0


def action_plan(scene: Scene, actor: str, action: int) -> Plan:
    """The plan of a ChefWorld action index (chef_world_game's numbering): 0 waits, 1 + i adds one
    unit of ingredient i."""
    if action == WAIT:
        return wait_plan(scene, actor)
    return add_plan(scene, actor, int(action) - 1)
