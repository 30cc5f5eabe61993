"""The Jaco's side grasp of a tall item: the tool tilted, turned only in joint space.

Taken from above, a tall box hangs from fingertips above its centre of mass and pivots out of the
grip (sim/grasp_planner.py). Taken from the side, the fingers close across it at its centre, the
tool tilted by one of SIDE_TILTS from pointing down about its own x axis (the fingers' closing axis,
which stays horizontal; controllers.tool_rotation). Turning the tool along a Cartesian path drives
the Jaco's wrist into its singularity (joint 5 at π, the arm Jacobian's smallest singular value
0.002 against 0.15 at home), where differential IK stalls (docs/physics.md §7), so every change of
tool orientation is a joint-space move to IK-solved joint angles (executor.MoveArmJoints), and
every Cartesian segment holds its orientation fixed:

  pick   home (top-down), joint move to the transit height above the pre-grasp point (the pinch
         point less the option's standoff along the approach axis), straight down to it, in along
         the approach axis to the pinch point, close the fingers, straight up to the transit height;
  place  joint move to above the drop point (a heading of its own, the tilt unchanged so the item
         stays upright), straight down, open, back out along the approach axis, straight up, joint
         move home (the tool down again).

Which way (`plan_side`): each of the planner's side options (approach headings, best first) at each
tilt of SIDE_TILTS, then each of PLACE_TURNS, is checked before anything moves, by solving the IK
(controllers.PlacementIK) along the whole chain of straight segments in SUBSTEPS steps from the
home pose: every point solved, no joint jumping more than MAX_JOINT_STEP between neighbouring points
(a jump is a flipped branch, not a straight path), the Jacobian's smallest singular value at least
MIN_SIGMA everywhere, and nothing but the handled item within MARGIN of a hand geom (the fingers
open) or touching another arm geom, at every point of the chains and along the joint moves, in a
copy of the scene with every other item where R sees it (those this plan puts down before, at their
drop points). The first that passes is planned with its joint goals; none: PlanError (refused).
Seen in development without the collision check (crates 10–14 cm apart at hard): a fingertip caught
the neighbouring crate on the way down beside it, and the wrist came down on a box placed in the
tray's other slot.
"""

from __future__ import annotations

import copy
from dataclasses import dataclass

import mujoco
import numpy as np

from cirl_mujoco.sim.controllers import PlacementIK, tool_rotation, wrap_angle
from cirl_mujoco.sim.executor import Grasp, MoveArm, MoveArmHome, MoveArmJoints, PlanError, Primitive, Release
from cirl_mujoco.sim.grasp_planner import GraspChoice, side_heading
from cirl_mujoco.sim.scene import ARM_JOINTS, HAND_PREFIX, Scene

# Tool tilts (rad from pointing down) tried, in order. Measured with the IK at the office's stock
# and tray points (docs/physics.md §7): at 90° (horizontal) the wrist is singular; 70° (the approach
# 20° below horizontal) clears it over the widest range of headings, 80° and 60° over others.
SIDE_TILTS = tuple(np.radians(t) for t in (70.0, 80.0, 60.0, 75.0, 65.0))
# Place headings tried: the preferred one (grasp_planner.side_heading) turned by these (rad).
PLACE_TURNS = tuple(np.radians(t) for t in (0, -20, 20, -40, 40, -60, 60, -80, 80, -100, 100))
# A side-grasped item travels with its bottom this far (m) above the table: clear of the tray walls
# and of every item a set draws (12 cm at most).
CARRY_CLEARANCE = 0.15
SUBSTEPS = 8  # IK solves per straight segment
MAX_JOINT_STEP = 0.5  # rad
# The smallest singular value of the arm's 6 x 6 pinch-site Jacobian allowed along a chain: 30 times
# the 0.002 at which differential IK stalled (joint 5 at π), 0.15 at home. Measured with 12 cm boxes
# at hard (scripts/bench_objects.py --approach side, docs/physics.md §7): at 0.08 3 of 10 actions were
# refused (no approach left beside the neighbouring crate), at 0.06 none, and all 10 held and placed.
MIN_SIGMA = 0.06
# The collision check: the hand's geoms (fingers open) count as touching what comes within MARGIN
# (m), the arm's other links what they touch (near the base they pass within a centimetre of the table).
MARGIN = 0.005
JOINT_SAMPLES = 12  # configurations checked along each joint-space move
IK_ITERATIONS = 200


@dataclass(frozen=True)
class SidePlan:
    """A checked side grasp: the tool orientations at the pick and the place, the joint goals of the
    two joint moves, the option taken and the smallest singular value along both chains."""

    pick_rotation: np.ndarray
    place_rotation: np.ndarray
    q_pick: np.ndarray
    q_place: np.ndarray
    heading: float
    place_heading: float
    tilt: float
    standoff: float
    min_sigma: float


class SideReach:
    """The IK and collision checks of a side grasp's chains on the scene's arm (see the module
    docstring). The collision world is a scratch copy of the scene's model and state (sleeping off,
    the hand's geoms given MARGIN, the fingers open), its items put where R sees them (`set_world`)."""

    def __init__(self, scene: Scene):
        self.ik = PlacementIK(scene)
        self.ik.max_iters = IK_ITERATIONS
        self.home = np.array(scene.config["layout"]["arm_home"], dtype=float)
        model = self.ik.model
        joints = [model.joint("jaco_arm/" + n).id for n in ARM_JOINTS]
        self.continuous = ~model.jnt_limited[joints].astype(bool)
        self.scene = scene
        self._model = copy.copy(scene.model)
        self._model.opt.enableflags &= ~int(mujoco.mjtEnableBit.mjENBL_SLEEP)
        self._arm_geoms = scene.arm_geoms
        hand = [g for g in self._arm_geoms if scene.model.geom(g).name.startswith(HAND_PREFIX)]
        self._model.geom_margin[hand] = MARGIN
        self._data = mujoco.MjData(self._model)
        self._data.qpos[:] = scene.data.qpos
        finger_joints = scene.model.dof_jntid[scene.finger_dof_adr]
        self._data.qpos[scene.finger_qpos_adr] = scene.model.jnt_range[finger_joints, 0]
        self._ignored: frozenset[int] = frozenset()

    def set_world(self, poses: dict, handled: str) -> None:
        """Put each item named in `poses` at its (position, yaw) (upright), and leave the item being
        handled, `handled`, out of the check (the fingers close on it)."""
        m, d = self.scene.model, self._data
        for item in self.scene.items:
            if item.name in poses:
                position, yaw = poses[item.name]
                adr = m.jnt_qposadr[m.body_jntadr[item.body_id]]
                d.qpos[adr:adr + 3] = position
                d.qpos[adr + 3:adr + 7] = [np.cos(yaw / 2), 0.0, 0.0, np.sin(yaw / 2)]
        self._ignored = frozenset(self.scene.item(handled).geoms)

    def collides(self, q: np.ndarray) -> bool:
        """Whether the arm at joint angles `q` comes within MARGIN of anything but itself and the
        handled item."""
        d = self._data
        d.qpos[self.scene.arm_qpos_adr] = q
        mujoco.mj_fwdPosition(self._model, d)
        arm, ignored = self._arm_geoms, self._ignored
        for a, b in d.contact.geom[: d.ncon].tolist():
            if (a in arm) != (b in arm) and (b if a in arm else a) not in ignored:
                return True
        return False

    def joint_path_clear(self, q0: np.ndarray, q1: np.ndarray) -> bool:
        """Whether a joint-space move q0 -> q1 (straight in joint space) touches nothing, checked at
        JOINT_SAMPLES configurations."""
        return not any(self.collides(q0 + u * (q1 - q0)) for u in np.linspace(0.0, 1.0, JOINT_SAMPLES))

    def nearest(self, q: np.ndarray, seed: np.ndarray) -> np.ndarray:
        """`q` with each continuous joint turned by whole turns to lie within π of `seed`'s: the same
        pose, reached from `seed` by the least joint motion (mink's steps can wind a joint round)."""
        q = np.array(q, dtype=float)
        turns = np.round((q - seed) / (2.0 * np.pi))
        q[self.continuous] -= 2.0 * np.pi * turns[self.continuous]
        return q

    def chain(self, q: np.ndarray, points: list[np.ndarray], rotation: np.ndarray):
        """(joint angles at each point, the smallest singular value along) of the straight chain
        through `points` at the fixed `rotation`, the first point solved from `q`; None where it
        fails: an IK that does not converge, a joint jump, the Jacobian too near singular, a collision."""
        ik = self.ik
        first = ik.solve(q, points[0], rotation)
        if not first.converged:
            return None
        q = self.nearest(first.q, q)
        at, sigma = [q], ik.smallest_singular_value(q)
        for a, b in zip(points[:-1], points[1:], strict=True):
            for u in np.linspace(1.0 / SUBSTEPS, 1.0, SUBSTEPS):
                step = ik.solve(q, a + u * (b - a), rotation)
                if not step.converged or np.max(np.abs(step.q - q)) > MAX_JOINT_STEP:
                    return None
                q = step.q
                sigma = min(sigma, ik.smallest_singular_value(q))
                if sigma < MIN_SIGMA or self.collides(q):
                    return None
            at.append(q)
        return at, sigma


def _point(p) -> tuple[float, float, float]:
    return (float(p[0]), float(p[1]), float(p[2]))


def _flat(rotation: np.ndarray) -> tuple[float, ...]:
    return tuple(float(v) for v in np.asarray(rotation).ravel())


def plan_side(reach: SideReach, item: str, grasp: GraspChoice, place, transit_z: float, poses: dict,
              base) -> SidePlan:
    """The first side grasp of `item` (`grasp`'s side options, best first, at each of SIDE_TILTS)
    whose pick and place chains and joint moves pass the checks of the module docstring; `place` is
    the pinch point at the drop, `poses` where R sees the other items (name -> (position, yaw)).
    PlanError if none does."""
    reach.set_world(poses, item)
    point, place = np.asarray(grasp.point, dtype=float), np.asarray(place, dtype=float)
    lift = np.array([point[0], point[1], transit_z])
    above_place = np.array([place[0], place[1], transit_z])
    preferred_place = side_heading(base, place)
    for option in grasp.side_options:
        for tilt in SIDE_TILTS:
            rotation = tool_rotation(option.heading - np.pi / 2, tilt)
            pre = point - option.standoff * rotation[:, 2]
            pick = reach.chain(reach.home, [np.array([pre[0], pre[1], transit_z]), pre, point, lift], rotation)
            if pick is None or not reach.joint_path_clear(reach.home, pick[0][0]):
                continue
            for turn in PLACE_TURNS:
                heading = wrap_angle(preferred_place + turn)
                turned = tool_rotation(heading - np.pi / 2, tilt)
                back = place - option.standoff * turned[:, 2]
                drop = reach.chain(pick[0][-1], [above_place, place, back, np.array([back[0], back[1], transit_z])],
                                   turned)
                if (drop is not None and reach.joint_path_clear(pick[0][-1], drop[0][0])
                        and reach.joint_path_clear(drop[0][-1], reach.home)):
                    return SidePlan(rotation, turned, pick[0][0], drop[0][0], option.heading, heading, tilt,
                                    option.standoff, min(pick[1], drop[1]))
    raise PlanError(f"no side grasp reaches the item at {np.round(point, 3).tolist()}: every approach "
                    f"({len(grasp.side_options)} headings × {len(SIDE_TILTS)} tilts) hits something, leaves "
                    f"the arm's reach or comes near the wrist's singularity")


def side_pick_and_place(scene: Scene, plan: SidePlan, item: str, grasp: GraspChoice, place, container: str,
                        transit_z: float) -> list[Primitive]:
    """The pick and place primitives of a checked side grasp (see the module docstring)."""
    point, place = np.asarray(grasp.point, dtype=float), np.asarray(place, dtype=float)
    r_pick, r_place = _flat(plan.pick_rotation), _flat(plan.place_rotation)
    pre = point - plan.standoff * plan.pick_rotation[:, 2]
    back = place - plan.standoff * plan.place_rotation[:, 2]
    home = tuple(float(q) for q in scene.config["layout"]["arm_home"])
    pick_steps = (
        MoveArmHome(),
        MoveArmJoints(tuple(float(q) for q in plan.q_pick), r_pick),
        MoveArm(_point(pre), None, "travel", r_pick),
        MoveArm(_point(point), None, "approach", r_pick),
        Grasp("arm", item),
        MoveArm(_point([point[0], point[1], transit_z]), None, "carry", r_pick),
    )
    place_steps = (
        MoveArmJoints(tuple(float(q) for q in plan.q_place), r_place),
        MoveArm(_point(place), None, "approach", r_place),
        Release("arm"),
        MoveArm(_point(back), None, "travel", r_place),
        MoveArm(_point([back[0], back[1], transit_z]), None, "travel", r_place),
        MoveArmJoints(home, None),
    )
    return [
        Primitive("pick", pick_steps, item=item, approach="side"),
        Primitive("place", place_steps, item=item, container=container, approach="side"),
    ]
