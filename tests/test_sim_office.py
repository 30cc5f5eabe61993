"""The physical office-supply task: scene, plans, executor statuses, counts read from physics."""

import numpy as np
import pytest

import cirl_mujoco.paths
from cirl_mujoco.paths import MissingAssetError
from cirl_mujoco.sim.abstraction import tray_counts, tray_counts_series
from cirl_mujoco.sim.executor import (
    Attach,
    Executor,
    FrameRecorder,
    MoveArm,
    Plan,
    Release,
    Settle,
    raw_steps_per_second,
)
from cirl_mujoco.sim.office import PlanError, human_plan, robot_plan
from cirl_mujoco.sim.scene import build_scene

HUMAN_ACTIONS = [(0, 2), (1, 1), (2, 0)]
ROBOT_ACTIONS = [(0, 90), (50, 50), (90, 0)]


@pytest.fixture(scope="module")
def executor():
    return Executor(build_scene())


@pytest.fixture
def ex(executor):
    executor.reset()
    return executor


def _counts(action):
    return {"paperclips": action[0], "staples": action[1]}


def test_home_pose_has_no_arm_contacts(ex):
    scene = ex.scene
    m, d = scene.model, scene.data
    arm_bodies = {i for i in range(m.nbody) if m.body(i).name.startswith("jaco_arm/")}
    touching = [
        (m.geom(c.geom1).name, m.geom(c.geom2).name)
        for c in d.contact[: d.ncon]
        if m.geom_bodyid[c.geom1] in arm_bodies or m.geom_bodyid[c.geom2] in arm_bodies
    ]
    assert touching == []
    assert d.ncon <= 4 * len(scene.items)  # only items resting on the table
    assert tray_counts(scene) == {"paperclips": 0, "staples": 0}
    tool_axis = d.site_xmat[scene.ee_site_id].reshape(3, 3)[:, 2]
    assert tool_axis[2] < -0.99


def test_missing_asset_is_reported(monkeypatch, tmp_path):
    monkeypatch.setattr(cirl_mujoco.paths, "data_dir", lambda name: tmp_path)
    with pytest.raises(MissingAssetError, match="office/table.xml"):
        build_scene()


@pytest.mark.parametrize("action", HUMAN_ACTIONS)
def test_human_actions(ex, action):
    result = ex.run(human_plan(ex.scene, action))
    assert result.status == "ok", result.detail
    assert tray_counts(ex.scene) == _counts(action)


@pytest.mark.parametrize("action", ROBOT_ACTIONS)
def test_robot_actions(ex, action):
    result = ex.run(robot_plan(ex.scene, action))
    assert result.status == "ok", result.detail
    assert tray_counts(ex.scene) == _counts(action)
    assert result.steps > 0 and result.sim_seconds > 0


def test_release_outside_the_tray_is_a_drop_and_changes_the_count(ex):
    plan = robot_plan(ex.scene, (90, 0))
    steps = list(plan.steps)
    second_release = [i for i, s in enumerate(steps) if isinstance(s, Release)][1]
    steps[second_release - 1] = MoveArm((0.30, -0.02, 0.15))  # over bare table, between the trays
    result = ex.run(Plan(actor="robot", steps=tuple(steps), targets=plan.targets))
    assert result.status == "dropped"
    assert "paperclip_crate_40 ended in no region" in result.detail
    assert tray_counts(ex.scene) == {"paperclips": 50, "staples": 0}


def test_missed_grasp_is_a_drop(ex):
    result = ex.run(Plan(actor="robot", steps=(Attach("arm", "staple_crate_50"),), targets={}))
    assert result.status == "dropped" and result.failed_step == 0
    assert "missed" in result.detail


def test_unreachable_target_times_out(ex):
    result = ex.run(Plan(actor="robot", steps=(MoveArm((2.0, 0.0, 0.1)),)))
    assert result.status == "timeout"
    assert "IK did not converge" in result.detail


def test_blow_up_is_unstable(ex):
    # Twice: MuJoCo resets mjData on a blow-up (its warning count ends at 1 each time), so the
    # second one must be caught too.
    for _ in range(2):
        ex.scene.data.qvel[ex.scene.items[0].dof_adr] = 1e11
        result = ex.run(Plan(actor="robot", steps=(Settle(),)))
        assert result.status == "unstable"


def test_impossible_actions_are_refused(ex):
    with pytest.raises(PlanError):
        robot_plan(ex.scene, (30, 60))
    with pytest.raises(PlanError):
        human_plan(ex.scene, (3, 0))


def test_recorder_frames_match_physics(ex):
    recorder = FrameRecorder(ex.scene, every=7)
    recorder.record()
    result = ex.run(human_plan(ex.scene, (1, 1)), recorder)
    frames = recorder.arrays()
    n = len(frames["time"])
    assert n == 1 + result.steps // 7
    nbody = ex.scene.model.nbody
    assert frames["xpos"].shape == (n, nbody, 3) and frames["xquat"].shape == (n, nbody, 4)
    assert frames["hand"].shape == (n, 3) and frames["ee"].shape == (n, 3)
    assert np.all(np.diff(frames["time"]) > 0)
    series = tray_counts_series(ex.scene, frames["xpos"])
    assert series["paperclips"][0] == 0 and series["paperclips"][-1] == tray_counts(ex.scene)["paperclips"]
    assert raw_steps_per_second(ex.scene, steps=200) > 0


def test_identical_runs_are_bit_identical():
    finals = []
    for _ in range(2):
        ex = Executor(build_scene())
        statuses = [
            ex.run(human_plan(ex.scene, (1, 1))).status,
            ex.run(robot_plan(ex.scene, (50, 50))).status,
        ]
        assert statuses == ["ok", "ok"]
        assert tray_counts(ex.scene) == {"paperclips": 51, "staples": 51}
        finals.append(ex.scene.data.qpos.copy())
    assert np.array_equal(finals[0], finals[1])
