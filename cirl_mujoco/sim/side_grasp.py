"""The Jaco's side grasp of a tall item: the tool tilted, turned only in joint space.

Taken from above, a tall box hangs from fingertips above its centre of mass and pivots out of the
grip (sim/grasp_planner.py). Taken from the side, the fingers close across it at its centre. The
tool is then tilted from pointing down to SIDE_TILT about its own x axis (the fingers' closing axis,
which stays horizontal; controllers.tool_rotation). Turning the tool along a Cartesian path drives
the Jaco's wrist into its singularity (joint 5 at π, the arm Jacobian's smallest singular value
0.002 against 0.15 at home), where differential IK stalls (docs/physics.md §7), so every change of
tool orientation is a joint-space move to IK-solved joint angles (executor.MoveArmJoints), and
every Cartesian segment holds its orientation fixed:

  pick   home (top-down), joint move to the transit height above the pre-grasp point (the pinch
         point less the option's standoff along the approach axis), straight down to it, in along the approach axis
         to the pinch point, close the fingers, straight up to the transit height;
  place  joint move to above the drop point (a heading of its own, the tilt unchanged so the item
         stays upright), straight down, open, back out along the approach axis, straight up, joint
         move home (the tool down again).

Which way (`plan_side`): each of the planner's side options (approach headings, best first) at each
tilt of SIDE_TILTS, then each place heading, is checked before anything moves, by solving the IK
(controllers.PlacementIK) along the whole chain of straight segments in SUBSTEPS steps from the
home pose: every point solved, no joint jumping more than MAX_JOINT_STEP between neighbouring points
(a jump is a flipped branch, not a straight path), the Jacobian's smallest singular value at least
MIN_SIGMA everywhere, and the pre-grasp point at least CLEARANCE (horizontally) from every other
item R sees. The first chain that passes is planned with its joint goals; none: PlanError (refused).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from cirl_mujoco.sim.controllers import PlacementIK, tool_rotation
from cirl_mujoco.sim.executor import Grasp, MoveArm, MoveArmHome, MoveArmJoints, PlanError, Primitive, Release
from cirl_mujoco.sim.grasp_planner import GraspChoice, side_heading, wrap
from cirl_mujoco.sim.scene import ARM_JOINTS, Scene

# Tool tilts (rad from pointing down) tried, in order. Measured with the IK at the office's stock
# and tray points (docs/physics.md §7): at 90° (horizontal) the wrist is singular; 70° (the approach
# 20° below horizontal) clears it over the widest range of headings, 80° and 60° over others.
SIDE_TILTS = tuple(np.radians(t) for t in (70.0, 80.0, 60.0))
# Place headings tried: the preferred one (grasp_planner.side_heading) turned by these (rad).
PLACE_TURNS = tuple(np.radians(t) for t in (0.0, -15.0, 15.0, -30.0, 30.0))
# A side-grasped item travels with its bottom this far (m) above the table: clear of the tray walls
# and of every item a set draws (12 cm at most).
CARRY_CLEARANCE = 0.15
SUBSTEPS = 8
MAX_JOINT_STEP = 0.5  # rad
MIN_SIGMA = 0.08
CLEARANCE = 0.09  # m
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
    tilt: float
    standoff: float
    min_sigma: float


class SideReach:
    """The IK checks of a side grasp's chains on the scene's arm (see the module docstring)."""

    def __init__(self, scene: Scene):
        self.ik = PlacementIK(scene)
        self.ik.max_iters = IK_ITERATIONS
        self.home = np.array(scene.config["layout"]["arm_home"], dtype=float)
        model = self.ik.model
        joints = [model.joint("jaco_arm/" + n).id for n in ARM_JOINTS]
        self.continuous = ~model.jnt_limited[joints].astype(bool)

    def nearest(self, q: np.ndarray, seed: np.ndarray) -> np.ndarray:
        """`q` with each continuous joint turned by whole turns to lie within π of `seed`'s: the same
        pose, reached from `seed` by the least joint motion (mink's steps can wind a joint round)."""
        q = np.array(q, dtype=float)
        turns = np.round((q - seed) / (2.0 * np.pi))
        q[self.continuous] -= 2.0 * np.pi * turns[self.continuous]
        return q

    def chain(self, q: np.ndarray, points: list[np.ndarray], rotation: np.ndarray):
        """(joint angles at each point, the smallest singular value along) of the straight chain
        through `points` at the fixed `rotation`, the first point solved from `q`; None where it fails."""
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
                if sigma < MIN_SIGMA:
                    return None
            at.append(q)
        return at, sigma


def _point(p) -> tuple[float, float, float]:
    return (float(p[0]), float(p[1]), float(p[2]))


def _flat(rotation: np.ndarray) -> tuple[float, ...]:
    return tuple(float(v) for v in np.asarray(rotation).ravel())


def plan_side(reach: SideReach, grasp: GraspChoice, place, transit_z: float, others: list[np.ndarray],
              base) -> SidePlan:
    """The first side grasp of `grasp` (its side options, best first, at each of SIDE_TILTS) whose
    pick and place chains pass the checks of the module docstring; `place` is the pinch point at the
    drop, `others` the positions R sees of every other item. PlanError if none does."""
    point, place = np.asarray(grasp.point, dtype=float), np.asarray(place, dtype=float)
    lift = np.array([point[0], point[1], transit_z])
    above_place = np.array([place[0], place[1], transit_z])
    preferred_place = side_heading(base, place)
    tried = 0
    for option in grasp.side_options:
        for tilt in SIDE_TILTS:
            rotation = tool_rotation(option.heading - np.pi / 2, tilt)
            pre = point - option.standoff * rotation[:, 2]
            if any(np.hypot(*(pre[:2] - np.asarray(o)[:2])) < CLEARANCE for o in others):
                continue
            tried += 1
            pick = reach.chain(reach.home, [np.array([pre[0], pre[1], transit_z]), pre, point, lift], rotation)
            if pick is None:
                continue
            for turn in PLACE_TURNS:
                turned = tool_rotation(wrap(preferred_place + turn) - np.pi / 2, tilt)
                back = place - option.standoff * turned[:, 2]
                drop = reach.chain(pick[0][-1], [above_place, place, back, np.array([back[0], back[1], transit_z])],
                                   turned)
                if drop is not None:
                    return SidePlan(rotation, turned, pick[0][0], drop[0][0], option.heading, tilt,
                                    option.standoff, min(pick[1], drop[1]))
    raise PlanError(f"no side grasp reaches the item at {np.round(point, 3).tolist()} with the wrist clear of "
                    f"its singularity ({len(grasp.side_options)} approaches, {tried} tried past the clearance check)")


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
