"""The office-supply scene (the CIRL paper's worked example in physics): build, plans, read-back.

The table holds two trays (free bodies: paperclips, staples), the human's single-unit tokens and the
robot's crates (one of 50 and one of 40 units per kind, so each robot action (90,0), (50,50), (0,90)
is exactly two picks and places). H's hand proxy carries tokens; the Jaco carries crates in its
fingers. `human_plan((p, q))` and `robot_plan((pa, qa))` turn an abstract action into a motion plan
from the scene as it is now; what ends up in the trays is read back afterwards (`tray_counts`: the
units of the items resting in each kind's tray, sim/readback.py). Seeded randomization
(sim/randomization.py) moves items and trays before the build and perturbs how H places and how R
sees; R's plans use its pose estimates only. R's crates are the template box, or with
`scene.objects = "mixed"` boxes, cylinders and spheres drawn per episode, with "mixed-tall" tall boxes
too (sim/objects.py); R takes each as sim/grasp_planner.py chooses from its shape, a tall box from
the side (sim/side_grasp.py).
"""

from __future__ import annotations

import copy
from dataclasses import dataclass
from itertools import combinations, combinations_with_replacement

import numpy as np

from cirl_mujoco.domains.office.game import ROBOT_ACTIONS
from cirl_mujoco.sim.executor import MoveArmHome, MoveHand, Plan, PlanError, Primitive, Settle, pick_and_place
from cirl_mujoco.sim.grasp_planner import approach_for, estimate_shape, plan_grasp
from cirl_mujoco.sim.objects import ObjectDraw, draw_objects
from cirl_mujoco.sim.randomization import HandNoise, Perception, Ranges, default_randomization, draw_layout, stream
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
from cirl_mujoco.sim.side_grasp import CARRY_CLEARANCE, SideReach, plan_side, side_pick_and_place

KINDS = ("paperclip", "staple")
OWNERS = ("human", "robot")
COUNT_KEYS = {"paperclip": "paperclips", "staple": "staples"}
_ITEM_TEMPLATE = {"human": "office/token.xml", "robot": "office/crate.xml"}
_OBJECT_TEMPLATE, _OBJECT_TEMPLATE_MASS = "office/object.xml", 0.1  # kg, the template shell's mass
_KIND_RGBA = {"paperclip": (0.55, 0.75, 1.0, 1.0), "staple": (1.0, 0.55, 0.45, 1.0)}
TRAY_DEPTH = 0.10


def _item(name: str, kind: str, units: int, owner: str, xy: list[float]) -> dict:
    return {"name": name, "kind": kind, "units": units, "owner": owner, "xy": xy}


def default_scene_config() -> dict:
    """Every tunable of the office scene, as plain TOML-friendly data (the task spec overrides it).

    Shared sections as in sim.scene.common_config, plus layout (arm base and home, hand home, tray
    positions, stocked items), plan (heights and drop-off slots of the office plans) and
    randomization (sim.randomization).
    """
    config = common_config()
    # Resting items and trays sleep (MuJoCo island sleeping) until something touches them: about 8x
    # fewer contacts to solve while the arm works elsewhere (docs/physics.md).
    config["physics"]["sleep"] = True
    config["layout"] = {
        **jaco_layout(),
        "hand_home": [1.05, 0.0, 0.25],
        "trays": {"paperclip": [0.50, -0.21], "staple": [0.50, 0.21]},
        # Robot crates: one of 50 and one of 40 units per kind. Human tokens: one unit each, two per
        # kind so any human action (0,2), (1,1), (2,0) can be made from stock.
        "items": [
            _item("paperclip_crate_50", "paperclip", 50, "robot", [0.11, -0.47]),
            _item("paperclip_crate_40", "paperclip", 40, "robot", [0.25, -0.47]),
            _item("staple_crate_50", "staple", 50, "robot", [0.11, 0.47]),
            _item("staple_crate_40", "staple", 40, "robot", [0.25, 0.47]),
            _item("paperclip_token_0", "paperclip", 1, "human", [0.90, -0.27]),
            _item("paperclip_token_1", "paperclip", 1, "human", [0.90, -0.15]),
            _item("staple_token_0", "staple", 1, "human", [0.90, 0.15]),
            _item("staple_token_1", "staple", 1, "human", [0.90, 0.27]),
        ],
    }
    config["plan"] = {
        # Tool-point heights (m above the table) while travelling with or to an item.
        "arm_transit": 0.12,
        "hand_transit": 0.10,
        # The hand proxy's palm stops this far above a token's top to take it.
        "hand_clearance": 0.004,
        # An item is let go with its bottom this far above the tray floor.
        "release_gap": 0.004,
        # The Jaco's preferred tool yaw (rad): of the four finger alignments with a square item, the
        # one nearest to this is used (π/2: the fingers close along world y).
        "grasp_yaw": 1.5708,
        # Drop-off points in the tray's frame (x, y): crates on the robot's side of the tray, tokens
        # on the human's, spaced so open fingers clear both neighbours and walls.
        "crate_slots": [[-0.07, -0.075], [-0.07, 0.075]],
        "token_slots": [[0.08, -0.075], [0.08, 0.075]],
        "slot_clearance": 0.05,
    }
    config["randomization"] = default_randomization()
    # R's crates: the template box ("boxes") or boxes, cylinders and spheres drawn per episode
    # ("mixed", sim/objects.py), or those and tall boxes ("mixed-tall"); H's tokens are the same in all.
    config["objects"] = "boxes"
    return config


@dataclass(frozen=True)
class OfficeInfo:
    """Scene.extra of the office: the layout draws the scene was built with (for the results)."""

    draws: dict


def _robot_objects(config: dict, seed: int) -> dict[str, ObjectDraw]:
    """The mixed set's draw for each of R's crates (none for "boxes": the template as it is)."""
    if config["objects"] == "boxes":
        return {}
    names = [e["name"] for e in config["layout"]["items"] if e["owner"] == "robot"]
    return draw_objects(seed, names, config["objects"])


def _check_items(items: list[dict]) -> None:
    """Kinds, owners and units of the office's stocked items (compose_scene checks the names)."""
    for entry in items:
        if entry["kind"] not in KINDS:
            raise ValueError(f"item '{entry['name']}': kind must be one of {KINDS}, got {entry['kind']!r}")
        if entry["owner"] not in OWNERS:
            raise ValueError(f"item '{entry['name']}': owner must be one of {OWNERS}")
        if not isinstance(entry["units"], int) or entry["units"] < 1:
            raise ValueError(f"item '{entry['name']}': units must be a positive integer")


MAX_TOKENS_PER_KIND = 3  # what a tray's token side holds, its slots spaced to clear open fingers
_EXTRA_TOKEN_SLOT = [0.08, 0.0]  # a third token slot, between the two of the paper's scene
_TOKEN_SPACING = 0.12  # stock pads of further tokens, outward along y from the last


def _with_stock(config: dict, tokens_per_kind: int) -> None:
    """Give H `tokens_per_kind` tokens of each kind, and as many token slots per tray, where the
    layout holds fewer (office-supplies-rounds: three rounds of one item). The paper's scene (two a
    kind) is left as it is, draw for draw: new tokens come after every stocked item."""
    if tokens_per_kind > MAX_TOKENS_PER_KIND:
        raise ValueError(f"a tray holds {MAX_TOKENS_PER_KIND} of H's tokens, {tokens_per_kind} asked for")
    items = config["layout"]["items"]
    for kind, sign in (("paperclip", -1.0), ("staple", 1.0)):
        tokens = [e for e in items if e["owner"] == "human" and e["kind"] == kind]
        for i in range(len(tokens), tokens_per_kind):
            outermost = max((e["xy"] for e in tokens), key=lambda xy: sign * xy[1])
            tokens.append(_item(f"{kind}_token_{i}", kind, 1, "human",
                                [outermost[0], outermost[1] + sign * _TOKEN_SPACING]))
            items.append(tokens[-1])
    slots = config["plan"]["token_slots"]
    if len(slots) < tokens_per_kind:
        slots.append(list(_EXTRA_TOKEN_SLOT))


_PAD_MARGIN = 0.04  # m: how far a token stock pad reaches past its outermost tokens (the paper's pads)


def _cover_stock(root, items: list[dict]) -> None:
    """Stretch each kind's token stock pad (visual only: no contacts, no mass) over the tokens that
    _with_stock added beyond the paper's two, so the third sits on its pad, not beside it; the
    paper's scene keeps its pads as drawn."""
    for kind in KINDS:
        ys = [e["xy"][1] for e in items if e["owner"] == "human" and e["kind"] == kind]
        if len(ys) <= 2:
            continue
        pad = root.find("geom", f"human_{kind}_stock")
        pad.pos = [pad.pos[0], (min(ys) + max(ys)) / 2, pad.pos[2]]
        pad.size = [pad.size[0], (max(ys) - min(ys)) / 2 + _PAD_MARGIN, pad.size[2]]


_CRATE_SPACING = 0.14  # stock pads of further crates, along −x from the first of their kind (beside the arm's base)
MAX_EXTRA_CRATES = 2  # per kind


def _makes(units: list[int], amount: int, most: int) -> bool:
    return any(sum(c) == amount for size in range(1, most + 1) for c in combinations(units, size))


def crate_stock(config: dict, robot_actions) -> dict[str, list[int]]:
    """{kind: units of the crates to add}: the fewest (then smallest) crates per kind such that every
    amount of that kind on R's menu is made by at most as many crates as a tray has crate slots, from
    the layout's crates and these. Nothing for the paper's menu. ValueError where two more a kind do
    not do."""
    most = len(config["plan"]["crate_slots"])
    extra = {}
    for i, kind in enumerate(KINDS):
        have = [e["units"] for e in config["layout"]["items"] if e["owner"] == "robot" and e["kind"] == kind]
        amounts = sorted({int(a[i]) for a in robot_actions} - {0})
        for n in range(MAX_EXTRA_CRATES + 1):
            found = next((list(c) for c in combinations_with_replacement(range(1, max(amounts, default=1) + 1), n)
                          if all(_makes(have + list(c), a, most) for a in amounts)), None)
            if found is not None:
                extra[kind] = found
                break
        else:
            raise ValueError(f"no {MAX_EXTRA_CRATES} more {kind} crates beside {have} make each of {amounts} "
                             f"in at most {most} picks")
    return extra


def _with_crates(config: dict, robot_actions) -> None:
    """Stock the crates R's menu needs beyond the layout's (crate_stock), after every stocked item,
    so the paper's scene (whose menu the layout makes) is left as it is, draw for draw."""
    items = config["layout"]["items"]
    for kind, units in crate_stock(config, robot_actions).items():
        crates = [e for e in items if e["owner"] == "robot" and e["kind"] == kind]
        first = crates[0]["xy"]
        for k, u in enumerate(units, start=1):
            crates.append(_item(f"{kind}_crate_{u}_{len(crates)}", kind, u, "robot",
                                [first[0] - k * _CRATE_SPACING, first[1]]))
            items.append(crates[-1])


def build_office_scene(config: dict | None = None, seed: int = 0, tokens_per_kind: int = 2,
                       robot_actions=ROBOT_ACTIONS) -> Scene:
    """Compose, compile and reset the office scene, its layout perturbed by the seed's layout stream
    at config.randomization.level, with `tokens_per_kind` of H's tokens of each kind (at least) and
    the crates that make every action on R's menu (`robot_actions`, the paper's by default). A
    missing asset raises MissingAssetError."""
    config = copy.deepcopy(default_scene_config() if config is None else config)
    _with_stock(config, tokens_per_kind)
    _with_crates(config, robot_actions)
    layout = config["layout"]
    _check_items(layout["items"])
    ranges = Ranges.of(config["randomization"])
    item_draws, tray_draws = draw_layout(
        ranges, stream(seed, "layout"), [e["name"] for e in layout["items"]], list(KINDS)
    )
    props = config["items"]
    objects = _robot_objects(config, seed)
    items = []
    for entry in layout["items"]:
        draw = item_draws[entry["name"]]
        shaped = objects.get(entry["name"])
        # A drawn object weighs what was drawn (times items.mass_scale); the template's 0.1 kg is
        # scaled to it. The level's friction factor applies to every item.
        mass_scale = draw.mass_scale if shaped is None else shaped.mass / _OBJECT_TEMPLATE_MASS
        items.append(
            ItemSpec(
                name=entry["name"],
                kind=entry["kind"],
                units=entry["units"],
                owner=entry["owner"],
                template=_ITEM_TEMPLATE[entry["owner"]] if shaped is None else _OBJECT_TEMPLATE,
                rgba=_KIND_RGBA[entry["kind"]],
                xy=(entry["xy"][0] + draw.dx, entry["xy"][1] + draw.dy),
                yaw=draw.dyaw,
                friction=props["friction"] * draw.friction_scale,
                mass_scale=props["mass_scale"] * mass_scale,
                shape=None if shaped is None else shaped.shape,
                size=None if shaped is None else shaped.size,
            )
        )
    root = load_root("office/table.xml")
    include_hand_proxy(root)
    _cover_stock(root, layout["items"])
    for kind in KINDS:
        body = root.find("body", f"{kind}_tray")
        x, y = layout["trays"][kind]
        draw = tray_draws[kind]
        body.pos = [x + draw.dx, y + draw.dy, 0.0]
        body.quat = yaw_quat(draw.dyaw)
    trays = [ContainerSpec(kind, f"{kind}_tray", f"{kind}_tray_floor", TRAY_DEPTH) for kind in KINDS]
    draws = {
        "items": {name: d.as_dict() for name, d in item_draws.items()},
        "trays": {name: d.as_dict() for name, d in tray_draws.items()},
    }
    if objects:
        draws["objects"] = {name: d.as_dict() for name, d in objects.items()}
    return compose_scene(root, config, items, trays, kind="office", extra=lambda m, d: OfficeInfo(draws))


def tray_counts(scene: Scene) -> dict[str, int]:
    """{"paperclips": p, "staples": q}: units of the matching kind resting in each kind's tray.

    An item of the wrong kind in a tray (a staple crate in the paperclip tray) does not count.
    """
    where = placements(scene)
    counts = {COUNT_KEYS[kind]: 0 for kind in KINDS}
    for item in scene.items:
        if where[item.name].container == item.kind:
            counts[COUNT_KEYS[item.kind]] += item.units
    return counts


def _in_stock(scene: Scene, owner: str, kind: str) -> list:
    where = placements(scene)
    return [it for it in scene.items if it.owner == owner and it.kind == kind and where[it.name].container is None]


def _free_slots(scene: Scene, kind: str, owner: str, count: int, seen: list[np.ndarray]) -> list[np.ndarray]:
    """`count` drop-off points (world x, y) in the kind's tray with no item origin within slot_clearance,
    judged from the item positions `seen` (the planner's view of them)."""
    cfg = scene.config["plan"]
    tray = scene.containers[kind]
    offsets = cfg["crate_slots" if owner == "robot" else "token_slots"]
    occupied = [p[:2] for p in seen]
    points = [tray.to_world(scene.data, off)[:2] for off in offsets]
    free = [p for p in points if all(np.linalg.norm(p - q) > cfg["slot_clearance"] for q in occupied)]
    if len(free) < count:
        raise PlanError(f"the {kind} tray has {len(free)} free {owner} slots, {count} needed")
    return free[:count]


def human_plan(scene: Scene, action: tuple[int, int], hand: HandNoise) -> Plan:
    """The hand proxy puts p paperclip tokens and q staple tokens into their trays, then goes home.
    Each release point carries the hand's placement noise."""
    cfg = scene.config["plan"]
    primitives: list[Primitive] = []
    for kind, count in zip(KINDS, action, strict=True):
        stock = _in_stock(scene, "human", kind)
        if count < 0 or count > len(stock):
            raise PlanError(f"human cannot make {count} {kind}s: {len(stock)} tokens in stock")
        floor = scene.containers[kind].floor_top(scene.data)
        seen = [scene.item_pos(it) for it in scene.items]
        for token, slot in zip(stock[:count], _free_slots(scene, kind, "human", count, seen), strict=True):
            grasp = scene.item_pos(token) + np.array([0.0, 0.0, token.half_height + cfg["hand_clearance"]])
            release = [slot[0], slot[1], floor + cfg["release_gap"] + 2 * token.half_height + cfg["hand_clearance"]]
            primitives += pick_and_place("hand", token.name, grasp, hand.perturb(release), kind, cfg["hand_transit"])
    home = scene.hand_home
    primitives.append(Primitive("home", (MoveHand((float(home[0]), float(home[1]), float(home[2]))),)))
    primitives.append(Primitive("settle", (Settle(),)))
    return Plan(actor="human", primitives=tuple(primitives))


def _crates_for(stock: list, units: int) -> list:
    """Fewest crates (earliest in stock order on ties) whose units sum to exactly `units`."""
    for size in range(len(stock) + 1):
        for combo in combinations(stock, size):
            if sum(it.units for it in combo) == units:
                return list(combo)
    raise PlanError(f"no set of crates {[it.units for it in stock]} adds up to {units}")


def robot_plan(scene: Scene, action: tuple[int, int], perception: Perception) -> Plan:
    """The arm puts crates holding exactly pa paperclips and qa staples into their trays, then goes
    home. Grasps are chosen from each crate's shape (sim/grasp_planner.py) at R's pose estimates
    (`perception`) of the items, not the truth, as is which tray slots are free; the trays' own poses
    R knows. A crate the hand cannot hold makes the action a PlanError (refused). A crate the planner
    takes from the side (a tall box) is planned by sim/side_grasp.py, its chains checked with the
    arm's IK; none that passes is a PlanError too."""
    cfg = scene.config["plan"]
    base = scene.config["layout"]["arm_base"]
    reach: SideReach | None = None
    # Where R expects each item it has planned to put down (name -> centre, yaw): a side grasp's
    # collision check puts them there, not where they were seen.
    dropped: dict[str, tuple[np.ndarray, float]] = {}
    primitives: list[Primitive] = []
    for kind, units in zip(KINDS, action, strict=True):
        if units < 0:
            raise PlanError(f"robot cannot make {units} {kind}s")
        crates = _crates_for(_in_stock(scene, "robot", kind), units)
        floor = scene.containers[kind].floor_top(scene.data)
        seen_poses = [perception.pose(it) for it in scene.items]
        seen = [position for position, _ in seen_poses]
        if any(approach_for(estimate_shape(scene, c)) == "side" for c in crates):
            # Side grasps come in beside the item: take the crates farthest out along the table (the
            # base's x) first, so the stock beside a crate's far side is gone when the hand needs it.
            at = {it.name: p for it, p in zip(scene.items, seen, strict=True)}
            crates.sort(key=lambda c: -float(at[c.name][0] - base[0]))
        for crate, slot in zip(crates, _free_slots(scene, kind, "robot", len(crates), seen), strict=True):
            position, yaw = perception.pose(crate)
            grasp = plan_grasp(estimate_shape(scene, crate), position, yaw, cfg["grasp_yaw"], base)
            release = [slot[0], slot[1], floor + cfg["release_gap"] + grasp.lift]
            turned = 0.0  # how far the carry turns the item about the vertical
            if grasp.approach == "side":
                reach = SideReach(scene) if reach is None else reach
                transit = max(cfg["arm_transit"], grasp.lift + CARRY_CLEARANCE)
                poses = {it.name: pose for it, pose in zip(scene.items, seen_poses, strict=True)} | dropped
                side = plan_side(reach, crate.name, grasp, release, transit, poses, base)
                primitives += side_pick_and_place(scene, side, crate.name, grasp, release, kind, transit)
                turned = side.place_heading - side.heading
            else:
                primitives += pick_and_place("arm", crate.name, grasp.point, release, kind, cfg["arm_transit"],
                                             grasp.yaw)
            centre = np.array([release[0], release[1], floor + cfg["release_gap"] + crate.half_height])
            dropped[crate.name] = (centre, yaw + turned)
    primitives.append(Primitive("home", (MoveArmHome(),)))
    primitives.append(Primitive("settle", (Settle(),)))
    return Plan(actor="robot", primitives=tuple(primitives))
