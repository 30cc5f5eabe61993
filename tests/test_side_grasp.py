"""Side grasps (sim/side_grasp.py): the tilted tool orientation is what it says, the plan's joint
goals put the tool where its chain was checked, out-of-reach items are refused, no Cartesian segment
turns the tool, and a joint-space move hands the arm back to the top-down tracker it had."""

import math

import mujoco
import numpy as np
import pytest

from cirl_mujoco.domains.office.scene import build_office_scene, default_scene_config, robot_plan
from cirl_mujoco.sim.controllers import CartesianArm, tool_rotation
from cirl_mujoco.sim.executor import Executor, MoveArm, MoveArmJoints, Plan, PlanError, Primitive
from cirl_mujoco.sim.grasp_planner import ShapeEstimate, plan_grasp
from cirl_mujoco.sim.randomization import Perception, Ranges, stream
from cirl_mujoco.sim.side_grasp import MIN_SIGMA, SideReach, plan_side


@pytest.mark.parametrize("yaw, tilt", [(0.0, 0.0), (0.4, math.radians(70)), (-2.5, math.radians(80))])
def test_the_tool_rotation_keeps_the_closing_axis_horizontal_and_tilts_the_approach(yaw, tilt):
    r = tool_rotation(yaw, tilt)
    assert np.allclose(r.T @ r, np.eye(3)) and np.linalg.det(r) == pytest.approx(1.0)
    assert np.allclose(r[:, 0], [math.cos(yaw), math.sin(yaw), 0.0])  # the fingers close along x
    z = r[:, 2]
    assert math.acos(-z[2]) == pytest.approx(tilt)  # tilt from straight down
    if tilt:
        heading = math.atan2(z[1], z[0])
        assert math.remainder(heading - (yaw + math.pi / 2), 2 * math.pi) == pytest.approx(0.0, abs=1e-12)
    if not tilt:  # the top-down target CartesianArm tracks
        assert np.allclose(r, [[math.cos(yaw), math.sin(yaw), 0], [math.sin(yaw), -math.cos(yaw), 0], [0, 0, -1]])


@pytest.fixture(scope="module")
def tall_scene():
    """mixed-tall, seed 8: both paperclip crates are 11.2 cm tall boxes (161 and 111 g)."""
    config = default_scene_config()
    config["objects"] = "mixed-tall"
    scene = build_office_scene(config, seed=8)
    seen = Perception(scene, Ranges.of(config["randomization"]), stream(8, "perception"))
    return scene, seen


def test_the_plan_s_joint_goals_put_the_tool_where_its_checked_chain_begins(tall_scene):
    scene, seen = tall_scene
    plan = robot_plan(scene, (90, 0), seen)
    side = [p for p in plan.primitives if p.approach == "side"]
    assert [p.kind for p in side] == ["pick", "place", "pick", "place"]
    reach = SideReach(scene)
    model, data = reach.ik.model, mujoco.MjData(reach.ik.model)
    for primitive in side:
        joints = [s for s in primitive.steps if isinstance(s, MoveArmJoints)]
        moves = [s for s in primitive.steps if isinstance(s, MoveArm)]
        goal = joints[0]
        data.qpos[:] = reach.ik.q_template
        data.qpos[reach.ik.arm_adr] = goal.q
        mujoco.mj_kinematics(model, data)
        site = data.site_xpos[reach.ik.site_id]
        rotation = np.reshape(goal.rotation, (3, 3))
        # The joint move ends above the first straight segment's end, in the orientation it holds.
        assert np.allclose(data.site_xmat[reach.ik.site_id].reshape(3, 3), rotation, atol=0.01)
        assert np.allclose(site[:2], moves[0].target[:2], atol=2e-3) and site[2] > moves[0].target[2]
        assert all(m.rotation == goal.rotation for m in moves)  # no segment turns the tool
        assert reach.ik.smallest_singular_value(np.array(goal.q)) >= MIN_SIGMA
    assert side[-1].steps[-1] == MoveArmJoints(tuple(scene.config["layout"]["arm_home"]), None)  # home, tool down


def test_an_item_no_side_grasp_reaches_or_clears_is_refused(tall_scene):
    scene, _ = tall_scene
    reach = SideReach(scene)
    crate = scene.item("paperclip_crate_50")
    estimate = ShapeEstimate("box", (0.02, 0.02, 0.06))
    far = np.array([0.95, -0.6, 0.06])
    grasp = plan_grasp(estimate, far, 0.0, math.pi / 2)
    assert grasp.approach == "side"
    with pytest.raises(PlanError, match="no side grasp reaches"):
        plan_side(reach, crate.name, grasp, [0.43, -0.28, 0.07], 0.21, {}, (0.0, 0.0))
    # Within reach, but boxed in: the other crate seen 7 cm away on every side it could come from.
    at = scene.item_pos(crate)
    grasp = plan_grasp(estimate, at, 0.0, math.pi / 2)
    drop = [0.43, -0.28, 0.07]
    assert plan_side(reach, crate.name, grasp, drop, 0.21, {}, (0.0, 0.0)).min_sigma >= MIN_SIGMA
    headings = []
    for turn in np.arange(4) * math.pi / 2:
        neighbour = at + 0.07 * np.array([math.cos(turn), math.sin(turn), 0.0])
        poses = {"paperclip_crate_40": (neighbour, 0.0)}
        try:
            plan = plan_side(reach, crate.name, grasp, drop, 0.21, poses, (0.0, 0.0))
        except PlanError:
            continue
        # Planned: then not from the neighbour's side.
        assert math.cos(plan.heading - (turn + math.pi)) < 0.5
        headings.append(round(math.degrees(plan.heading)))
    assert len(set(headings)) >= 2, headings  # a neighbour moved round the item moves the approach
    with pytest.raises(PlanError, match="hits something"):
        names = ("paperclip_crate_40", "staple_crate_50", "staple_crate_40", "staple_token_0")
        ring = {name: (at + 0.07 * np.array([math.cos(t), math.sin(t), 0.0]), 0.0)
                for name, t in zip(names, np.arange(4) * math.pi / 2, strict=True)}
        plan_side(reach, crate.name, grasp, drop, 0.21, ring, (0.0, 0.0))


def test_no_cartesian_segment_turns_the_tool_and_a_joint_move_hands_back_the_top_down_tracker():
    scene = build_office_scene(default_scene_config(), seed=0)
    executor = Executor(scene)
    tilted = tuple(tool_rotation(0.3, math.radians(70)).ravel())
    with pytest.raises(ValueError, match="has not reached"):
        executor.run(Plan("robot", (Primitive("move", (MoveArm((0.35, 0.0, 0.2), None, "travel", tilted),)),)))
    home = tuple(scene.config["layout"]["arm_home"])
    seen = []
    executor.observer = lambda ex: seen.append("apply" in ex.arm.__dict__)
    goal = (home[0] + 0.3, *home[1:])
    result = executor.run(Plan("robot", (Primitive("move", (MoveArmJoints(goal), MoveArm((0.3, -0.1, 0.2)))),)))
    assert result.status == "ok", result.detail
    assert any(seen) and not seen[-1]  # the joint tracker ran, then the class's own apply again
    assert type(executor.arm).apply is CartesianArm.apply and executor.arm.rotation is None
