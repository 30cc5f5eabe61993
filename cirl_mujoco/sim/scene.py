"""Scene composition shared by every physical task: our MJCF plus dm_control's Jaco, compiled once.

`compose_scene` is the one path every scene takes (the office, the kitchen and the goal-reaching
scenes are built by their domains in cirl_mujoco/domains): a task builds its root MJCF (table,
containers, markers), then `compose_scene` attaches the Jaco, instantiates the stocked items from
their templates with their physical properties, generates the hand proxy's attachment welds and
collects every handle into a `Scene`.

Grasping is physical on the robot's side: nothing attaches an item to the Jaco. Its three fingers
close on the item through their own velocity actuators and the item is held by contact and friction
alone (controllers.Fingers, executor.Grasp). To make that work and fail honestly:
- every item geom has contact priority 1, so a contact with an item takes the item's friction,
  condim, solref and solimp, never the larger friction of the finger it touches (MuJoCo otherwise
  mixes frictions by taking the maximum, and lowering an item's friction would change nothing);
- items carry the Jaco hand's own hard contact settings (solref 0.01, solimp 0.99/0.999/0.001) and
  torsional friction (condim 4);
- friction cones are elliptic with impratio 10 (pyramidal cones let a held box slide out, see
  docs/physics.md for the measurements).
The human-hand proxy stands in for a person: it keeps a kinematic attachment (a weld equality to the
item it carries, switched on at the present relative pose), but it has collision geometry, and what
it releases falls and settles under physics.
"""

from __future__ import annotations

import warnings
from collections.abc import Callable
from dataclasses import dataclass, field

import mujoco
import numpy as np

with warnings.catch_warnings():
    # dm_control probes for an OpenGL backend at import; on a headless machine GLFW warns that there
    # is no display. Nothing here renders, so that one warning is noise.
    warnings.filterwarnings("ignore", message=".*DISPLAY environment variable is missing")
    from dm_control import mjcf
    from dm_control.entities.manipulators import kinova

from cirl_mujoco.paths import asset_path

ARM_JOINTS = ("joint_1", "joint_2", "joint_3", "joint_4", "joint_5", "joint_6")
FINGER_JOINTS = ("finger_1", "finger_2", "finger_3")
FINGER_GEOMS = tuple(f"finger_{part}_{i}" for i in (1, 2, 3) for part in ("knuckle", "tip"))
HAND_PROXY_BODY = "hand_proxy"
ARM_PREFIX = "jaco_arm/"
HAND_PREFIX = "jaco_arm/jaco_hand/"
# The Jaco hand's own contact softness (dm_control's kinova/common.xml), given to every item so a
# contact between a finger and an item is as hard as the hand was tuned for.
ITEM_SOLREF = (0.01, 1.0)
ITEM_SOLIMP = (0.99, 0.999, 0.001, 0.5, 2.0)
CONES = {"elliptic": "elliptic", "pyramidal": "pyramidal"}
CONTROLLERS = ("diff-ik", "osc")
DEFAULT_IK_SOLVER = "daqp"  # the placement IK's QP solver (mink through qpsolvers)


def common_config() -> dict:
    """The sections every scene shares (each task's default config starts from a fresh copy).

    physics: integration and contact model. ik: placement IK (no motion uses it). arm: Cartesian
    tracking (controllers.CartesianArm). human: how often the hand proxy fumbles a take.
    fingers: the Jaco fingers' velocity commands and when a grasp counts as closed. hand: the human
    hand proxy's motion. grasp: reach of the hand proxy's attachment, what counts as holding.
    executor: settling, tolerances, frame recording. readback: when an item counts as at rest.
    items: the stocked items' physical properties (scaled per item by scene randomization).
    """
    return {
        # How the arm tracks its Cartesian segments (CONTROLLERS): "diff-ik", differential IK into
        # the Jaco's velocity servos (kv 500), or "osc", operational-space torque control with the
        # servos turned into torque motors (controllers.OperationalSpaceArm).
        "controller": "diff-ik",
        "physics": {
            # 4 ms steps with the implicitfast integrator: the Jaco's stiff contacts (solref 0.01)
            # need timestep <= 5 ms; 2 ms gives the same outcomes at half the speed.
            "timestep": 0.004,
            # Control updates at 50 Hz; physics runs the steps between updates in one mj_step call.
            "control_period": 0.02,
            # MuJoCo island sleeping for bodies at rest. Off unless a scene turns it on.
            "sleep": False,
            "cone": "elliptic",
            "impratio": 10.0,
            "noslip_iterations": 0,
            # Simulated seconds the composed scene settles before its state becomes the home state.
            "settle_at_build": 1.0,
        },
        "ik": {
            # Placement IK (controllers.PlacementIK: putting the arm at a point at once).
            "max_iters": 60,
            "tolerance": 1e-3,
            "damping": 1e-3,
            "solver": DEFAULT_IK_SOLVER,
        },
        "arm": {
            # Differential IK gains: twist = feed-forward + gain * error (1/s), per control update.
            "position_gain": 20.0,
            "orientation_gain": 10.0,
            # Damped least squares: (J Jᵀ + damping I)⁻¹.
            "damping": 1e-4,
            # Peak tool-point speeds (m/s) of min-jerk Cartesian segments: travel in free space,
            # approach (the last vertical segment down to a grasp or a drop), and with an item.
            "travel_speed": 0.25,
            "approach_speed": 0.1,
            "carry_speed": 0.2,
            "min_move_time": 0.3,
            # A move has arrived when the tool point is this close (m) and the arm this still.
            "position_tolerance": 0.004,
            "settle_speed": 0.05,
            # Time allowed after the segment's nominal end before the move is a timeout (s).
            "settle_timeout": 1.5,
            # controller "osc": the tool point's closed-loop natural frequency (rad/s) in position
            # and in orientation, their damping ratio, and the joints' own viscous damping (N·m·s/rad,
            # applied by the motors at every physics step).
            "osc_frequency": 15.0,
            "osc_orientation_frequency": 10.0,
            "osc_damping_ratio": 1.0,
            "osc_joint_damping": 5.0,
        },
        "fingers": {
            # Finger velocity commands (rad/s) to close and open; the actuators' force limit caps
            # the grip (dm_control tuned them to about 25 N).
            "close": 2.0,
            "open": -2.0,
            # Once closed, each finger is held as a spring `squeeze` rad past where it stopped, with
            # ctrl = squeeze_gain * (error): a torque of kv (10) * 0.6 * 0.15 = 0.9 N·m at rest,
            # below the 1 N·m force limit so a finger pushed back squeezes harder (controllers.Fingers).
            "squeeze": 0.15,
            "squeeze_gain": 0.6,
            # A close/open is finished when every finger has been slower than still_speed (rad/s)
            # for still_time (s), after at least min_time; a timeout after max_time.
            "still_speed": 0.02,
            "still_time": 0.1,
            "min_time": 0.2,
            "max_time": 3.0,
            # The opening (rad) the fingers rest at between grasps.
            "home": 0.3,
        },
        "hand": {
            "speed": 0.6,
            "min_move_time": 0.2,
        },
        "human": {
            # The share of the hand proxy's takes that fail physically, a miss or a drop with equal
            # probability (randomization.HandFumble): 0, the hand never fails; a person does.
            "fumble_rate": 0.0,
        },
        "grasp": {
            # The hand proxy attaches an item when its palm is within this distance of the item's top.
            "hand_reach": 0.03,
            # The Jaco holds an item while at least this many finger geoms touch it ...
            "min_finger_contacts": 2,
            # ... and the item stays within this distance (m) of where it sat in the hand at grasp.
            "carry_tolerance": 0.02,
        },
        "executor": {
            # A settle lasts at least settle_time and ends once every free body has rested over the
            # read-back's window (sim/rest.py); a timeout after max_settle_time.
            "settle_time": 0.3,
            "max_settle_time": 2.0,
            # After a failed step the hand opens and the arm retreats to this height (m) before home.
            "retreat_height": 0.15,
            # FrameRecorder default: sample every this many physics steps (0: no recording).
            "record_every": 10,
        },
        "readback": {
            # A body is at rest when, over rest_window (s, at least 0.1: five control updates, so
            # a vibration at the control period cannot alias), it moved slower than rest_speed
            # (m/s) and turned slower than rest_angular_speed (rad/s): under 1 mm and 0.6 degrees
            # in 0.1 s (sim/rest.py). The executor's settle and the read-back share these.
            "rest_speed": 0.01,
            "rest_angular_speed": 0.1,
            "rest_window": 0.1,
            # A container whose floor tilts more than this from level holds nothing.
            "upright_tilt_deg": 30.0,
        },
        "items": {
            # Sliding friction of every item's surfaces (items have contact priority, so this is the
            # friction of any contact they make), and a factor on every item's template mass.
            "friction": 1.0,
            "mass_scale": 1.0,
        },
    }


def jaco_layout() -> dict:
    """Where the Jaco stands and rests, shared by every scene: its base at the world origin facing +x,
    and a home pose (joint angles, rad) with the pinch site ~0.35 m in front of the base and 0.25 m
    up, pointing down, touching nothing (at qpos0 the Jaco is folded into itself)."""
    return {"arm_base": [0.0, 0.0, 0.0], "arm_home": [2.97, 3.40, 1.21, -0.30, 1.12, -0.33]}


@dataclass(frozen=True)
class ItemSpec:
    """What `compose_scene` instantiates: the template's geoms named "shell*" are coloured `rgba`; the
    box geom named "shell" gives the item's half extents; the body rests with its bottom face at
    z = `base_z` at (x, y) = `xy`, turned by `yaw` (rad) about z. Every colliding geom gets
    `friction` and the item contact settings; every geom mass is multiplied by `mass_scale`.
    The body is named `name + "/"` (dm_control's attachment naming), also its Rerun entity name.
    `shape` and `size`, when given, replace the shell's geom type and MuJoCo size (and those of the
    template's other "shell*" geoms, its visual copies): "box" (half extents), "cylinder" (radius,
    half height) or "sphere" (radius), standing on its base (sim/objects.py draws them)."""

    name: str
    kind: str
    units: int
    owner: str
    template: str
    rgba: tuple[float, float, float, float]
    xy: tuple[float, float]
    yaw: float = 0.0
    base_z: float = 0.0
    friction: float = 1.0
    mass_scale: float = 1.0
    shape: str | None = None
    size: tuple[float, ...] | None = None


# Half extents (x, y, z) of a shell geom's bounding box, from its MuJoCo type and size.
_HALF_EXTENTS = {
    "box": lambda size: np.asarray(size[:3], dtype=float),
    "cylinder": lambda size: np.array([size[0], size[0], size[1]], dtype=float),
    "sphere": lambda size: np.full(3, float(size[0])),
}
SHAPES = tuple(_HALF_EXTENTS)
_ROUND = ("cylinder", "sphere")


@dataclass(frozen=True)
class Item:
    """One stocked item in the compiled model: a free body carrying `units` units of `kind`.

    owner says who takes it (office: "human" token, "robot" crate; kitchen: "shared"). half_size is
    the half extents of the shell's bounding box in the body frame; geoms are the body's colliding
    geom ids; shell_geom is the shell's geom id (its type and size are what a perception system would
    report of the item's shape, sim/grasp_planner.py).
    """

    name: str
    kind: str
    units: int
    owner: str
    body_id: int
    qpos_adr: int
    dof_adr: int
    half_size: np.ndarray
    geoms: tuple[int, ...]
    shell_geom: int

    @property
    def half_height(self) -> float:
        return float(self.half_size[2])


@dataclass(frozen=True)
class ContainerSpec:
    """A container the task's root MJCF defines (a tray, the pot, a bin): its body, the box geom that
    is its inner floor, and how high above that floor (m) an item may still count as inside."""

    name: str
    body: str
    floor_geom: str
    depth: float


@dataclass(frozen=True)
class Container:
    """A container in the compiled model. Everything about where it is comes from the physics state
    *now* (data.geom_xpos / geom_xmat of its floor), so a container that was moved, pushed or
    randomised is read where it is, never where it was built."""

    name: str
    body_id: int
    floor_geom: int
    geoms: frozenset[int]
    half_extent: np.ndarray  # floor half-size (x, y, z) in the floor geom's frame
    depth: float

    @property
    def label(self) -> str:
        """For messages: "paperclip tray", "pot", "bin 3"."""
        return self.name.replace("_", " ")

    def local(self, data: mujoco.MjData, points: np.ndarray) -> np.ndarray:
        """Points [..., 3] in the floor geom's frame (origin at the floor box's centre)."""
        centre = data.geom_xpos[self.floor_geom]
        rotation = data.geom_xmat[self.floor_geom].reshape(3, 3)
        return (np.asarray(points, dtype=float) - centre) @ rotation

    def holds_point(self, data: mujoco.MjData, points: np.ndarray, margin: float = 0.0) -> np.ndarray:
        """Whether each point [..., 3] lies above the inner floor (shrunk by `margin` at the edges),
        between the floor's top face and `depth` above it."""
        p = self.local(data, points)
        hx, hy, hz = self.half_extent
        return (
            (np.abs(p[..., 0]) <= hx - margin)
            & (np.abs(p[..., 1]) <= hy - margin)
            & (p[..., 2] >= hz - 0.005)
            & (p[..., 2] <= hz + self.depth)
        )

    def normal(self, data: mujoco.MjData) -> np.ndarray:
        """The floor's up axis in the world (3,): (0, 0, 1) for a container standing level."""
        return data.geom_xmat[self.floor_geom].reshape(3, 3)[:, 2].copy()

    def floor_top(self, data: mujoco.MjData) -> float:
        """World height of the floor's top face at its centre."""
        rotation = data.geom_xmat[self.floor_geom].reshape(3, 3)
        return float((data.geom_xpos[self.floor_geom] + rotation[:, 2] * self.half_extent[2])[2])

    def to_world(self, data: mujoco.MjData, local_xy) -> np.ndarray:
        """A point on the floor's top face given in the floor's x-y frame -> world (3,)."""
        rotation = data.geom_xmat[self.floor_geom].reshape(3, 3)
        local = np.array([local_xy[0], local_xy[1], self.half_extent[2]], dtype=float)
        return data.geom_xpos[self.floor_geom] + rotation @ local

    def yaw(self, data: mujoco.MjData) -> float:
        rotation = data.geom_xmat[self.floor_geom].reshape(3, 3)
        return float(np.arctan2(rotation[1, 0], rotation[0, 0]))


@dataclass
class Scene:
    """The compiled model and data with every handle controllers, plans and read-back need.

    kind names the builder ("office", "kitchen", "reach"). containers maps a name -> Container.
    hand_welds maps item name -> the equality id of the hand proxy's attachment weld (empty without a
    hand proxy); no equality constraint of any kind involves an arm body. finger_geoms are the Jaco's
    six finger geoms; arm_geoms every geom of the arm and hand; hand_geoms the hand proxy's.
    ee_site_id is the Jaco's pinch site (the tool point); hand_mocap_id indexes mocap_pos for the
    hand proxy and hand_body_id is its body (both None: no hand in this scene). arm_* and finger_*
    index joints, dofs and actuators in
    joint_1..joint_6 / finger_1..finger_3 order. home_qpos is the full qpos `reset()` restores.
    xml and assets are the composed MJCF, for tools that load MJCF (the Rerun logger). extra holds
    the handles a task's own module defines. config is the scene config the scene was built from.
    """

    model: mujoco.MjModel
    data: mujoco.MjData
    config: dict
    items: tuple[Item, ...]
    containers: dict[str, Container]
    hand_mocap_id: int | None
    hand_body_id: int | None
    ee_site_id: int
    hand_welds: dict[str, int]
    finger_geoms: frozenset[int]
    arm_geoms: frozenset[int]
    hand_geoms: frozenset[int]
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
    kind: str
    extra: object = None
    _items_by_name: dict = field(default_factory=dict, repr=False)
    _scratch: dict = field(default_factory=dict, repr=False)

    def __post_init__(self):
        self._items_by_name = {item.name: item for item in self.items}

    def scratch(self, purpose: str) -> mujoco.MjData:
        """A spare mjData of this model for `purpose`, made once: for look-aheads on a copy of the
        state (the read-back's awake collision pass, its rest watch), which would otherwise allocate
        a new mjData on every read. Whoever takes it overwrites all of it first."""
        if purpose not in self._scratch:
            self._scratch[purpose] = mujoco.MjData(self.model)
        return self._scratch[purpose]

    @property
    def has_hand(self) -> bool:
        return self.hand_mocap_id is not None

    def item(self, name: str) -> Item:
        try:
            return self._items_by_name[name]
        except KeyError:
            raise KeyError(f"no item named '{name}'") from None

    def item_pos(self, item: Item) -> np.ndarray:
        return self.data.xpos[item.body_id].copy()

    def item_yaw(self, item: Item) -> float:
        rotation = self.data.xmat[item.body_id].reshape(3, 3)
        return float(np.arctan2(rotation[1, 0], rotation[0, 0]))

    def ee_pos(self) -> np.ndarray:
        return self.data.site_xpos[self.ee_site_id].copy()

    def ee_yaw(self) -> float:
        rotation = self.data.site_xmat[self.ee_site_id].reshape(3, 3)
        return float(np.arctan2(rotation[1, 0], rotation[0, 0]))

    def hand_pos(self) -> np.ndarray:
        if self.hand_mocap_id is None:
            raise ValueError(f"the {self.kind} scene has no hand proxy")
        return self.data.mocap_pos[self.hand_mocap_id].copy()

    def arm_q(self) -> np.ndarray:
        return self.data.qpos[self.arm_qpos_adr].copy()

    def reset(self) -> None:
        """Back to the built state: arm at home, items and containers where built, hand proxy home,
        every attachment off, all velocities zero."""
        mujoco.mj_resetData(self.model, self.data)
        self.data.qpos[:] = self.home_qpos
        if self.hand_mocap_id is not None:
            self.data.mocap_pos[self.hand_mocap_id] = self.hand_home
        self.data.ctrl[:] = 0.0
        mujoco.mj_forward(self.model, self.data)


def _make_jaco() -> tuple[kinova.JacoArm, kinova.JacoHand]:
    """dm_control's Jaco with its hand on the wrist, every link gravity-compensated.

    gravcomp=1 makes MuJoCo apply each body's weight back as a passive force, so the velocity servos
    only fight inertia and payload; without it they sag under load. dm_control's Jaco files disable
    MuJoCo's native convex collider (falling back to the legacy libccd); it is switched back on,
    MuJoCo's default. With libccd and 4.5 cm crates the finger contacts of a held crate were seen to
    vanish for a step and the crate fell; on the shipped 4 cm crates the two colliders measure
    alike (scripts/bench_grasp.py, docs/physics.md).
    """
    arm = kinova.JacoArm()
    hand = kinova.JacoHand(use_pinch_site_as_tcp=True)
    for entity in (arm, hand):
        entity.mjcf_model.option.flag.nativeccd = "enable"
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
    """The Jaco alone at the same base pose as in the scene: the placement IK's scratch model.

    Same entity, same base, so its kinematics equal the scene's arm; it lacks the items' free joints,
    which keeps the IK problem 9-dimensional.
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


def yaw_quat(yaw: float) -> list[float]:
    """MuJoCo (w, x, y, z) quaternion of a rotation by `yaw` about world z."""
    return [float(np.cos(yaw / 2)), 0.0, 0.0, float(np.sin(yaw / 2))]


def _add_items(root: mjcf.RootElement, items: list[ItemSpec]) -> dict[str, np.ndarray]:
    """Attach one template copy per item on a free joint, with its physical properties; returns
    each item's shell half extents (of its bounding box)."""
    half_sizes = {}
    for spec in items:
        model = load_root(spec.template)
        model.model = spec.name
        shell = model.find("geom", "shell")
        for geom in model.find_all("geom"):
            if geom.name and geom.name.startswith("shell"):
                geom.rgba = spec.rgba
                if spec.shape is not None:
                    geom.type, geom.size = spec.shape, list(spec.size)
            if geom.mass is not None:
                geom.mass = float(geom.mass) * spec.mass_scale
            if geom.contype != 0 or geom.conaffinity != 0:
                geom.priority = 1
                # Round items also resist rolling (condim 6, rolling friction 0.1 mm: a 2 cm ball
                # rolling at 1 cm/s stops in about 0.3 s); without it a released ball rolls on.
                geom.condim = 6 if spec.shape in _ROUND else 4
                geom.friction = [spec.friction, 0.005, 0.0001]
                geom.solref = list(ITEM_SOLREF)
                geom.solimp = list(ITEM_SOLIMP)
        shape = shell.type or "sphere"  # MJCF's default geom type
        if shape not in _HALF_EXTENTS:
            raise ValueError(f"item '{spec.name}': its shell must be one of {', '.join(SHAPES)}, got a {shape}")
        half = _HALF_EXTENTS[shape](shell.size)
        frame = root.attach(model)
        frame.pos = [spec.xy[0], spec.xy[1], spec.base_z + half[2]]
        frame.quat = yaw_quat(spec.yaw)
        frame.add("freejoint")
        half_sizes[spec.name] = half
    return half_sizes


def _add_hand_welds(root: mjcf.RootElement, items: list[ItemSpec]) -> None:
    for spec in items:
        root.equality.add(
            "weld",
            name=f"hand_holds_{spec.name}",
            body1=HAND_PROXY_BODY,
            body2=spec.name + "/",
            active="false",
            solref=[0.01, 1.0],
        )


def _set_physics_options(root: mjcf.RootElement, physics: dict) -> None:
    root.option.timestep = physics["timestep"]
    root.option.cone = CONES[physics["cone"]]
    root.option.impratio = physics["impratio"]
    root.option.noslip_iterations = int(physics["noslip_iterations"])
    # Nothing reads the Jaco's six joint-torque sensors, and computing them costs MuJoCo an extra
    # dynamics pass (mj_rnePostConstraint) every step, 9% of a step mid-carry; sensors feed nothing
    # back, so the motion is the same bit for bit without them.
    root.option.flag.sensor = "disable"
    if physics["sleep"]:
        # MuJoCo's island sleeping: bodies at rest stop being integrated and collided until
        # something touches them. The read-back takes its contacts from an awake copy (readback.py).
        root.option.flag.sleep = "enable"


def compose_scene(
    root: mjcf.RootElement,
    config: dict,
    items: list[ItemSpec],
    containers: list[ContainerSpec],
    kind: str,
    extra: Callable[[mujoco.MjModel, mujoco.MjData], object] | None = None,
) -> Scene:
    """Attach the Jaco (config.layout.arm_base) to `root`, add `items` and the hand proxy's welds,
    compile, collect the handles and reset to home (config.layout.arm_home, fingers.home,
    layout.hand_home).

    The hand proxy is used when `root` has a mocap body named "hand_proxy" (see include_hand_proxy);
    then config.layout.hand_home must be given. `extra(model, data)` is called on the compiled model
    after a forward pass to produce Scene.extra.
    """
    layout = config["layout"]
    names = [spec.name for spec in items]
    if len(set(names)) != len(names):
        raise ValueError(f"item names must be unique, got {names}")
    has_hand = root.find("body", HAND_PROXY_BODY) is not None
    _set_physics_options(root, config["physics"])
    _attach_arm(root, layout["arm_base"])
    half_sizes = _add_items(root, items)
    if has_hand:
        _add_hand_welds(root, items)
    model, xml, assets = _compile(root)
    arm_actuators = np.array([model.actuator(ARM_PREFIX + n).id for n in ARM_JOINTS])
    if config["controller"] == "osc":
        _torque_motors(model, arm_actuators, config["arm"]["osc_joint_damping"])
    data = mujoco.MjData(model)

    def body_geoms(body_id: int, colliding_only: bool = True) -> tuple[int, ...]:
        return tuple(
            g
            for g in range(model.ngeom)
            if model.geom_bodyid[g] == body_id
            and (not colliding_only or model.geom_contype[g] or model.geom_conaffinity[g])
        )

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
                half_size=half_sizes[spec.name],
                geoms=body_geoms(body_id),
                shell_geom=model.geom(f"{spec.name}/shell").id,
            )
        )
    scene_containers = {}
    for spec in containers:
        body_id = model.body(spec.body).id
        floor = model.geom(spec.floor_geom).id
        scene_containers[spec.name] = Container(
            name=spec.name,
            body_id=body_id,
            floor_geom=floor,
            geoms=frozenset(body_geoms(body_id)),
            half_extent=model.geom_size[floor].copy(),
            depth=float(spec.depth),
        )

    def joint_ids(prefix: str, joint_names: tuple[str, ...]) -> np.ndarray:
        return np.array([model.joint(prefix + n).id for n in joint_names])

    arm_joints = joint_ids(ARM_PREFIX, ARM_JOINTS)
    finger_joints = joint_ids(HAND_PREFIX, FINGER_JOINTS)
    home_qpos = model.qpos0.copy()
    home_qpos[model.jnt_qposadr[arm_joints]] = layout["arm_home"]
    home_qpos[model.jnt_qposadr[finger_joints]] = config["fingers"]["home"]
    arm_bodies = [b for b in range(model.nbody) if model.body(b).name.startswith(ARM_PREFIX)]
    hand_body = model.body(HAND_PROXY_BODY).id if has_hand else None

    mujoco.mj_forward(model, data)
    scene = Scene(
        model=model,
        data=data,
        config=config,
        items=tuple(scene_items),
        containers=scene_containers,
        hand_mocap_id=int(model.body_mocapid[hand_body]) if has_hand else None,
        hand_body_id=hand_body,
        ee_site_id=model.site(HAND_PREFIX + "pinchsite").id,
        hand_welds={spec.name: model.equality(f"hand_holds_{spec.name}").id for spec in items} if has_hand else {},
        finger_geoms=frozenset(model.geom(HAND_PREFIX + name).id for name in FINGER_GEOMS),
        arm_geoms=frozenset(g for b in arm_bodies for g in body_geoms(b)),
        hand_geoms=frozenset(body_geoms(hand_body)) if has_hand else frozenset(),
        arm_qpos_adr=model.jnt_qposadr[arm_joints].copy(),
        arm_dof_adr=model.jnt_dofadr[arm_joints].copy(),
        arm_actuators=arm_actuators,
        finger_qpos_adr=model.jnt_qposadr[finger_joints].copy(),
        finger_dof_adr=model.jnt_dofadr[finger_joints].copy(),
        finger_actuators=np.array([model.actuator(HAND_PREFIX + n).id for n in FINGER_JOINTS]),
        home_qpos=home_qpos,
        hand_home=np.array(layout["hand_home"], dtype=float) if has_hand else None,
        xml=xml,
        assets=assets,
        kind=kind,
        extra=None,
    )
    scene.reset()
    _settle_built_scene(scene)
    if extra is not None:
        scene.extra = extra(model, data)
    return scene


def _torque_motors(model: mujoco.MjModel, actuators: np.ndarray, damping: float) -> None:
    """Turn the Jaco's arm velocity servos into torque motors for operational-space control: force =
    ctrl − damping · q̇, ctrl limited to the servos' own force range (±30.5 N·m on the big joints,
    ±6.8 on the small). The damping acts at every physics step, where a controller updated at 50 Hz
    cannot."""
    for a in actuators:
        model.actuator_gaintype[a] = mujoco.mjtGain.mjGAIN_FIXED
        model.actuator_gainprm[a, :] = 0.0
        model.actuator_gainprm[a, 0] = 1.0
        model.actuator_biastype[a] = mujoco.mjtBias.mjBIAS_AFFINE
        model.actuator_biasprm[a, :] = 0.0
        model.actuator_biasprm[a, 2] = -damping
        model.actuator_ctrlrange[a] = model.actuator_forcerange[a]
        model.actuator_ctrllimited[a] = 1


def _settle_built_scene(scene: Scene) -> None:
    """Let the composed scene come to rest and make that the state `reset()` returns to.

    Items are composed exactly touching what they stand on, and randomised ones a little off it;
    until physics has run there is no contact to rest on. A second of simulation with every servo
    holding still settles them, after which the read-back sees resting items with their contacts.
    """
    m, d = scene.model, scene.data
    steps = max(1, round(scene.config["physics"]["settle_at_build"] / m.opt.timestep))
    mujoco.mj_step(m, d, nstep=steps)
    scene.home_qpos = d.qpos.copy()
    scene.home_qpos[scene.arm_qpos_adr] = scene.config["layout"]["arm_home"]
    scene.home_qpos[scene.finger_qpos_adr] = scene.config["fingers"]["home"]
    scene.reset()
