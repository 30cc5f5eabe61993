"""Runs one motion plan in physics until it is done or fails, then says how it went from the read-back.

A plan is a sequence of primitives, each a short list of steps:
  pick   above the item, straight down, close the fingers (or attach the hand proxy), straight up;
  place  over the drop point, straight down, open the fingers (or let go), straight up;
  move   the tool point to a point (goal reaching), or put the arm there at once;
  home   back to the home pose;  settle  wait until every item is at rest.
The executor steps physics in chunks of `control_period / timestep` steps between control updates
(mujoco.mj_step with nstep), which keeps Python out of the inner loop.

Nothing is assumed. A pick succeeds when, after the lift, the item is touched by at least
`grasp.min_finger_contacts` finger geoms and sits where it sat in the hand when the fingers closed;
while carried, an item that moves more than `grasp.carry_tolerance` in the hand has been dropped.
After any failed step the hand opens, the arm retreats straight up and goes home, and the scene
settles, so what is read back is wherever things came to rest. Status, in the order decided:
  unstable   a MuJoCo warning (bad qacc/qpos/qvel, full contact or constraint buffers), a NaN, or
             MuJoCo resetting the simulation; nothing after it can be trusted;
  timeout    the arm did not reach a target in time (or the placement IK failed), or items did
             not come to rest;
  missed     a pick did not end with the item in the hand;
  dropped    a carried item left the hand before it was placed;
  misplaced  every step went as planned, but the read-back disagrees with the plan's intent: an
             item it placed does not rest in its container, or an item it did not touch changed
             container;
  ok         every step went as planned and the read-back (sim/readback.py) shows exactly the
             intended outcome.
"""

from __future__ import annotations

import operator
import time
from collections import deque
from dataclasses import dataclass, field

import mujoco
import numpy as np

from cirl_mujoco.sim.controllers import CartesianArm, Fingers, HandProxy, PlacementIK, distance
from cirl_mujoco.sim.osc import OperationalSpaceArm
from cirl_mujoco.sim.readback import Placement, placements
from cirl_mujoco.sim.recorder import FrameRecorder
from cirl_mujoco.sim.rest import Poses, RestRule
from cirl_mujoco.sim.scene import Item, Scene

_UNSTABLE_WARNINGS = (
    mujoco.mjtWarning.mjWARN_BADQACC,
    mujoco.mjtWarning.mjWARN_BADQVEL,
    mujoco.mjtWarning.mjWARN_BADQPOS,
    mujoco.mjtWarning.mjWARN_BADCTRL,
    mujoco.mjtWarning.mjWARN_CONTACTFULL,
    mujoco.mjtWarning.mjWARN_CNSTRFULL,
)
STATUSES = ("ok", "timeout", "missed", "dropped", "misplaced", "unstable")
PRIMITIVE_KINDS = ("pick", "place", "move", "home", "settle")
SPEEDS = ("travel", "approach", "carry")
# scene.controller -> how the arm tracks its segments (sim.scene.CONTROLLERS).
ARM_CONTROLLERS = {"diff-ik": CartesianArm, "osc": OperationalSpaceArm}
# A joint-space move: no joint faster than this fraction of its velocity limit, and it has arrived
# when every joint is within JOINT_TOLERANCE (rad) of its goal and the arm is still.
JOINT_SPEED = 0.7
JOINT_TOLERANCE = 0.005
# After a failed side grasp the tool backs out this far (m) along its approach axis before going up:
# the open fingers clear an item up to 6 cm across.
SIDE_RETREAT = 0.08


# --- steps --------------------------------------------------------------------------------------


@dataclass(frozen=True)
class MoveArm:
    """A straight segment of the pinch site to `target` (world, m), tool axis down, turning to `yaw`
    (rad about z; None keeps the present yaw), at the configured `speed` ("travel", "approach",
    "carry"). With `rotation` (the tool orientation's 3x3 matrix, row by row: a side grasp's) the
    tool holds that orientation instead, which a MoveArmJoints must have reached."""

    target: tuple[float, float, float]
    yaw: float | None = None
    speed: str = "travel"
    rotation: tuple[float, ...] | None = None


@dataclass(frozen=True)
class MoveArmJoints:
    """A minimum-jerk joint-space move of the arm to the joint angles `q` (rad, joint_1..joint_6),
    no joint faster than JOINT_SPEED of its limit, arriving within JOINT_TOLERANCE and still; the tool
    then has orientation `rotation` (3x3 row by row; None: pointing down), which the MoveArm steps
    after it hold. For turning the tool, which no Cartesian segment does (sim/side_grasp.py)."""

    q: tuple[float, ...]
    rotation: tuple[float, ...] | None = None


@dataclass(frozen=True)
class MoveArmHome:
    """A straight segment back to the home tool pose (the arm's home joint angles give it)."""

    speed: str = "travel"


@dataclass(frozen=True)
class PlaceArm:
    """Put the pinch site at `target` (tool axis down) at once: joint angles from the placement IK
    solved from the home pose, written into qpos with zero velocity, no simulated time spent. For
    starting a phase at a given point (the goal-reaching deployment start cell); the hand must hold
    nothing. IK failure: timeout."""

    target: tuple[float, float, float]


@dataclass(frozen=True)
class MoveHand:
    """Bring the hand proxy's palm to `target` (world, m) on a straight line."""

    target: tuple[float, float, float]


@dataclass(frozen=True)
class Grasp:
    """`carrier` ("arm" | "hand") takes `item`: the Jaco closes its fingers on it; the hand proxy
    attaches it (its palm must be within grasp.hand_reach of the item's top)."""

    carrier: str
    item: str


@dataclass(frozen=True)
class Release:
    """`carrier` lets go: the Jaco opens its fingers; the hand proxy detaches."""

    carrier: str


@dataclass(frozen=True)
class Settle:
    """Hold still until every item and container is at rest (at least executor.settle_time)."""


Step = MoveArm | MoveArmJoints | MoveArmHome | PlaceArm | MoveHand | Grasp | Release | Settle


@dataclass(frozen=True)
class Primitive:
    """One reported unit of a plan: `kind` (PRIMITIVE_KINDS), its steps, the item it handles and,
    for a place, the container the item must end in; `approach` "side" marks a side grasp's pick
    and place (sim/side_grasp.py; None: from above, or not the arm's)."""

    kind: str
    steps: tuple[Step, ...]
    item: str | None = None
    container: str | None = None
    approach: str | None = None


class PlanError(ValueError):
    """The requested action cannot be planned from the scene as it is (nothing in stock, no room)."""


@dataclass(frozen=True)
class Plan:
    """What to do and who does it (for reports). An empty plan is valid (nothing happens, ok)."""

    actor: str
    primitives: tuple[Primitive, ...]

    @property
    def targets(self) -> dict[str, str]:
        """Item -> the container each place primitive must leave it in."""
        return {p.item: p.container for p in self.primitives if p.kind == "place"}


def _point(p) -> tuple[float, float, float]:
    return (float(p[0]), float(p[1]), float(p[2]))


def pick_and_place(
    carrier: str, item: str, grasp, place, container: str, transit_z: float, yaw=None
) -> list[Primitive]:
    """A pick of `item` at the tool point `grasp` and a place with the tool point at `place` (world, m),
    travelling at height `transit_z` and approaching both points straight from above. For the arm,
    `yaw` is the tool yaw that aligns the fingers with the item (kept through the carry)."""
    grasp, place = np.asarray(grasp, dtype=float), np.asarray(place, dtype=float)
    above_grasp = _point([grasp[0], grasp[1], transit_z])
    above_place = _point([place[0], place[1], transit_z])
    if carrier == "arm":
        pick_steps = (
            MoveArm(above_grasp, yaw, "travel"),
            MoveArm(_point(grasp), yaw, "approach"),
            Grasp("arm", item),
            MoveArm(above_grasp, yaw, "carry"),
        )
        place_steps = (
            MoveArm(above_place, yaw, "carry"),
            MoveArm(_point(place), yaw, "approach"),
            Release("arm"),
            MoveArm(above_place, yaw, "travel"),
        )
    else:
        pick_steps = (MoveHand(above_grasp), MoveHand(_point(grasp)), Grasp("hand", item), MoveHand(above_grasp))
        place_steps = (MoveHand(above_place), MoveHand(_point(place)), Release("hand"), MoveHand(above_place))
    return [
        Primitive("pick", pick_steps, item=item),
        Primitive("place", place_steps, item=item, container=container),
    ]


# --- results ------------------------------------------------------------------------------------


@dataclass(frozen=True)
class PrimitiveOutcome:
    """How one primitive went: success as the executor and the read-back saw it; detail says why not;
    approach is the primitive's (None but for a side grasp's)."""

    kind: str
    item: str | None
    success: bool
    detail: str = ""
    approach: str | None = None


@dataclass(frozen=True)
class ExecutionResult:
    """status is one of STATUSES; detail says what failed (empty when ok); failed_primitive indexes
    plan.primitives (None when no step failed); steps counts physics steps; outcomes has one entry
    per primitive that started (the ones after a failure did not); placements is the read-back after
    the plan; max_deviation is the largest distance (m) of the tool point from its straight segment;
    carry_contacts maps each item the Jaco carried to the fewest finger geoms that touched it at any
    control update of the carry, from the grip closing (the lift included) until the fingers open,
    whether the carry succeeded or not; an item whose grasp closed on too few fingers was never
    carried and has no entry."""

    status: str
    detail: str
    steps: int
    sim_seconds: float
    wall_seconds: float
    failed_primitive: int | None
    outcomes: tuple[PrimitiveOutcome, ...]
    placements: dict[str, Placement]
    max_deviation: float
    carry_contacts: dict[str, int] = field(default_factory=dict)

    @property
    def steps_per_second(self) -> float:
        return self.steps / self.wall_seconds if self.wall_seconds > 0 else 0.0


class _Failure(Exception):
    def __init__(self, status: str, detail: str):
        super().__init__(detail)
        self.status, self.detail = status, detail


@dataclass
class _Held:
    """An item in a carrier: where it sat relative to the carrier when taken, and (arm) the fewest
    finger geoms seen touching it since the grip closed (None for the hand proxy, which has no
    fingers)."""

    item: Item
    offset: np.ndarray
    min_contacts: int | None = None
    # The hand proxy's fumble to come: let go after this fraction of the carry to the drop point.
    drop_at: float | None = None
    # The hand proxy let go by fumbling (reported with the drop that follows).
    fumbled: bool = False

    def __post_init__(self):
        self.offset_floats = self.offset.tolist()  # for the carry check at every control update


# --- the executor -------------------------------------------------------------------------------


class Executor:
    """Interprets plans on one scene, keeping the controllers across plans.

    run() reports physical outcomes as a status; a malformed plan (an unknown carrier, releasing
    nothing, grasping while holding) is a bug in the caller and raises ValueError instead.
    `observer(executor)`, when given, is called after every control update (tests use it to check
    the physics as it happens). `fumble`, when given, decides at each take of the hand proxy whether
    the hand fails (randomization.HandFumble): a miss attaches nothing, so the pick ends with the
    item in no hand; a drop switches the attachment off part way through the carry to the drop
    point, and the item falls where physics takes it. Either way the status comes from the same
    checks and read-back as any other failure.
    """

    def __init__(self, scene: Scene, observer=None, fumble=None):
        self.scene = scene
        self.fumble = fumble
        self._missed_note = ""
        cfg = scene.config
        self.chunk = max(1, round(cfg["physics"]["control_period"] / scene.model.opt.timestep))
        self.arm = ARM_CONTROLLERS[cfg["controller"]](scene)
        self.fingers = Fingers(scene)
        self.hand = HandProxy(scene)
        self.observer = observer
        self.carried: dict[str, _Held] = {}
        # The kind of the primitive running now ("recover" after a failure; None between plans).
        self.phase: str | None = None
        self._cfg = cfg
        self._speeds = {name: float(cfg["arm"][f"{name}_speed"]) for name in SPEEDS}
        # Every free body (items and containers): settling waits for all of them, by the read-back's
        # rule of rest (sim/rest.py).
        free = [j for j in range(scene.model.njnt) if scene.model.jnt_type[j] == mujoco.mjtJoint.mjJNT_FREE]
        self._free_bodies = np.array([scene.model.jnt_bodyid[j] for j in free], dtype=np.int64)
        self._rest = RestRule.of(cfg)
        self._item_geoms = {it.name: frozenset(it.geoms) for it in scene.items}
        self._placement_ik: PlacementIK | None = None
        self._home_pose = self._tool_pose_at(scene.home_qpos)
        self._recorder: FrameRecorder | None = None
        # Views of mjData made once (its buffers never move): what every control update reads.
        d = scene.data
        self._warning_numbers = d.warning.number
        self._unstable_of = operator.itemgetter(*(int(w) for w in _UNSTABLE_WARNINGS))
        self._qvel = d.qvel
        self._dt = scene.model.opt.timestep
        self._chunk_seconds = self.chunk * self._dt
        self._carry_tolerance = cfg["grasp"]["carry_tolerance"]
        self._frames = {"arm": (d.site_xpos[scene.ee_site_id], d.site_xmat[scene.ee_site_id].reshape(3, 3))}
        if scene.has_hand:
            self._frames["hand"] = (d.xpos[scene.hand_body_id], d.xmat[scene.hand_body_id].reshape(3, 3))
        self._warnings0 = self._warning_count()
        self._steps = 0
        self._max_deviation = 0.0
        self._carry_contacts: dict[str, int] = {}
        self.arm.hold(scene.data.time)

    def _tool_pose_at(self, qpos: np.ndarray) -> tuple[np.ndarray, float]:
        """Pinch-site position and yaw at a full configuration (a kinematics pass on scratch data)."""
        data = mujoco.MjData(self.scene.model)
        data.qpos[:] = qpos
        mujoco.mj_kinematics(self.scene.model, data)
        rotation = data.site_xmat[self.scene.ee_site_id].reshape(3, 3)
        return data.site_xpos[self.scene.ee_site_id].copy(), float(np.arctan2(rotation[1, 0], rotation[0, 0]))

    def reset(self) -> None:
        """Reset the scene to its built state and the controllers with it (nothing carried)."""
        self.scene.reset()
        self.carried.clear()
        self.fingers.set(0.0)
        self.arm.rotation = None  # the home pose points the tool down
        self.arm.hold(self.scene.data.time)
        self.hand.stop(self.scene.data.time)

    def run(self, plan: Plan, recorder: FrameRecorder | None = None) -> ExecutionResult:
        d = self.scene.data
        self._recorder = recorder if recorder is not None and recorder.enabled else None
        self._warnings0 = self._warning_count()
        self._steps = 0
        self._max_deviation = 0.0
        self._carry_contacts = {}
        self._missed_note = ""
        start_wall, start_sim = time.perf_counter(), d.time
        before = placements(self.scene)
        status, detail, failed = "ok", "", None
        outcomes: list[PrimitiveOutcome] = []
        self.arm.hold(d.time)
        for index, primitive in enumerate(plan.primitives):
            self.phase = primitive.kind
            try:
                for step in primitive.steps:
                    self._execute(step, primitive.kind)
                if primitive.kind == "pick":
                    self._check_pick(primitive)
            except _Failure as failure:
                status, detail, failed = failure.status, failure.detail, index
                outcomes.append(PrimitiveOutcome(primitive.kind, primitive.item, False, failure.detail,
                                                 primitive.approach))
                break
            outcomes.append(PrimitiveOutcome(primitive.kind, primitive.item, True, approach=primitive.approach))
        if status not in ("ok", "unstable"):
            self.phase = "recover"
            status, detail = self._recover(status, detail)
        self.phase = None
        if status != "unstable":
            after = placements(self.scene)
            outcomes = self._judge_places(plan, outcomes, after)
            if status == "ok":
                status, detail = self._final_check(plan, before, after)
        else:
            after = {name: Placement(None, "unstable") for name in before}
        return ExecutionResult(
            status=status,
            detail=detail,
            steps=self._steps,
            sim_seconds=d.time - start_sim,
            wall_seconds=time.perf_counter() - start_wall,
            failed_primitive=failed,
            outcomes=tuple(outcomes),
            placements=after,
            max_deviation=self._max_deviation,
            carry_contacts=dict(self._carry_contacts),
        )

    # --- steps ------------------------------------------------------------------------------------

    def _execute(self, step: Step, kind: str) -> None:
        d = self.scene.data
        if isinstance(step, MoveArm):
            rotation = None if step.rotation is None else np.reshape(step.rotation, (3, 3))
            self._move_arm(np.asarray(step.target, dtype=float), step.yaw, step.speed, kind, rotation)
        elif isinstance(step, MoveArmJoints):
            self._move_joints(np.asarray(step.q, dtype=float), step.rotation, kind)
        elif isinstance(step, MoveArmHome):
            position, yaw = self._home_pose
            self._move_arm(position, yaw, step.speed, kind)
        elif isinstance(step, PlaceArm):
            self._place_arm(np.asarray(step.target, dtype=float))
        elif isinstance(step, MoveHand):
            if not self.scene.has_hand:
                raise ValueError(f"malformed plan: the {self.scene.kind} scene has no hand proxy to move")
            end = d.time + self.hand.move_to(np.asarray(step.target, dtype=float), d.time)
            held = self.carried.get("hand")
            if held is not None and held.drop_at is not None and kind == "place":
                # The fumble: the hand lets go part way to the drop point.
                self._run_for(held.drop_at * (end - d.time), kind)
                self.scene.data.eq_active[self.scene.hand_welds[held.item.name]] = 0
                held.drop_at, held.fumbled = None, True
            self._run_for(end - d.time, kind)
        elif isinstance(step, Grasp):
            self._grasp(step)
        elif isinstance(step, Release):
            self._release(step.carrier, kind)
        elif isinstance(step, Settle):
            self._settle(kind)
        else:
            raise TypeError(f"not a step: {step!r}")

    def _move_arm(self, target: np.ndarray, yaw: float | None, speed: str, kind: str,
                  rotation: np.ndarray | None = None) -> None:
        if speed not in self._speeds:
            raise ValueError(f"malformed plan: speed must be one of {SPEEDS}, got {speed!r}")
        d, cfg = self.scene.data, self._cfg["arm"]
        if rotation is not None and (self.arm.rotation is None or not np.allclose(rotation, self.arm.rotation)):
            raise ValueError("malformed plan: a segment that holds a tool orientation the arm has not "
                             "reached (a MoveArmJoints must turn it)")
        self._run_for(self.arm.move_to(target, yaw, self._speeds[speed], d.time, rotation), kind)
        deadline = d.time + cfg["settle_timeout"]
        tolerance, settle_speed = cfg["position_tolerance"], cfg["settle_speed"]
        goal = target.tolist()
        site = d.site_xpos[self.scene.ee_site_id]
        while True:
            error = distance(site.tolist(), goal)
            still = max(map(abs, self._qvel[self.scene.arm_dof_adr].tolist())) < settle_speed
            if error < tolerance and still:
                break
            if d.time >= deadline:
                self._max_deviation = max(self._max_deviation, self.arm.max_deviation)
                raise _Failure("timeout", f"arm did not reach {target.round(3).tolist()} (error {error:.4f} m)")
            self._tick(kind)
        self._max_deviation = max(self._max_deviation, self.arm.max_deviation)

    def _move_joints(self, q_goal: np.ndarray, rotation, kind: str) -> None:
        """Run a joint-space move to `q_goal`; the arm then holds its tool there (see MoveArmJoints)."""
        if q_goal.shape != (len(self.scene.arm_qpos_adr),) or not np.all(np.isfinite(q_goal)):
            raise ValueError(f"malformed plan: joint goal {q_goal.tolist()}")
        d, cfg = self.scene.data, self._cfg["arm"]
        rotation = None if rotation is None else np.reshape(rotation, (3, 3))
        self._run_for(self.arm.move_joints(q_goal, d.time, JOINT_SPEED, rotation), kind)
        deadline = d.time + cfg["settle_timeout"]
        qpos, dofs = d.qpos, self.scene.arm_dof_adr
        while True:
            error = float(np.max(np.abs(qpos[self.scene.arm_qpos_adr] - q_goal)))
            if error < JOINT_TOLERANCE and float(np.max(np.abs(self._qvel[dofs]))) < cfg["settle_speed"]:
                break
            if d.time >= deadline:
                raise _Failure("timeout", f"arm did not reach its joint goal (largest error {error:.4f} rad)")
            self._tick(kind)
        self.arm.hold(d.time)

    def _place_arm(self, target: np.ndarray) -> None:
        if "arm" in self.carried:
            raise ValueError(f"malformed plan: arm told to jump while holding {self.carried['arm'].item.name}")
        scene, d = self.scene, self.scene.data
        if self._placement_ik is None:
            self._placement_ik = PlacementIK(scene)
        solution = self._placement_ik.solve(scene.home_qpos[scene.arm_qpos_adr], target)
        if not solution.converged:
            raise _Failure(
                "timeout",
                f"IK did not converge for arm placement {target.round(3).tolist()} "
                f"(position error {solution.position_error:.4f} m)",
            )
        d.qpos[scene.arm_qpos_adr] = solution.q
        d.qvel[scene.arm_dof_adr] = 0.0
        d.qpos[scene.finger_qpos_adr] = self._cfg["fingers"]["home"]
        d.qvel[scene.finger_dof_adr] = 0.0
        mujoco.mj_forward(scene.model, d)
        self.arm.hold(d.time)
        error = float(np.linalg.norm(scene.ee_pos() - target))
        if error >= self._cfg["arm"]["position_tolerance"]:
            raise _Failure("timeout", f"arm placed {error:.4f} m from {target.round(3).tolist()}")

    def _offset_in(self, carrier: str, item: Item) -> np.ndarray:
        """The item's position in the carrier's frame (the pinch site's, the hand proxy's body's)."""
        origin, rotation = self._frames[carrier]
        return rotation.T @ (self.scene.data.xpos[item.body_id] - origin)

    def _grasp(self, step: Grasp) -> None:
        scene = self.scene
        if step.carrier not in ("arm", "hand") or (step.carrier == "hand" and not scene.has_hand):
            raise ValueError(f"malformed plan: no carrier {step.carrier!r} in the {scene.kind} scene")
        if step.carrier in self.carried:
            held = self.carried[step.carrier].item.name
            raise ValueError(f"malformed plan: {step.carrier} told to grasp while holding {held}")
        item = scene.item(step.item)
        if step.carrier == "hand":
            top = scene.item_pos(item) + np.array([0.0, 0.0, item.half_height])
            reach = self._cfg["grasp"]["hand_reach"]
            gap = float(np.linalg.norm(scene.hand_pos() - top))
            if gap > reach:
                raise _Failure("missed", f"hand missed {item.name}: {gap:.3f} m from its top (reach {reach} m)")
            fumble = self.fumble.take() if self.fumble is not None else None
            if fumble is not None and fumble.kind == "miss":
                self._missed_note = f" (H's hand fumbled: its grip closed on nothing above {item.name})"
                return
            self._attach_hand(item)
            drop_at = fumble.fraction if fumble is not None else None
            self.carried["hand"] = _Held(item, self._offset_in("hand", item), drop_at=drop_at)
        else:
            self._move_fingers(self._cfg["fingers"]["close"], "pick")
            self.fingers.grip()
            contacts = self._finger_contacts(item)
            if contacts < self._cfg["grasp"]["min_finger_contacts"]:
                raise _Failure("missed", f"fingers closed on {item.name} with {contacts} finger geoms touching it")
            self.carried["arm"] = _Held(item, self._offset_in("arm", item), contacts)

    def _attach_hand(self, item: Item) -> None:
        """Switch on the hand proxy's weld to `item` at the bodies' present relative pose.

        Weld data layout: anchor (3, in body2's frame), relative position of body2 in body1's frame
        (3), relative orientation body1 -> body2 (4), torque scale (1). The relative pose is model
        data, so every attach rewrites all of it and reusing a scene stays deterministic.
        """
        m, d = self.scene.model, self.scene.data
        eq = self.scene.hand_welds[item.name]
        b1 = self.scene.hand_body_id
        rel_pos = d.xmat[b1].reshape(3, 3).T @ (d.xpos[item.body_id] - d.xpos[b1])
        inv_q1, rel_quat = np.zeros(4), np.zeros(4)
        mujoco.mju_negQuat(inv_q1, d.xquat[b1])
        mujoco.mju_mulQuat(rel_quat, inv_q1, d.xquat[item.body_id])
        m.eq_data[eq, 0:3] = 0.0
        m.eq_data[eq, 3:6] = rel_pos
        m.eq_data[eq, 6:10] = rel_quat
        m.eq_data[eq, 10] = 1.0
        d.eq_active[eq] = 1

    def _release(self, carrier: str, kind: str) -> None:
        held = self.carried.pop(carrier, None)
        if held is None:
            raise ValueError(f"malformed plan: {carrier} told to release but holds nothing")
        if carrier == "hand":
            self.scene.data.eq_active[self.scene.hand_welds[held.item.name]] = 0
        else:
            earlier = self._carry_contacts.get(held.item.name, held.min_contacts)
            self._carry_contacts[held.item.name] = min(earlier, held.min_contacts)
            self._move_fingers(self._cfg["fingers"]["open"], kind)

    def _move_fingers(self, command: float, kind: str) -> None:
        """Command the fingers and run until they have been still for fingers.still_time."""
        cfg, d = self._cfg["fingers"], self.scene.data
        self.fingers.set(command)
        start, still_since = d.time, None
        while d.time - start < cfg["max_time"]:
            self._tick(kind)
            if self.fingers.speed() < cfg["still_speed"]:
                still_since = d.time if still_since is None else still_since
                if d.time - still_since >= cfg["still_time"] and d.time - start >= cfg["min_time"]:
                    return
            else:
                still_since = None

    def _finger_contacts(self, item: Item) -> int:
        """How many distinct finger geoms touch `item` now."""
        d = self.scene.data
        n = d.ncon
        if n == 0:
            return 0
        mine, fingers = self._item_geoms[item.name], self.scene.finger_geoms
        return len({b if a in mine else a for a, b in d.contact.geom[:n].tolist()
                    if (a in mine and b in fingers) or (b in mine and a in fingers)})

    def _check_pick(self, primitive: Primitive) -> None:
        """After the lift: the item is still in the hand (see the module docstring)."""
        held = next((h for h in self.carried.values() if h.item.name == primitive.item), None)
        if held is None:
            note, self._missed_note = self._missed_note, ""
            raise _Failure("missed", f"{primitive.item} is not in any hand after the pick{note}")
        if "arm" in self.carried and self.carried["arm"] is held:
            contacts = self._finger_contacts(held.item)
            if contacts < self._cfg["grasp"]["min_finger_contacts"]:
                raise _Failure("missed", f"{held.item.name} touched by {contacts} finger geoms after the lift")

    def _settle(self, kind: str) -> None:
        """Run until settle_time has passed and every free body rested over the last rest window
        (its displacement and rotation since the control update a window ago, sim/rest.py)."""
        d, cfg, rule = self.scene.data, self._cfg["executor"], self._rest
        start = d.time
        history: deque[Poses] = deque()
        while True:
            now = Poses.of(d, self._free_bodies)
            history.append(now)
            while len(history) > 1 and now.time - history[1].time >= rule.window - 1e-9:
                history.popleft()
            before = history[0]
            windowed = now.time - before.time >= rule.window - 1e-9
            if windowed and d.time - start >= cfg["settle_time"] and rule.resting(before, now).all():
                return
            if d.time - start >= cfg["max_settle_time"] and windowed:
                worst = rule.worst(before, now)
                body = self.scene.model.body(self._free_bodies[worst]).name.rstrip("/")
                raise _Failure("timeout", f"items still moving after {cfg['max_settle_time']} s "
                                          f"(fastest: {body}, {rule.describe(before, now, worst)})")
            self._tick(kind)

    def _recover(self, status: str, detail: str) -> tuple[str, str]:
        """After a failed step: open the hand, retreat straight up, go home, settle. Returns the
        status (the first failure's, or unstable if physics blew up on the way) and `detail` with
        anything that went wrong on the way appended."""
        d, scene = self.scene.data, self.scene
        height = self._cfg["executor"]["retreat_height"]
        try:
            for carrier in list(self.carried):
                self._release(carrier, "recover")
            if self.fingers.closing:
                self._move_fingers(self._cfg["fingers"]["open"], "recover")
            rotation = self.arm.rotation
            if self.arm.joint_moving:
                # Stopped part way through a joint-space move: finish it by going home in joint space.
                self._move_joints(scene.home_qpos[scene.arm_qpos_adr], None, "recover")
                rotation = None
            elif rotation is not None:
                # A side grasp's tilted tool: back out along its approach axis, go up holding it, and
                # go home in joint space (no Cartesian segment turns a tilted tool).
                back = scene.ee_pos() - SIDE_RETREAT * rotation[:, 2]
                self._move_arm(back, None, "travel", "recover", rotation)
            up = scene.ee_pos()
            up[2] = max(up[2], height)
            self._move_arm(up, None, "travel", "recover", rotation)
            if rotation is not None:
                self._move_joints(scene.home_qpos[scene.arm_qpos_adr], None, "recover")
            self._execute(MoveArmHome(), "recover")
            if scene.has_hand:
                hand_up = scene.hand_pos()
                hand_up[2] = max(hand_up[2], height)
                self._run_for(self.hand.move_to(hand_up, d.time), "recover")
                self._run_for(self.hand.move_to(scene.hand_home, d.time), "recover")
            self._settle("recover")
        except _Failure as failure:
            status = "unstable" if failure.status == "unstable" else status
            detail = f"{detail}; recovery: {failure.detail}"
        return status, detail

    # --- stepping ---------------------------------------------------------------------------------

    def _run_for(self, duration: float, kind: str) -> None:
        end = self.scene.data.time + duration
        while self.scene.data.time < end - 1e-9:
            self._tick(kind)

    def _tick(self, kind: str) -> None:
        """One control update, then `chunk` physics steps, then the safety and carry checks."""
        scene, d = self.scene, self.scene.data
        self.arm.apply(d.time)
        self.fingers.apply()
        self.hand.apply(d.time)
        recorder = self._recorder
        dt = self._dt
        t_end = d.time + self._chunk_seconds
        if recorder is None:
            mujoco.mj_step(scene.model, d, nstep=self.chunk)
        else:
            remaining = self.chunk
            while remaining:
                n = min(remaining, recorder.steps_to_next())
                mujoco.mj_step(scene.model, d, nstep=n)
                remaining -= n
                recorder.advanced(n)
        self._steps += self.chunk
        # On a bad qpos/qvel/qacc MuJoCo resets mjData (time back to 0, warning counters cleared and
        # then set to 1), so a repeated instability leaves the warning count unchanged: a clock that
        # fell behind catches that case.
        if d.time < t_end - 0.5 * dt:
            raise _Failure("unstable", f"MuJoCo reset the simulation after an instability before t={t_end:.3f} s")
        # A non-finite (or huge) qacc cannot survive a step: MuJoCo's mj_checkAcc warns BADQACC
        # and resets, which the warning count or the clock shows.
        if self._warning_count() != self._warnings0:
            raise _Failure("unstable", f"MuJoCo reported instability at t={d.time:.3f} s")
        tolerance = self._carry_tolerance
        for carrier, held in self.carried.items():
            if carrier == "arm":
                held.min_contacts = min(held.min_contacts, self._finger_contacts(held.item))
            moved = distance(self._offset_in(carrier, held.item).tolist(), held.offset_floats)
            if moved > tolerance:
                status = "missed" if kind == "pick" else "dropped"
                how = "H's hand fumbled and let go: " if held.fumbled else ""
                raise _Failure(status, f"{how}{held.item.name} moved {moved:.3f} m in the {carrier}'s grasp")
        if self.observer is not None:
            self.observer(self)

    def _warning_count(self) -> int:
        return sum(self._unstable_of(self._warning_numbers.tolist()))

    # --- outcome ----------------------------------------------------------------------------------

    @staticmethod
    def _judge_places(
        plan: Plan, outcomes: list[PrimitiveOutcome], after: dict[str, Placement]
    ) -> list[PrimitiveOutcome]:
        """A place succeeded only if the read-back shows its item resting in its container."""
        judged = []
        for primitive, outcome in zip(plan.primitives, outcomes, strict=False):
            if primitive.kind == "place" and outcome.success and after[primitive.item].container != primitive.container:
                where = after[primitive.item]
                why = f"{primitive.item} is {where.reason or 'elsewhere'}, not in the {primitive.container}"
                outcome = PrimitiveOutcome("place", primitive.item, False, why, primitive.approach)
            judged.append(outcome)
        return judged

    def _final_check(self, plan: Plan, before: dict[str, Placement], after: dict[str, Placement]) -> tuple[str, str]:
        containers = self.scene.containers
        problems = []
        targets = plan.targets
        for name, key in targets.items():
            if after[name].container != key:
                where = after[name]
                at = f"the {containers[where.container].label}" if where.container else f"no container ({where.reason})"
                problems.append(f"{name} ended in {at}, not the {containers[key].label}")
        for name, place in after.items():
            if name not in targets and place.container != before[name].container:
                problems.append(f"{name} was moved from {before[name].container or 'no container'} to "
                                f"{place.container or 'no container'}")
        return ("misplaced", "; ".join(problems)) if problems else ("ok", "")


def raw_steps_per_second(scene: Scene, steps: int = 2000, clock=time.perf_counter) -> float:
    """Throughput of bare mj_step (one nstep call) on the scene's compiled model, from a copy of the
    present state (its contacts, grasps and controls included): the yardstick for executor
    throughput. `clock` times it: wall time by default, time.thread_time for this thread's CPU time
    (which other processes' load does not inflate)."""
    data = mujoco.MjData(scene.model)
    data.qpos[:] = scene.data.qpos
    data.qvel[:] = scene.data.qvel
    data.ctrl[:] = scene.data.ctrl
    data.mocap_pos[:] = scene.data.mocap_pos
    data.mocap_quat[:] = scene.data.mocap_quat
    data.eq_active[:] = scene.data.eq_active
    mujoco.mj_forward(scene.model, data)
    start = clock()
    mujoco.mj_step(scene.model, data, nstep=steps)
    return steps / (clock() - start)
