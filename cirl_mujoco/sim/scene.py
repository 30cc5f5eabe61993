"""Scene composition shared by every physical task, and the office-supply scene.

Our MJCF (assets/) plus dm_control's Jaco arm and hand, composed with dm_control.mjcf and compiled once
into a plain mujoco.MjModel / MjData. `compose_scene` is the one path every scene takes (office here,
kitchen in kitchen.py, goal reaching in reach.py): a task builds its root MJCF (table, containers,
markers), then `compose_scene` attaches the Jaco, instantiates the stocked items from their templates,
generates the grasp welds and collects every handle into a `Scene`.

Why composition rather than one big XML: the Jaco comes from the installed dm_control package (never
copied), items are instantiated from small templates as many times as the config stocks them, and
the grasp welds are generated per (carrier, item) pair. Everything downstream (controllers, executor,
abstraction) works on the compiled model through the named handles collected in `Scene`, never on
names or MJCF elements.

Grasping is a suction weld: one inactive weld equality per (carrier, item) pair, carrier being the
Jaco hand body or the human-hand mocap body. Attaching activates the weld with the relative pose the
two bodies have at that moment (so nothing jumps); releasing deactivates it and the item falls under
physics. The Jaco fingers stay open; they still collide with the world.
"""

from __future__ import annotations

import copy
import warnings
from collections.abc import Callable
from dataclasses import dataclass

import mujoco
import numpy as np

with warnings.catch_warnings():
    # dm_control probes for an OpenGL backend at import; on a headless machine GLFW warns that there
    # is no display. Nothing here renders, so that one warning is noise.
    warnings.filterwarnings("ignore", message=".*DISPLAY environment variable is missing")
    from dm_control import mjcf
    from dm_control.entities.manipulators import kinova

from cirl_mujoco.paths import asset_path

KINDS = ("paperclip", "staple")
OWNERS = ("human", "robot")
CARRIERS = ("arm", "hand")
ARM_JOINTS = ("joint_1", "joint_2", "joint_3", "joint_4", "joint_5", "joint_6")
FINGER_JOINTS = ("finger_1", "finger_2", "finger_3")
HAND_PROXY_BODY = "hand_proxy"
_ITEM_TEMPLATE = {"human": "office/token.xml", "robot": "office/crate.xml"}
_KIND_RGBA = {"paperclip": (0.55, 0.75, 1.0, 1.0), "staple": (1.0, 0.55, 0.45, 1.0)}
_ARM_PREFIX = "jaco_arm/"
_HAND_PREFIX = "jaco_arm/jaco_hand/"


def _item(name: str, kind: str, units: int, owner: str, xy: list[float]) -> dict:
    return {"name": name, "kind": kind, "units": units, "owner": owner, "xy": xy}


def common_config() -> dict:
    """The sections every scene shares: physics, ik, arm, hand, grasp, executor (see
    `default_scene_config` for what each setting does). Each task's default config starts from a
    fresh copy of this and adds its own layout and plan sections."""
    return {
        "physics": {
            # 4 ms steps with the implicitfast integrator: the Jaco's stiff contacts (solref 0.01)
            # need timestep <= 5 ms; 2 ms gives the same outcomes at half the speed.
            "timestep": 0.004,
            # Control updates at 50 Hz; physics runs 5 steps per update in one mj_step call.
            "control_period": 0.02,
            # MuJoCo island sleeping for bodies at rest (see compose_scene). Off unless a scene
            # config turns it on (the kitchen does: dozens of resting units).
            "sleep": False,
        },
        "ik": {
            "max_iters": 60,
            "tolerance": 1e-3,
            "damping": 1e-3,
            "solver": "daqp",
        },
        "arm": {
            "kp": 8.0,
            "speed_fraction": 0.8,
            "min_move_time": 0.3,
            "position_tolerance": 0.01,
            "joint_tolerance": 0.01,
            "settle_speed": 0.05,
            "settle_timeout": 1.5,
        },
        "hand": {
            "speed": 0.6,
            "min_move_time": 0.2,
        },
        "grasp": {
            "arm_reach": 0.02,
            "hand_reach": 0.03,
            "carry_tolerance": 0.02,
        },
        "executor": {
            "settle_time": 0.3,
            "settle_speed": 0.02,
            "max_settle_time": 2.0,
            # FrameRecorder default: sample every this many physics steps (0: no recording).
            "record_every": 10,
        },
    }


def jaco_layout() -> dict:
    """Where the Jaco stands and rests, shared by every scene: its base at the world origin facing +x,
    and a home pose (joint angles, rad) with the pinch site ~0.35 m in front of the base and 0.25 m
    up, pointing down, touching nothing (at qpos0 the Jaco is folded into itself)."""
    return {"arm_base": [0.0, 0.0, 0.0], "arm_home": [2.97, 3.40, 1.21, -0.30, 1.12, -0.33], "finger_home": 0.3}


def default_scene_config() -> dict:
    """Every tunable of the office scene, as plain TOML-friendly data (the domain spec overrides it).

    Sections: physics (integration), layout (arm base, home pose, stocked items), ik, arm (joint
    tracking), hand (mocap motion), grasp (attach reach), plan (heights used by the office plans),
    executor (tolerances, timeouts, instability checks).
    """
    config = common_config()
    config["layout"] = {
        **jaco_layout(),
        "hand_home": [1.05, 0.0, 0.25],
        # Robot crates: one of 50 and one of 40 units per kind, so each robot action
        # (90,0), (50,50), (0,90) is exactly two pick-and-place moves. Human tokens: one unit each,
        # two per kind so any human action (0,2), (1,1), (2,0) can be made from stock.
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
        "approach_height": 0.08,
        "arm_clearance": 0.008,
        "hand_clearance": 0.004,
        "release_gap": 0.004,
        # Drop-off points relative to the tray centre (x, y): crates on the robot's side of the
        # tray, tokens on the human's, spaced so open fingers clear both neighbours and walls.
        "crate_slots": [[-0.07, -0.075], [-0.07, 0.075]],
        "token_slots": [[0.08, -0.075], [0.08, 0.075]],
        "slot_clearance": 0.05,
    }
    return config


@dataclass(frozen=True)
class Item:
    """One stocked item: a free body carrying `units` units of `kind`.

    owner is who makes it (office: "human" single-unit token, "robot" crate; kitchen: "shared", either
    agent may take it). half_height is the body's half extent along z, so the top face is at
    xpos[2] + half_height while it sits upright.
    """

    name: str
    kind: str
    units: int
    owner: str
    body_id: int
    qpos_adr: int
    dof_adr: int
    half_height: float


@dataclass(frozen=True)
class ItemSpec:
    """What `compose_scene` instantiates: the template's geoms named "shell*" are coloured `rgba`, and
    the z half-size of the one named "shell" is the item's half height; the body rests with its
    bottom face at z = `base_z` (the top of whatever it stands on) at (x, y) = `xy`. The body is
    named `name + "/"` (dm_control's attachment naming), which is also its Rerun entity name."""

    name: str
    kind: str
    units: int
    owner: str
    template: str
    rgba: tuple[float, float, float, float]
    xy: tuple[float, float]
    base_z: float = 0.0


@dataclass(frozen=True)
class Region:
    """An axis-aligned box in world coordinates; a point is inside when lo <= p <= hi."""

    name: str
    lo: np.ndarray
    hi: np.ndarray

    def contains(self, point: np.ndarray) -> bool:
        return bool(np.all(point >= self.lo) and np.all(point <= self.hi))

    def contains_many(self, points: np.ndarray) -> np.ndarray:
        """Boolean mask over points [..., 3]."""
        return np.all((points >= self.lo) & (points <= self.hi), axis=-1)

    @property
    def centre(self) -> np.ndarray:
        return 0.5 * (self.lo + self.hi)

    @property
    def label(self) -> str:
        """For messages: "paperclip tray", "pot", "bin 3"."""
        return self.name.replace("_", " ")


@dataclass
class Scene:
    """The compiled model and data with every handle the controllers and plans need.

    kind names the builder ("office", "kitchen", "reach"). regions maps a key -> Region, the named
    areas where items count (office: tray kind -> the tray's inner floor area extended upward;
    kitchen: "pot" and one "bin_<i>" per ingredient; reach: none). welds maps (carrier, item name)
    -> equality id; carrier_body maps carrier ("arm" | "hand") -> body id holding the weld (no
    "hand" where the scene has no hand proxy). ee_site_id is the Jaco's pinch site (the arm's tool
    point); hand_mocap_id indexes mocap_pos for the human-hand proxy (None: no hand in this scene).
    arm_joint_ids / arm_qpos_adr / arm_dof_adr / arm_actuators index the six arm joints in
    joint_1..joint_6 order; finger_* likewise for the three finger joints. home_qpos is the full qpos
    `reset()` restores. xml and assets are the composed MJCF (as dm_control.mjcf wrote it) and its
    asset files, for tools that load MJCF, e.g. a Rerun logger. extra holds the handles a task's own
    module defines (kitchen.KitchenInfo, reach.ReachInfo; None for office).
    """

    model: mujoco.MjModel
    data: mujoco.MjData
    config: dict
    items: tuple[Item, ...]
    regions: dict[str, Region]
    hand_mocap_id: int | None
    ee_site_id: int
    carrier_body: dict[str, int]
    welds: dict[tuple[str, str], int]
    arm_joint_ids: np.ndarray
    arm_qpos_adr: np.ndarray
    arm_dof_adr: np.ndarray
    arm_actuators: np.ndarray
    finger_qpos_adr: np.ndarray
    finger_dof_adr: np.ndarray
    finger_actuators: np.ndarray
    home_qpos: np.ndarray
    hand_home: np.ndarray | None
    xml: str
    assets: dict[str, bytes]
    kind: str = "office"
    extra: object = None

    @property
    def trays(self) -> dict[str, Region]:
        """The office name for `regions` (kind -> tray)."""
        return self.regions

    @property
    def has_hand(self) -> bool:
        return self.hand_mocap_id is not None

    def item(self, name: str) -> Item:
        for item in self.items:
            if item.name == name:
                return item
        raise KeyError(f"no item named '{name}'")

    def item_pos(self, item: Item) -> np.ndarray:
        return self.data.xpos[item.body_id].copy()

    def ee_pos(self) -> np.ndarray:
        return self.data.site_xpos[self.ee_site_id].copy()

    def hand_pos(self) -> np.ndarray:
        if self.hand_mocap_id is None:
            raise ValueError(f"the {self.kind} scene has no hand proxy")
        return self.data.mocap_pos[self.hand_mocap_id].copy()

    def arm_q(self) -> np.ndarray:
        return self.data.qpos[self.arm_qpos_adr].copy()

    def reset(self) -> None:
        """Back to the home state: arm at home, items in stock, hand proxy home, all welds off."""
        mujoco.mj_resetData(self.model, self.data)
        self.data.qpos[:] = self.home_qpos
        if self.hand_mocap_id is not None:
            self.data.mocap_pos[self.hand_mocap_id] = self.hand_home
        self.data.ctrl[:] = 0.0
        mujoco.mj_forward(self.model, self.data)


def _make_jaco() -> tuple[kinova.JacoArm, kinova.JacoHand]:
    """dm_control's Jaco with its hand on the wrist, every link gravity-compensated.

    gravcomp=1 makes MuJoCo apply each body's weight back as a passive force, so the joint tracking
    loop only has to fight inertia and payload; without it the velocity servos sag under load.
    """
    arm = kinova.JacoArm()
    hand = kinova.JacoHand(use_pinch_site_as_tcp=True)
    for entity in (arm, hand):
        for body in entity.mjcf_model.find_all("body", exclude_attachments=True):
            body.gravcomp = 1.0
    arm.attach(hand, arm.wrist_site)
    return arm, hand


def _attach_arm(root: mjcf.RootElement, base: list[float]) -> kinova.JacoArm:
    arm, _ = _make_jaco()
    frame = root.attach(arm.mjcf_model)
    frame.pos = base
    return arm


def _compile(root: mjcf.RootElement) -> tuple[mujoco.MjModel, str, dict[str, bytes]]:
    xml, assets = root.to_xml_string(), root.get_assets()
    return mujoco.MjModel.from_xml_string(xml, assets), xml, assets


def build_arm_model(config: dict) -> mujoco.MjModel:
    """The Jaco alone at the same base pose as in the scene: the IK solver's scratch model.

    Same entity, same base, so its kinematics equal the scene's arm; it lacks the items' free joints,
    which keeps the IK problem 9-dimensional instead of 57.
    """
    root = mjcf.RootElement(model="jaco_ik")
    _attach_arm(root, config["layout"]["arm_base"])
    return _compile(root)[0]


def load_root(relative: str) -> mjcf.RootElement:
    """An asset MJCF as a dm_control root (its <include>s resolved); MissingAssetError if absent."""
    return mjcf.from_path(str(asset_path(relative)))


def include_hand_proxy(root: mjcf.RootElement) -> None:
    """Merge assets/common/hand_proxy.xml (the human-hand mocap body and its material) into `root`."""
    root.include_copy(load_root("common/hand_proxy.xml"))


def floor_region(
    model: mujoco.MjModel, data: mujoco.MjData, geom: str, name: str, height: float = 0.15
) -> Region:
    """The area above a container's floor geom: its x-y extent, from 5 mm below the floor's top face
    to `height` above it. Items count for the container when their origin lies in it."""
    gid = model.geom(geom).id
    centre, half = data.geom_xpos[gid], model.geom_size[gid]
    top = centre[2] + half[2]
    lo = np.array([centre[0] - half[0], centre[1] - half[1], top - 0.005])
    hi = np.array([centre[0] + half[0], centre[1] + half[1], top + height])
    return Region(name=name, lo=lo, hi=hi)


def _add_items(root: mjcf.RootElement, items: list[ItemSpec]) -> dict[str, float]:
    """Attach one template copy per item on a free joint, resting at base_z; returns half heights."""
    half_heights = {}
    for spec in items:
        model = load_root(spec.template)
        model.model = spec.name
        shell = model.find("geom", "shell")
        for geom in model.find_all("geom"):
            if geom.name and geom.name.startswith("shell"):
                geom.rgba = spec.rgba
        half_height = float(shell.size[2])
        frame = root.attach(model)
        frame.pos = [spec.xy[0], spec.xy[1], spec.base_z + half_height]
        frame.add("freejoint")
        half_heights[spec.name] = half_height
    return half_heights


def _add_welds(root: mjcf.RootElement, items: list[ItemSpec], carrier_body: dict[str, str]) -> None:
    for carrier, body1 in carrier_body.items():
        for spec in items:
            root.equality.add(
                "weld",
                name=f"grasp_{carrier}_{spec.name}",
                body1=body1,
                body2=spec.name + "/",
                active="false",
                solref=[0.01, 1.0],
            )


def compose_scene(
    root: mjcf.RootElement,
    config: dict,
    items: list[ItemSpec],
    regions: Callable[[mujoco.MjModel, mujoco.MjData], dict[str, Region]],
    kind: str,
    extra: Callable[[mujoco.MjModel, mujoco.MjData], object] | None = None,
) -> Scene:
    """Attach the Jaco (config.layout.arm_base) to `root`, add `items` and their grasp welds, compile,
    collect the handles and reset to home (config.layout.arm_home / finger_home / hand_home).

    The hand proxy is used when `root` has a mocap body named "hand_proxy" (see include_hand_proxy);
    then config.layout.hand_home must be given. `regions(model, data)` and `extra(model, data)` are
    called on the compiled model after a forward pass to produce Scene.regions and Scene.extra.
    """
    layout = config["layout"]
    names = [spec.name for spec in items]
    if len(set(names)) != len(names):
        raise ValueError(f"item names must be unique, got {names}")
    has_hand = root.find("body", HAND_PROXY_BODY) is not None
    carrier_names = {"arm": _HAND_PREFIX + "hand"}
    if has_hand:
        carrier_names["hand"] = HAND_PROXY_BODY

    root.option.timestep = config["physics"]["timestep"]
    if config["physics"].get("sleep", False):
        # MuJoCo's island sleeping: bodies at rest stop being integrated and collided until
        # something touches them, a constraint to an awake body (a grasp weld) wakes them, or
        # they are given velocity. Resting stock then costs almost nothing per step.
        root.option.flag.sleep = "enable"
    _attach_arm(root, layout["arm_base"])
    half_heights = _add_items(root, items)
    _add_welds(root, items, carrier_names)
    model, xml, assets = _compile(root)
    data = mujoco.MjData(model)

    scene_items = []
    for spec in items:
        body_id = model.body(spec.name + "/").id
        jnt = model.body_jntadr[body_id]
        scene_items.append(
            Item(
                name=spec.name,
                kind=spec.kind,
                units=spec.units,
                owner=spec.owner,
                body_id=body_id,
                qpos_adr=int(model.jnt_qposadr[jnt]),
                dof_adr=int(model.jnt_dofadr[jnt]),
                half_height=half_heights[spec.name],
            )
        )

    def joint_ids(prefix: str, joint_names: tuple[str, ...]) -> np.ndarray:
        return np.array([model.joint(prefix + n).id for n in joint_names])

    arm_joints = joint_ids(_ARM_PREFIX, ARM_JOINTS)
    finger_joints = joint_ids(_HAND_PREFIX, FINGER_JOINTS)
    home_qpos = model.qpos0.copy()
    home_qpos[model.jnt_qposadr[arm_joints]] = layout["arm_home"]
    home_qpos[model.jnt_qposadr[finger_joints]] = layout["finger_home"]

    mujoco.mj_forward(model, data)
    carrier_body = {carrier: model.body(body).id for carrier, body in carrier_names.items()}
    scene = Scene(
        model=model,
        data=data,
        config=config,
        items=tuple(scene_items),
        regions=regions(model, data),
        hand_mocap_id=int(model.body_mocapid[carrier_body["hand"]]) if has_hand else None,
        ee_site_id=model.site(_HAND_PREFIX + "pinchsite").id,
        carrier_body=carrier_body,
        welds={
            (carrier, spec.name): model.equality(f"grasp_{carrier}_{spec.name}").id
            for carrier in carrier_names
            for spec in items
        },
        arm_joint_ids=arm_joints,
        arm_qpos_adr=model.jnt_qposadr[arm_joints].copy(),
        arm_dof_adr=model.jnt_dofadr[arm_joints].copy(),
        arm_actuators=np.array([model.actuator(_ARM_PREFIX + n).id for n in ARM_JOINTS]),
        finger_qpos_adr=model.jnt_qposadr[finger_joints].copy(),
        finger_dof_adr=model.jnt_dofadr[finger_joints].copy(),
        finger_actuators=np.array([model.actuator(_HAND_PREFIX + n).id for n in FINGER_JOINTS]),
        home_qpos=home_qpos,
        hand_home=np.array(layout["hand_home"], dtype=float) if has_hand else None,
        xml=xml,
        assets=assets,
        kind=kind,
        extra=None if extra is None else extra(model, data),
    )
    scene.reset()
    return scene


# --- the office scene ---------------------------------------------------------------------------


def _check_items(items: list[dict]) -> None:
    """Kinds, owners and units of the office's stocked items (compose_scene checks the names)."""
    for entry in items:
        if entry["kind"] not in KINDS:
            raise ValueError(f"item '{entry['name']}': kind must be one of {KINDS}, got {entry['kind']!r}")
        if entry["owner"] not in OWNERS:
            raise ValueError(f"item '{entry['name']}': owner must be one of {OWNERS}")
        if not isinstance(entry["units"], int) or entry["units"] < 1:
            raise ValueError(f"item '{entry['name']}': units must be a positive integer")


def build_scene(config: dict | None = None) -> Scene:
    """Compose, compile and reset the office scene. A missing asset raises MissingAssetError."""
    config = copy.deepcopy(default_scene_config() if config is None else config)
    layout = config["layout"]
    _check_items(layout["items"])
    items = [
        ItemSpec(
            name=entry["name"],
            kind=entry["kind"],
            units=entry["units"],
            owner=entry["owner"],
            template=_ITEM_TEMPLATE[entry["owner"]],
            rgba=_KIND_RGBA[entry["kind"]],
            xy=(entry["xy"][0], entry["xy"][1]),
        )
        for entry in layout["items"]
    ]
    root = load_root("office/table.xml")
    include_hand_proxy(root)

    def trays(model: mujoco.MjModel, data: mujoco.MjData) -> dict[str, Region]:
        # Inner floor area of each tray, from its floor geom, extended 15 cm up: where items count.
        return {kind: floor_region(model, data, f"{kind}_tray_floor", f"{kind}_tray") for kind in KINDS}

    return compose_scene(root, config, items, trays, kind="office")
