"""The physical ChefWorld kitchen: ingredient bins, a pot, the Jaco for R, the hand proxy for H.

Layout (all in the config, see `default_kitchen_config`): one bin per ingredient, side by side along
y, each a board holding a row of `units_per_bin` single-unit items along x (real free
bodies, named "<ingredient>_<unit>"); the pot beyond them, towards the human. Bins and pot are free
bodies. Either agent may take any unit. An abstract "add ingredient i" is one pick and one place:
the carrier (the Jaco's fingers for R, the hand proxy for H) takes the unit of bin i nearest the
pot, carries it at `carry_height`, lowers it over the pot slot with the fewest items near it and lets
go just above the rim or the stack, so the unit drops a few centimetres into the pot; then the
carrier goes home and everything settles. Waiting is a plan that only settles.

The pot's contents are read from physics only (`pot_contents`: the units per ingredient resting in
the pot, sim/readback.py); the stock of a bin is the units resting in it. A unit that misses the
pot, bounces out or is knocked out of its bin shows there and in the executor's status. A bin that
is empty cannot be taken from: its add is a PlanError. Seeded randomization moves units, bins and
the pot before the build and perturbs how H places and how R sees; R plans from its estimates.

Units are the template box (`scene.objects = "boxes"`, the default), or with "mixed" boxes, upright
cylinders and spheres drawn per episode from the objects stream (sim/objects.py) within
KITCHEN_SIZES, 2.5–4 cm on every side, 20–400 g. Why: the largest, 4 cm, leaves 2.5 cm to the next
unit at the row's 6.5 cm pitch (the template's 3.6 cm leaves 2.9 cm), so `item_pitch` stays as it
is; it sits well inside a board 14 cm wide and drops through the pot's 18 cm square opening at any
of its slots, 4.5 cm apart; the office's 5–7 cm would meet the next unit in the row. R takes every
unit as sim/grasp_planner.py chooses from its shape, from above. Spheres and cylinders resist
rolling (condim 6, sim/scene.py), so a ball on its wall-less board stays put. Measured (fidelity,
chef-world-small, 100 episodes each, docs/physics.md section 7): picks 99/100 at nominal, 97/100
at hard (the template box: 100/100 at hard).
"""

from __future__ import annotations

import copy
from dataclasses import dataclass

import mujoco
import numpy as np

from cirl_mujoco.errors import UserError
from cirl_mujoco.sim.executor import MoveArmHome, MoveHand, Plan, PlanError, Primitive, Settle, pick_and_place
from cirl_mujoco.sim.grasp_planner import estimate_shape, plan_grasp
from cirl_mujoco.sim.objects import KITCHEN_SIZES, draw_objects
from cirl_mujoco.sim.randomization import (
    HandNoise,
    Perception,
    Ranges,
    default_randomization,
    draw_container,
    draw_layout,
    stream,
)
from cirl_mujoco.sim.readback import placements
from cirl_mujoco.sim.scene import (
    ContainerSpec,
    ItemSpec,
    Scene,
    common_config,
    compose_scene,
    include_hand_proxy,
    jaco_layout,
    load_root,
    yaw_quat,
)

MIN_INGREDIENTS, MAX_INGREDIENTS = 2, 7
ACTORS = {"human": "hand", "robot": "arm"}
POT = "pot"
WAIT = 0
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
_TEMPLATE, _TEMPLATE_MASS = "kitchen/ingredient.xml", 0.04  # kg, the template shell's mass
# The kitchen's object sets (sim/objects.py): its units are never taller than 4 cm, so no tall boxes.
OBJECT_SETS = ("boxes", "mixed")
_FLOOR = 0.005
POT_DEPTH, BIN_DEPTH = 0.10, 0.06
# The pot's footprint (half extents to the outside of its walls, assets/kitchen/pot.xml), the gap
# kept between any two containers' footprints, and how many redraws a board gets to find room.
POT_HALF = (0.1, 0.1)
CONTAINER_GAP = 0.005
MAX_REDRAWS = 1000


def default_kitchen_config() -> dict:
    """Every tunable of the kitchen, as plain TOML-friendly data (the task spec's `scene` table).

    Sections as in sim.scene.common_config, plus:
    layout: arm base and home pose, hand home, `units_per_bin`, `bin_x` (x of every bin's centre),
      `bin_pitch` (y spacing of the bins, centred on y = 0), `bin_half_width` (half width of a bin's
      board along y),
      `item_pitch` (spacing of units in a row, along x), `pot_xy` (pot centre);
    plan: `carry_height` (tool-point height while carrying), `grasp_above_centre` (pinch site
      above a unit's centre when the fingers close), `hand_clearance` (palm above a unit's top to
      take it), `rim_clearance` (how far above the pot rim a carried unit's bottom is let
      go), `stack_gap` (gap above an item already under the slot), `pot_slots` (drop points in the
      pot's frame, in preference order), `slot_radius` (an item origin this close, in x-y, occupies
      a slot), `grasp_yaw` (the Jaco's preferred tool yaw: fingers closing along world y, across a
      row);
    randomization: sim.randomization's table.
    """
    config = common_config()
    # Dozens of resting units and containers: with island sleeping those at rest cost nothing.
    config["physics"]["sleep"] = True
    config["layout"] = {
        **jaco_layout(),
        "hand_home": [1.05, 0.0, 0.25],
        "units_per_bin": 3,
        # Not nearer: under about 0.21 m from the base the forearm hits the upper arm before the
        # fingers reach a unit, and the hard level moves a row's near unit up to 6 cm inwards
        # (docs/physics.md, "Reach"). The pot stands clear of the boards at every draw.
        "bin_x": 0.33,
        "bin_pitch": 0.16,
        "bin_half_width": 0.07,
        "item_pitch": 0.065,
        "pot_xy": [0.63, 0.0],
    }
    config["plan"] = {
        "carry_height": 0.15,
        # The pinch site closes this far above a unit's centre: the fingertips end up to a
        # centimetre below the pinch site, so this keeps them off the board.
        "grasp_above_centre": 0.004,
        "hand_clearance": 0.004,
        "rim_clearance": 0.012,
        "stack_gap": 0.006,
        # Centre, edge middles, then corners, 4.5 cm apart: each slot keeps a falling unit clear of
        # the walls.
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
        "grasp_yaw": 1.5708,
    }
    config["randomization"] = default_randomization()
    # The units: the template box ("boxes") or boxes, cylinders and spheres drawn per episode ("mixed").
    config["objects"] = "boxes"
    return config


@dataclass(frozen=True)
class KitchenInfo:
    """Kitchen handles (Scene.extra): ingredient names in index order, the container name of each
    ingredient's bin, the pot's container name, the rim's height above the pot floor (m), the units
    stocked per bin, and the layout draws the scene was built with."""

    ingredient_names: tuple[str, ...]
    bins: tuple[str, ...]
    pot: str
    rim_height: float
    units_per_bin: int
    draws: dict

    @property
    def num_ingredients(self) -> int:
        return len(self.ingredient_names)


def _rgba(index: int, scale: float = 1.0) -> list[float]:
    r, g, b, a = INGREDIENTS[index % len(INGREDIENTS)][1]
    return [r * scale, g * scale, b * scale, a]


def _add_bin(root, index: int, xy, yaw: float, layout: dict) -> None:
    """Bin `index`: a free board, 5 mm thick, under the row of units plus a margin. No walls: the
    Jaco's fingers sweep about 10 cm to either side of a unit as they close, low along the board,
    and a wall there stops a finger (measured: docs/physics.md)."""
    hx, hy = _board_half(layout)
    name = f"bin_{index}"
    root.asset.add("material", name=name, rgba=_rgba(index, 0.55))
    body = root.worldbody.add("body", name=name, pos=[xy[0], xy[1], 0.0], quat=yaw_quat(yaw))
    body.add("freejoint")
    body.add(
        "geom", name=f"{name}_floor", type="box", material=name, condim=3, friction=[0.8, 0.005, 0.0001],
        pos=[0, 0, _FLOOR / 2], size=[hx, hy, _FLOOR / 2], mass=0.6,
    )


def _board_half(layout: dict) -> tuple[float, float]:
    """Half extents (x, y) of a bin's board: the row of units plus a margin, by bin_half_width."""
    return layout["units_per_bin"] * layout["item_pitch"] / 2 + 0.01, float(layout["bin_half_width"])


def _corners(xy, yaw: float, half) -> np.ndarray:
    """The four corners (4, 2) of a rectangle of half extents `half` at `xy`, turned by `yaw`."""
    c, s = np.cos(yaw), np.sin(yaw)
    local = np.array([[1, 1], [1, -1], [-1, -1], [-1, 1]], dtype=float) * half
    return np.asarray(xy, dtype=float) + local @ np.array([[c, s], [-s, c]])


def footprints_apart(a: np.ndarray, b: np.ndarray, gap: float) -> bool:
    """Whether two convex footprints (corners (n, 2)) are at least `gap` apart along some edge
    normal of either (the separating-axis test; a gap of 0 means they do not overlap)."""
    for poly in (a, b):
        for i in range(len(poly)):
            edge = poly[(i + 1) % len(poly)] - poly[i]
            normal = np.array([-edge[1], edge[0]]) / np.linalg.norm(edge)
            pa, pb = a @ normal, b @ normal
            if pa.min() - pb.max() >= gap or pb.min() - pa.max() >= gap:
                return True
    return False


def _place_bins(layout: dict, num_ingredients: int, draws: dict, ranges: Ranges, rng) -> dict:
    """The container draws with every bin's redrawn (from the layout stream, in bin order) until its
    board stands CONTAINER_GAP clear of the pot and of every board before it. Boards drawn
    overlapping rested one on another and never came to rest (81 of 100 hard scenes had two boards
    touching). UserError when the ranges leave no room (MAX_REDRAWS draws of one board failed)."""
    pot = draws[POT]
    placed = [_corners(np.add(layout["pot_xy"], (pot.dx, pot.dy)), pot.dyaw, POT_HALF)]
    half = _board_half(layout)
    draws = dict(draws)
    for i, centre in enumerate(bin_centres(layout, num_ingredients)):
        key = f"bin_{i}"
        for _ in range(MAX_REDRAWS):
            d = draws[key]
            board = _corners(np.add(centre, (d.dx, d.dy)), d.dyaw, half)
            if all(footprints_apart(board, other, CONTAINER_GAP) for other in placed):
                break
            draws[key] = draw_container(ranges, rng)
        else:
            raise UserError(
                f"the kitchen's bins cannot be placed apart: {MAX_REDRAWS} draws of bin {i} touched another "
                f"container (scene.layout.bin_pitch {layout['bin_pitch']} is too small for the boards and "
                f"the randomization's container ranges)"
            )
        placed.append(board)
    return draws


def _check(layout: dict, num_ingredients: int, objects: str) -> None:
    if not MIN_INGREDIENTS <= num_ingredients <= MAX_INGREDIENTS:
        raise ValueError(
            f"the kitchen needs {MIN_INGREDIENTS} to {MAX_INGREDIENTS} ingredients, got {num_ingredients}"
        )
    if not isinstance(layout["units_per_bin"], int) or layout["units_per_bin"] < 1:
        raise ValueError(f"layout.units_per_bin must be a positive integer, got {layout['units_per_bin']}")
    if objects not in OBJECT_SETS:
        raise ValueError(f"objects must be one of {', '.join(OBJECT_SETS)}, got {objects!r}")


def bin_centres(layout: dict, num_ingredients: int) -> list[tuple[float, float]]:
    """World (x, y) of every bin's centre, in ingredient order, centred on y = 0."""
    pitch = float(layout["bin_pitch"])
    return [(float(layout["bin_x"]), (i - (num_ingredients - 1) / 2) * pitch) for i in range(num_ingredients)]


def build_kitchen_scene(config: dict | None = None, num_ingredients: int = 4, seed: int = 0) -> Scene:
    """Compose, compile and reset the kitchen (default: default_kitchen_config()) for
    `num_ingredients` ingredients, its layout perturbed by the seed's layout stream at
    config.randomization.level. Scene.kind is "kitchen", Scene.extra a KitchenInfo; the containers
    are "pot" and "bin_<i>" per ingredient. A missing asset raises MissingAssetError."""
    config = copy.deepcopy(default_kitchen_config() if config is None else config)
    layout = config["layout"]
    _check(layout, num_ingredients, config["objects"])
    names = tuple(name for name, _ in INGREDIENTS[:num_ingredients])
    units = layout["units_per_bin"]
    unit_names = [f"{name}_{u}" for name in names for u in range(units)]
    containers = [POT] + [f"bin_{i}" for i in range(num_ingredients)]
    ranges = Ranges.of(config["randomization"])
    rng = stream(seed, "layout")
    item_draws, container_draws = draw_layout(ranges, rng, unit_names, containers)
    container_draws = _place_bins(layout, num_ingredients, container_draws, ranges, rng)
    shapes = {} if config["objects"] == "boxes" else draw_objects(seed, unit_names, "mixed", KITCHEN_SIZES)

    root = load_root("common/workspace.xml")
    root.model = "kitchen"
    root.include_copy(load_root("kitchen/pot.xml"))
    pot_draw = container_draws[POT]
    root.find("body", POT).pos = [layout["pot_xy"][0] + pot_draw.dx, layout["pot_xy"][1] + pot_draw.dy, 0.0]
    root.find("body", POT).quat = yaw_quat(pot_draw.dyaw)
    include_hand_proxy(root)
    props = config["items"]
    items = []
    for i, (name, centre) in enumerate(zip(names, bin_centres(layout, num_ingredients), strict=True)):
        draw = container_draws[f"bin_{i}"]
        xy = np.array(centre) + [draw.dx, draw.dy]
        _add_bin(root, i, xy, draw.dyaw, layout)
        axis = np.array([np.cos(draw.dyaw), np.sin(draw.dyaw)])
        for u in range(units):
            unit = f"{name}_{u}"
            d = item_draws[unit]
            along = (u - (units - 1) / 2) * layout["item_pitch"]
            x, y = xy + along * axis + [d.dx, d.dy]
            shaped = shapes.get(unit)
            # A drawn unit weighs what was drawn (times items.mass_scale), as in the office.
            mass_scale = d.mass_scale if shaped is None else shaped.mass / _TEMPLATE_MASS
            items.append(
                ItemSpec(
                    name=unit,
                    kind=name,
                    units=1,
                    owner="shared",
                    template=_TEMPLATE,
                    rgba=tuple(_rgba(i)),
                    xy=(float(x), float(y)),
                    yaw=draw.dyaw + d.dyaw,
                    base_z=_FLOOR,
                    friction=props["friction"] * d.friction_scale,
                    mass_scale=props["mass_scale"] * mass_scale,
                    shape=None if shaped is None else shaped.shape,
                    size=None if shaped is None else shaped.size,
                )
            )
    specs = [ContainerSpec(POT, POT, "pot_floor", POT_DEPTH)] + [
        ContainerSpec(f"bin_{i}", f"bin_{i}", f"bin_{i}_floor", BIN_DEPTH) for i in range(num_ingredients)
    ]
    draws = {
        "items": {n: d.as_dict() for n, d in item_draws.items()},
        "containers": {n: d.as_dict() for n, d in container_draws.items()},
    }
    if shapes:
        draws["objects"] = {n: d.as_dict() for n, d in shapes.items()}

    def info(model: mujoco.MjModel, data: mujoco.MjData) -> KitchenInfo:
        pot = model.body(POT).id
        floor = model.geom("pot_floor").id
        walls = [g for g in range(model.ngeom) if model.geom_bodyid[g] == pot and "wall" in model.geom(g).name]
        # Heights in the pot's own frame, so the rim is known however the pot stands.
        rim = max(float(model.geom_pos[g][2] + model.geom_size[g][2]) for g in walls)
        floor_top = float(model.geom_pos[floor][2] + model.geom_size[floor][2])
        return KitchenInfo(names, tuple(f"bin_{i}" for i in range(num_ingredients)), POT, rim - floor_top, units, draws)

    return compose_scene(root, config, items, specs, kind="kitchen", extra=info)


def kitchen_info(scene: Scene) -> KitchenInfo:
    if scene.kind != "kitchen":
        raise ValueError(f"expected a kitchen scene, got the {scene.kind} scene")
    return scene.extra


def stock(scene: Scene, ingredient: int) -> list:
    """The units of `ingredient` resting in its bin, farthest from the pot first.

    Why that order: closed on a unit, the Jaco's fingers reach 5.5 cm to one side of the pinch site
    (finger 2) but only 3 cm to the other (finger 3), and with the preferred grasp yaw the long side
    faces away from the pot. Taking the unit farthest from the pot leaves the rest of the row on the
    short side, clear of the fingers; the other order let finger 2 close on the next unit too and
    carry two at once (docs/physics.md)."""
    info = kitchen_info(scene)
    name, key = info.ingredient_names[ingredient], info.bins[ingredient]
    where = placements(scene)
    units = [it for it in scene.items if it.kind == name and where[it.name].container == key]
    pot = scene.containers[info.pot].to_world(scene.data, (0.0, 0.0))[:2]
    return sorted(units, key=lambda it: -float(np.linalg.norm(scene.item_pos(it)[:2] - pot)))


def pot_contents(scene: Scene) -> np.ndarray:
    """Units per ingredient (int64 [num_ingredients], index order) resting in the pot now."""
    info = kitchen_info(scene)
    where = placements(scene)
    counts = np.zeros(info.num_ingredients, dtype=np.int64)
    for item in scene.items:
        if where[item.name].container == info.pot:
            counts[info.ingredient_names.index(item.kind)] += item.units
    return counts


def _slot(scene: Scene, moving, seen) -> tuple[np.ndarray, float]:
    """The pot slot (world x, y) with the fewest item origins within slot_radius (first in the
    configured order on ties), and the height of the highest item top within it (or the floor),
    judged from the item positions `seen(item)` (the planner's view of them)."""
    cfg = scene.config["plan"]
    pot = scene.containers[kitchen_info(scene).pot]
    d = scene.data
    floor = pot.floor_top(d)
    in_pot = [p for p in (seen(it) for it in scene.items if it is not moving) if pot.holds_point(d, p)]
    best, best_count, best_top = None, None, floor
    for offset in cfg["pot_slots"]:
        xy = pot.to_world(d, offset)[:2]
        near = [p for p in in_pot if np.linalg.norm(p[:2] - xy) < cfg["slot_radius"]]
        if best_count is None or len(near) < best_count:
            best, best_count = xy, len(near)
            best_top = max([floor] + [p[2] + moving.half_height for p in near])
    return best, best_top


def add_plan(scene: Scene, actor: str, ingredient: int, hand: HandNoise, perception: Perception) -> Plan:
    """`actor` ("human": the hand proxy, "robot": the Jaco) puts one unit of `ingredient` (index) from
    its bin into the pot, then goes home; the plan ends with a settle. R's grasp (sim/grasp_planner.py,
    from the unit's shape, from above), and its choice of pot slot, come from its pose estimates of
    the items (the pot's own pose it knows); H's release
    point carries its placement noise. PlanError when the bin is empty;
    ValueError for an unknown actor or index."""
    info = kitchen_info(scene)
    if actor not in ACTORS:
        raise ValueError(f"actor must be one of {tuple(ACTORS)}, got {actor!r}")
    if not 0 <= ingredient < info.num_ingredients:
        raise ValueError(f"ingredient must be in [0, {info.num_ingredients}), got {ingredient}")
    units = stock(scene, ingredient)
    if not units:
        raise PlanError(f"the {info.ingredient_names[ingredient]} bin is empty")
    item, carrier, cfg = units[0], ACTORS[actor], scene.config["plan"]
    seen = (lambda it: perception.pose(it)[0]) if carrier == "arm" else scene.item_pos
    slot, top = _slot(scene, item, seen)
    rim = scene.containers[info.pot].floor_top(scene.data) + info.rim_height
    bottom = max(rim + cfg["rim_clearance"], top + cfg["stack_gap"])
    if carrier == "arm":
        position, yaw = perception.pose(item)
        base = scene.config["layout"]["arm_base"]
        grasp = plan_grasp(estimate_shape(scene, item), position, yaw, cfg["grasp_yaw"], base)
        point = grasp.point
        point[2] += cfg["grasp_above_centre"]
        release = [slot[0], slot[1], bottom + grasp.lift + cfg["grasp_above_centre"]]
        primitives = pick_and_place("arm", item.name, point, release, info.pot, cfg["carry_height"], grasp.yaw)
        primitives.append(Primitive("home", (MoveArmHome(),)))
    else:
        grasp = scene.item_pos(item) + np.array([0.0, 0.0, item.half_height + cfg["hand_clearance"]])
        release = hand.perturb([slot[0], slot[1], bottom + 2 * item.half_height + cfg["hand_clearance"]])
        primitives = pick_and_place("hand", item.name, grasp, release, info.pot, cfg["carry_height"])
        home = scene.hand_home
        primitives.append(Primitive("home", (MoveHand((float(home[0]), float(home[1]), float(home[2]))),)))
    primitives.append(Primitive("settle", (Settle(),)))
    return Plan(actor=actor, primitives=tuple(primitives))


def wait_plan(scene: Scene, actor: str) -> Plan:
    """Waiting: nothing moves; the plan only lets the scene settle (at least executor.settle_time)."""
    kitchen_info(scene)
    if actor not in ACTORS:
        raise ValueError(f"actor must be one of {tuple(ACTORS)}, got {actor!r}")
    return Plan(actor=actor, primitives=(Primitive("settle", (Settle(),)),))


def action_plan(scene: Scene, actor: str, action: int, hand: HandNoise, perception: Perception) -> Plan:
    """The plan of a ChefWorld action index (kitchen.game's numbering): 0 waits, 1 + i adds one
    unit of ingredient i."""
    if action == WAIT:
        return wait_plan(scene, actor)
    return add_plan(scene, actor, int(action) - 1, hand, perception)
