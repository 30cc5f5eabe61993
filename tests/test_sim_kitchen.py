"""The physical ChefWorld kitchen: scene, add plans by both agents, pot contents read from physics."""

import numpy as np
import pytest

import cirl_mujoco.paths
from cirl_mujoco.paths import MissingAssetError
from cirl_mujoco.sim.abstraction import counts_series
from cirl_mujoco.sim.executor import Executor, FrameRecorder, MoveArm, Plan, PlanError, Release
from cirl_mujoco.sim.kitchen import (
    add_plan,
    build_kitchen_scene,
    default_kitchen_config,
    pot_contents,
    pot_contents_series,
    stock,
    wait_plan,
)


@pytest.fixture(scope="module")
def small():
    return Executor(build_kitchen_scene(default_kitchen_config(2, units_per_bin=3)))


@pytest.fixture
def ex(small):
    small.reset()
    return small


@pytest.mark.parametrize("n", [2, 7])
def test_scene_at_home_touches_only_bin_floors(n):
    scene = build_kitchen_scene(default_kitchen_config(n))
    m, d = scene.model, scene.data
    info = scene.extra
    assert info.num_ingredients == n and len(scene.items) == n * info.units_per_bin
    names = [m.body(i).name for i in range(m.nbody)]
    assert len(set(names)) == len(names)
    # Every contact at home is an item resting on the floor of its own bin: nothing else touches.
    floors = {m.geom(f"bin_{i}_floor").id: info.ingredient_names[i] for i in range(n)}
    kind_of = {it.body_id: it.kind for it in scene.items}
    assert d.ncon <= 4 * len(scene.items)
    for c in d.contact[: d.ncon]:
        pair = {c.geom1, c.geom2}
        floor = pair & floors.keys()
        assert len(floor) == 1, [m.geom(g).name for g in pair]
        (other,) = pair - floor
        assert kind_of[m.geom_bodyid[other]] == floors[floor.pop()]
    assert pot_contents(scene).tolist() == [0] * n
    assert [len(stock(scene, i)) for i in range(n)] == [info.units_per_bin] * n
    tool_axis = d.site_xmat[scene.ee_site_id].reshape(3, 3)[:, 2]
    assert tool_axis[2] < -0.99


def test_missing_asset_is_reported(monkeypatch, tmp_path):
    monkeypatch.setattr(cirl_mujoco.paths, "data_dir", lambda name: tmp_path)
    with pytest.raises(MissingAssetError, match="common/workspace.xml"):
        build_kitchen_scene()


def test_human_then_robot_add_and_contents_follow(ex):
    scene = ex.scene
    first = ex.run(add_plan(scene, "human", 0))
    assert first.status == "ok", first.detail
    assert pot_contents(scene).tolist() == [1, 0]
    second = ex.run(add_plan(scene, "robot", 1))
    assert second.status == "ok", second.detail
    assert pot_contents(scene).tolist() == [1, 1]
    assert [len(stock(scene, i)) for i in range(2)] == [2, 2]
    waited = ex.run(wait_plan(scene, "robot"))
    assert waited.status == "ok" and pot_contents(scene).tolist() == [1, 1]


def test_farthest_bins_of_seven_both_agents():
    ex = Executor(build_kitchen_scene(default_kitchen_config(7, units_per_bin=2)))
    for actor, ingredient in (("robot", 0), ("robot", 6), ("human", 6)):
        result = ex.run(add_plan(ex.scene, actor, ingredient))
        assert result.status == "ok", (actor, ingredient, result.detail)
    assert pot_contents(ex.scene).tolist() == [1, 0, 0, 0, 0, 0, 2]
    with pytest.raises(PlanError, match="empty"):
        add_plan(ex.scene, "human", 6)


def test_release_outside_the_pot_is_a_drop_and_shows_in_contents(ex):
    scene = ex.scene
    plan = add_plan(scene, "robot", 0)
    steps = list(plan.steps)
    release = next(i for i, s in enumerate(steps) if isinstance(s, Release))
    # Over bare table, between the bins and the pot, instead of over the pot.
    steps[release - 2] = MoveArm((0.47, -0.25, 0.14))
    steps[release - 1] = MoveArm((0.47, -0.25, 0.06))
    steps[release + 1] = MoveArm((0.47, -0.25, 0.14))
    recorder = FrameRecorder(scene, every=10)
    recorder.record()
    result = ex.run(Plan(actor="robot", steps=tuple(steps), targets=plan.targets), recorder)
    assert result.status == "dropped"
    assert "ended in no region, not the pot" in result.detail
    assert pot_contents(scene).tolist() == [0, 0]
    dropped = scene.item(next(iter(plan.targets)))
    assert scene.item_pos(dropped)[2] < 0.02  # lying on the table
    series = pot_contents_series(scene, recorder.arrays()["xpos"])
    assert series.shape == (len(recorder.arrays()["time"]), 2) and not series.any()
    # A real add after the drop still works and is what the pot shows.
    assert ex.run(add_plan(scene, "human", 0)).status == "ok"
    assert pot_contents(scene).tolist() == [1, 0]


def test_series_follow_physics(ex):
    scene = ex.scene
    recorder = FrameRecorder(scene, every=25)
    recorder.record()
    assert ex.run(add_plan(scene, "human", 1), recorder).status == "ok"
    frames = recorder.arrays()
    series = pot_contents_series(scene, frames["xpos"])
    assert series[0].tolist() == [0, 0] and series[-1].tolist() == pot_contents(scene).tolist() == [0, 1]
    assert np.all(np.diff(series[:, 1]) >= 0)
    named = counts_series(scene, frames["xpos"])
    assert sorted(named) == sorted(scene.extra.ingredient_names)
    assert frames["hand"].shape == frames["ee"].shape == (len(frames["time"]), 3)


def test_bad_requests_are_refused(ex):
    with pytest.raises(ValueError, match="actor"):
        add_plan(ex.scene, "chef", 0)
    with pytest.raises(ValueError, match="ingredient"):
        add_plan(ex.scene, "robot", 2)
    with pytest.raises(ValueError, match="2 to 7"):
        default_kitchen_config(8)
    bad = default_kitchen_config(3)
    bad["layout"]["bins"] = bad["layout"]["bins"][:2]
    with pytest.raises(ValueError, match="one bin per ingredient"):
        build_kitchen_scene(bad)


def test_identical_runs_are_bit_identical():
    finals = []
    for _ in range(2):
        ex = Executor(build_kitchen_scene(default_kitchen_config(3, units_per_bin=2)))
        statuses = [ex.run(add_plan(ex.scene, "human", 2)).status, ex.run(add_plan(ex.scene, "robot", 0)).status]
        assert statuses == ["ok", "ok"]
        assert pot_contents(ex.scene).tolist() == [1, 0, 1]
        finals.append((ex.scene.data.qpos.copy(), ex.scene.data.time))
    assert np.array_equal(finals[0][0], finals[1][0]) and finals[0][1] == finals[1][1]
