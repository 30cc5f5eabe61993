"""The arm's dynamics: operational-space control beside differential IK, and the arm randomised at hard.

`scene.controller = "osc"` turns the Jaco's arm servos into torque motors and tracks the same
segments with operational-space torques; a whole episode in physics must still pick and place by
contact alone. At the hard level each arm joint's damping, armature and actuator gains are scaled
by draws from the episode's own stream; at nominal nothing about the arm changes.
"""

import numpy as np
import pytest
from cli_errors import one_line_error
from physics_invariants import GraspInvariants

import cirl_mujoco
from cirl_mujoco.domains.office.scene import build_office_scene, default_scene_config, robot_plan, tray_counts
from cirl_mujoco.domains.physical_world import PlanRunner
from cirl_mujoco.sim.executor import Executor
from cirl_mujoco.sim.osc import OperationalSpaceArm
from cirl_mujoco.sim.randomization import ArmDraw, Perception, Ranges, default_randomization, stream


class TorqueWatch:
    """At every control update: what the arm's motors were told, within their force range."""

    def __init__(self):
        self.updates = 0
        self.largest_ratio = 0.0

    def __call__(self, executor) -> None:
        scene = executor.scene
        ctrl = scene.data.ctrl[scene.arm_actuators]
        limit = scene.model.actuator_ctrlrange[scene.arm_actuators, 1]
        self.updates += 1
        self.largest_ratio = max(self.largest_ratio, float(np.max(np.abs(ctrl) / limit)))


def test_an_osc_episode_picks_and_places_by_torque_and_contact_alone():
    invariants, torques = GraspInvariants(), TorqueWatch()

    def observer(executor):
        invariants(executor)
        torques(executor)

    task = cirl_mujoco.load("office-supplies", seed=0, overrides={"scene": {"controller": "osc"}})
    result = task.run_episode(theta=0.9, human="expert", robot="irl", record=False, observer=observer)
    # The arm's actuators were torque motors: force = ctrl − damping · q̇, limited to the servos'
    # force range, and the controller filled it without saturating for long.
    assert torques.updates > 500 and 0.0 < torques.largest_ratio <= 1.0
    statuses = {s["actor"]: s for s in result["statuses"]}
    robot = statuses["robot"]
    assert robot["status"] == "ok", robot["detail"]
    assert robot["effect"] == robot["intended"] and sum(robot["effect"].values()) == 90
    picks = [p for p in result["primitives"] if p["actor"] == "robot" and p["kind"] == "pick"]
    assert len(picks) == 2 and all(p["success"] for p in picks)
    assert min(result["carry_contacts"].values()) >= 2
    assert invariants.active_arm_equalities == 0 and min(invariants.fewest_fingers.values()) >= 2
    assert result["max_deviation_m"] < 0.01


def test_osc_drives_torque_motors_that_diff_ik_does_not():
    config = default_scene_config()
    config["randomization"]["level"] = "none"
    servo = build_office_scene(config, 0)
    config["controller"] = "osc"
    torque = build_office_scene(config, 0)
    arm = torque.arm_actuators
    assert isinstance(Executor(torque).arm, OperationalSpaceArm)
    assert np.array_equal(servo.model.actuator_gainprm[arm, 0], [500.0] * 6)
    assert np.array_equal(torque.model.actuator_gainprm[arm, 0], [1.0] * 6)
    assert np.array_equal(torque.model.actuator_biasprm[arm, 2], [-config["arm"]["osc_joint_damping"]] * 6)
    assert np.array_equal(torque.model.actuator_ctrlrange[arm], servo.model.actuator_forcerange[arm])
    # One pick and place in physics under the torque motors, read back from the trays.
    ex = Executor(torque)
    seen = Perception(torque, Ranges(), stream(0, "perception"))
    result = ex.run(robot_plan(torque, (0, 90), seen))
    assert result.status == "ok", result.detail
    assert tray_counts(torque) == {"paperclips": 0, "staples": 90}


def test_a_bad_controller_is_one_line(capsys):
    argv = ["run", "office-supplies", "--set", "scene.controller=pid"]
    one_line_error(capsys, argv, "scene.controller", "diff-ik, osc")


def _hard() -> Ranges:
    table = default_randomization()
    table["level"] = "hard"
    return Ranges.of(table)


def test_hard_arm_draws_differ_across_seeds_and_repeat_per_seed():
    draws = [ArmDraw.draw(_hard(), stream(seed, "arm"), 6) for seed in range(20)]
    again = [ArmDraw.draw(_hard(), stream(seed, "arm"), 6) for seed in range(20)]
    assert draws == again
    assert len({d.gain for d in draws}) == 20 and len({d.armature for d in draws}) == 20
    hard = default_randomization()["hard"]
    for draw, key in ((d, k) for d in draws for k in ("damping", "armature", "gain")):
        lo, hi = hard[f"arm_{key}_scale"]
        assert all(lo <= f <= hi for f in getattr(draw, key))


def _world_model(level: str, seed: int):
    config = default_scene_config()
    config["randomization"]["level"] = level
    scene = build_office_scene(config, seed)
    nominal = (scene.model.dof_damping.copy(), scene.model.dof_armature.copy(),
               scene.model.actuator_gainprm.copy(), scene.model.actuator_biasprm.copy(),
               scene.model.dof_invweight0.copy())
    runner = PlanRunner(scene, seed, None, lambda: {})
    return scene, runner, nominal


def test_the_hard_arm_scales_the_model_by_its_draw_and_nominal_leaves_it_untouched():
    scene, runner, (damping, armature, gainprm, biasprm, invweight) = _world_model("hard", 3)
    draw, m, dofs, arm = runner.arm_draw, scene.model, scene.arm_dof_adr, scene.arm_actuators
    assert draw == ArmDraw.draw(_hard(), stream(3, "arm"), 6)
    assert np.array_equal(m.dof_damping[dofs], damping[dofs] * draw.damping)
    assert np.array_equal(m.dof_armature[dofs], armature[dofs] * draw.armature)
    assert np.array_equal(m.actuator_gainprm[arm, 0], gainprm[arm, 0] * draw.gain)
    assert np.array_equal(m.actuator_biasprm[arm, 2], biasprm[arm, 2] * draw.gain)
    assert not np.array_equal(m.dof_invweight0[dofs], invweight[dofs])  # MuJoCo's constants follow
    scene, runner, before = _world_model("nominal", 3)
    assert runner.arm_draw is None
    after = (scene.model.dof_damping, scene.model.dof_armature, scene.model.actuator_gainprm,
             scene.model.actuator_biasprm, scene.model.dof_invweight0)
    assert all(np.array_equal(a, b) for a, b in zip(before, after, strict=True))


@pytest.mark.parametrize("controller", ["diff-ik", "osc"])
def test_a_hard_arm_still_holds_its_pose(controller):
    """Under a hard draw of its dynamics the arm at home, told to hold, stays within a millimetre."""
    config = default_scene_config()
    config["randomization"]["level"] = "hard"
    config["controller"] = controller
    scene = build_office_scene(config, 1)
    PlanRunner(scene, 1, None, lambda: {})
    ex = Executor(scene)
    start = scene.ee_pos()
    for _ in range(50):
        ex._tick("settle")
    assert np.linalg.norm(scene.ee_pos() - start) < 1e-3
