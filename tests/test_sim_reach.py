"""The physical goal-reaching scene: grid, RBF markers, cell moves read back from the end-effector."""

import mujoco
import numpy as np
import pytest

import cirl_mujoco.paths
from cirl_mujoco.domains.goal_reaching.scene import (
    build_reach_scene,
    cell_centre,
    cell_index,
    cell_of,
    cells_of,
    default_reach_config,
    grid_coords,
    index_cell,
    move_plan,
    set_rbf,
    start_plan,
)
from cirl_mujoco.paths import MissingAssetError
from cirl_mujoco.sim.executor import Executor, MoveHand, Plan, Primitive
from cirl_mujoco.sim.recorder import FrameRecorder

CENTRES = [[2.0, 3.0], [7.0, 7.0], [5.5, 0.5]]
THETA = [0.9, -0.6, 0.0]
# Middle start, N/E/S/W steps with a no-op-free 8-step learning path, then 8 deployment steps from a
# corner start: 16 moves in all, as in the default game (10 x 10, horizon 16).
LEARNING = [(5, 5), (6, 5), (6, 6), (7, 6), (7, 7), (7, 8), (6, 8), (5, 8), (5, 9)]
DEPLOYMENT = [(0, 0), (0, 1), (1, 1), (2, 1), (2, 2), (2, 3), (1, 3), (1, 4), (0, 4)]


@pytest.fixture(scope="module")
def executor():
    return Executor(build_reach_scene(default_reach_config(centres=CENTRES, theta=THETA)))


@pytest.fixture
def ex(executor):
    executor.reset()
    return executor


def _episode(ex):
    """Start cell + 8 moves, twice; returns (statuses, realized cells, ee positions)."""
    statuses, cells, ee = [], [], []
    for path, actor in ((LEARNING, "human"), (DEPLOYMENT, "robot")):
        for i, cell in enumerate(path):
            plan = start_plan(ex.scene, cell, actor) if i == 0 else move_plan(ex.scene, cell, actor)
            statuses.append(ex.run(plan).status)
            ee.append(ex.scene.ee_pos())
            cells.append(cell_of(ex.scene, ee[-1]))
    return statuses, cells, np.array(ee)


def test_scene_has_grid_markers_and_no_contacts(ex):
    scene = ex.scene
    m = scene.model
    info = scene.extra
    assert (info.rows, info.cols) == (10, 10) and scene.data.ncon == 0
    assert not scene.items and not scene.containers and not scene.has_hand
    names = [m.body(i).name for i in range(m.nbody)]
    assert len(set(names)) == len(names) and {"grid", "rbf_0", "rbf_1", "rbf_2"} <= set(names)
    tiles = [g for g in range(m.ngeom) if m.geom(g).name.startswith("cell_")]
    assert len(tiles) == 100 and all(m.geom_contype[g] == m.geom_conaffinity[g] == 0 for g in tiles)
    pos, neg, zero = (m.geom_rgba[g] for g in info.marker_geoms)
    assert pos[1] > pos[0] and neg[0] > neg[1] and zero[0] == zero[1]  # green +, red -, grey 0
    sizes = m.geom_size[info.marker_geoms, 0]
    assert sizes[0] > sizes[1] > sizes[2]  # radius grows with |θ|
    assert np.allclose(scene.data.xpos[info.marker_bodies[0], :2], cell_centre(scene, (3, 2))[:2])


def test_missing_asset_is_reported(monkeypatch, tmp_path):
    monkeypatch.setattr(cirl_mujoco.paths, "data_dir", lambda name: tmp_path)
    with pytest.raises(MissingAssetError, match="common/workspace.xml"):
        build_reach_scene()


def test_every_cell_is_reachable_and_discretises_back(ex):
    from cirl_mujoco.sim.controllers import PlacementIK

    scene = ex.scene
    home = scene.home_qpos[scene.arm_qpos_adr]
    ik = PlacementIK(scene)
    for index in range(scene.extra.num_cells):
        cell = index_cell(scene, index)
        assert cell_index(scene, cell) == index
        target = cell_centre(scene, cell)
        assert ik.solve(home, target).converged, cell
        assert cell_of(scene, target) == cell
        assert np.allclose(grid_coords(scene, target), [cell[1], cell[0]])


def test_a_path_of_moves_ends_in_the_intended_cells(ex):
    statuses, cells, ee = _episode(ex)
    assert statuses == ["ok"] * len(statuses)
    assert cells == LEARNING + DEPLOYMENT
    targets = np.array([cell_centre(ex.scene, c) for c in LEARNING + DEPLOYMENT])
    assert np.max(np.linalg.norm(ee - targets, axis=1)) < ex.scene.config["arm"]["position_tolerance"]


def test_start_plan_places_the_arm_without_time(ex):
    t0 = ex.scene.data.time
    result = ex.run(start_plan(ex.scene, (9, 0)))
    assert result.status == "ok" and result.steps == 0 and ex.scene.data.time == t0
    assert cell_of(ex.scene, ex.scene.ee_pos()) == (9, 0)
    assert ex.run(move_plan(ex.scene, (8, 0))).status == "ok"
    assert cell_of(ex.scene, ex.scene.ee_pos()) == (8, 0)


def test_every_cell_is_placed_away_from_the_wrist_singularity(ex):
    """A placement near the wrist singularity (joints 4 and 6 aligned) leaves the Cartesian
    controller unable to hold the tool: with the grid 3 cm nearer the base the near column placed at
    least singular value 0.0008 and paths from there timed out."""
    scene, model, data = ex.scene, ex.scene.model, ex.scene.data
    jacobian = np.zeros((6, model.nv))
    least = []
    for cell in np.ndindex(scene.extra.rows, scene.extra.cols):
        ex.reset()
        assert ex.run(start_plan(scene, cell)).status == "ok"
        mujoco.mj_jacSite(model, data, jacobian[:3], jacobian[3:], scene.ee_site_id)
        least.append(np.linalg.svd(jacobian[:, scene.arm_dof_adr], compute_uv=False)[-1])
    assert min(least) > 0.03


def test_a_path_down_the_near_column_and_along_the_near_row_reaches_every_cell(ex):
    path = [(r, 0) for r in range(5, -1, -1)] + [(0, c) for c in range(1, 4)] + [(1, 1), (1, 1)]
    assert ex.run(start_plan(ex.scene, path[0])).status == "ok"
    for cell in path[1:]:
        assert ex.run(move_plan(ex.scene, cell)).status == "ok", cell
        assert cell_of(ex.scene, ex.scene.ee_pos()) == cell


def test_off_grid_is_none(ex):
    scene = ex.scene
    lo = cell_centre(scene, (0, 0))
    hi = cell_centre(scene, (9, 9))
    half = scene.extra.cell_size / 2
    assert cell_of(scene, lo - [half + 1e-4, 0, 0]) is None
    assert cell_of(scene, lo - [0, half + 1e-4, 0]) is None
    assert cell_of(scene, hi + [half + 1e-4, 0, 0]) is None
    assert cell_of(scene, lo - [half - 1e-4, half - 1e-4, 0]) == (0, 0)
    assert cell_of(scene, [2.0, 2.0, 0.1]) is None
    cells = cells_of(scene, np.array([lo, [2.0, 2.0, 0.1], hi]))
    assert cells.tolist() == [[0, 0], [-1, -1], [9, 9]]
    with pytest.raises(ValueError, match="cell"):
        move_plan(scene, (10, 0))
    with pytest.raises(ValueError, match="hand proxy"):
        ex.run(Plan("human", (Primitive("move", (MoveHand((0.5, 0.0, 0.2)),)),)))


def test_recorded_path_discretises_to_the_visited_cells(ex):
    recorder = FrameRecorder(ex.scene, every=5)
    ex.run(start_plan(ex.scene, (5, 5)))
    recorder.record()
    for cell in [(5, 6), (5, 7), (6, 7)]:
        assert ex.run(move_plan(ex.scene, cell), recorder).status == "ok"
    frames = recorder.arrays()
    assert "hand" not in frames
    visited = [tuple(c) for c in cells_of(ex.scene, frames["ee"])]
    distinct = [c for i, c in enumerate(visited) if i == 0 or c != visited[i - 1]]
    assert distinct == [(5, 5), (5, 6), (5, 7), (6, 7)]


def test_set_rbf_moves_and_recolours_markers(executor):
    scene = executor.scene
    set_rbf(scene, [[0, 0], [9, 9], [4, 4]], [-1.0, 1.0, 0.2])
    info = scene.extra
    assert np.allclose(scene.data.xpos[info.marker_bodies[1], :2], cell_centre(scene, (9, 9))[:2])
    rgba = scene.model.geom_rgba[info.marker_geoms]
    assert rgba[0, 0] > rgba[0, 1] and rgba[1, 1] > rgba[1, 0]
    with pytest.raises(ValueError, match="3 RBF markers"):
        set_rbf(scene, [[0, 0]], [1.0])
    set_rbf(scene, CENTRES, THETA)


def test_bad_configs_are_refused():
    with pytest.raises(ValueError, match="does not fit on the table"):
        build_reach_scene(default_reach_config(rows=40, cols=40))
    with pytest.raises(ValueError, match="centres"):
        build_reach_scene(default_reach_config(centres=[[1, 1]], theta=[0.5, 0.5]))


def test_identical_runs_are_bit_identical():
    runs = []
    for _ in range(2):
        ex = Executor(build_reach_scene(default_reach_config(centres=CENTRES, theta=THETA)))
        statuses, cells, ee = _episode(ex)
        assert statuses == ["ok"] * len(statuses)
        runs.append((ee, ex.scene.data.qpos.copy(), ex.scene.data.time))
    assert np.array_equal(runs[0][0], runs[1][0]) and np.array_equal(runs[0][1], runs[1][1])
    assert runs[0][2] == runs[1][2]


def test_path_executor_for_the_navigation_game_is_history_free():
    from types import SimpleNamespace

    from cirl_mujoco.domains.goal_reaching.executor import make_executor

    run = make_executor({"grid": {"width": 10, "height": 10}}, seed=0)
    trial = SimpleNamespace(stream="test", index=0, centres=np.array(CENTRES), theta=np.array(THETA))
    demo = np.array([55, 65, 66, 66, 67, 57, 47, 48, 49])  # N, E, no-op, E, S, S, E, E
    other = np.array([0, 1, 11, 12, 22, 23, 24, 25, 35])
    assert run(trial, "demonstration", demo).tolist() == demo.tolist()
    first = run.last
    assert first.ok and first.phase == "demonstration" and first.ee.shape == (9, 3)
    assert np.allclose(first.grid_xy[0], [5, 5], atol=0.25)
    assert run(trial, "deployment", other).tolist() == other.tolist()
    again = run(trial, "demonstration", demo)
    assert again.tolist() == demo.tolist() and np.array_equal(run.last.ee, first.ee)
    assert run.status_counts == {"ok": 27}
    with pytest.raises(ValueError, match="phase"):
        run(trial, "practice", demo)
