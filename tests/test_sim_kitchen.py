"""The physical ChefWorld kitchen: adds by both agents, finger grasps, pot contents from the read-back."""

import numpy as np
import pytest

import cirl_mujoco.paths
from cirl_mujoco.domains.kitchen.scene import (
    PlanError,
    add_plan,
    bin_centres,
    build_kitchen_scene,
    default_kitchen_config,
    pot_contents,
    stock,
    wait_plan,
)
from cirl_mujoco.paths import MissingAssetError
from cirl_mujoco.sim.executor import Executor, MoveArm, Plan, Primitive, Release
from cirl_mujoco.sim.objects import KITCHEN_SIZES
from cirl_mujoco.sim.randomization import HandNoise, Perception, Ranges, stream


def _config(level="none", units=3):
    config = default_kitchen_config()
    config["randomization"]["level"] = level
    config["layout"]["units_per_bin"] = units
    return config


def _noise(scene, seed=0):
    ranges = Ranges.of(scene.config["randomization"])
    return HandNoise(ranges, stream(seed, "hand")), Perception(scene, ranges, stream(seed, "perception"))


@pytest.fixture(scope="module")
def small():
    return Executor(build_kitchen_scene(_config(), 2))


@pytest.fixture
def ex(small):
    small.reset()
    return small


@pytest.mark.parametrize("n", [2, 7])
def test_scene_at_home_rests_every_unit_in_its_bin(n):
    scene = build_kitchen_scene(_config(), n)
    d = scene.data
    info = scene.extra
    assert info.num_ingredients == n and len(scene.items) == n * info.units_per_bin
    names = [scene.model.body(i).name for i in range(scene.model.nbody)]
    assert len(set(names)) == len(names)
    assert not {g for c in d.contact[: d.ncon] for g in (c.geom1, c.geom2)} & scene.arm_geoms
    assert pot_contents(scene).tolist() == [0] * n
    assert [len(stock(scene, i)) for i in range(n)] == [info.units_per_bin] * n
    assert d.site_xmat[scene.ee_site_id].reshape(3, 3)[:, 2][2] < -0.99


def test_mixed_units_fit_their_bins_and_rest_there_at_the_hard_level():
    """scene.objects=mixed: every unit is a box, cylinder or sphere of 2.5-4 cm; built at the hard
    level over 8 seeds, every one (balls on their wall-less boards among them) rests in its bin."""
    config = _config("hard")
    config["objects"] = "mixed"
    shapes = set()
    for seed in range(8):
        scene = build_kitchen_scene(config, 3, seed)
        drawn = scene.extra.draws["objects"]
        assert set(drawn) == {it.name for it in scene.items}
        shapes |= {d["shape"] for d in drawn.values()}
        for it in scene.items:
            assert 0.025 - 1e-9 <= 2 * it.half_size.min() and 2 * it.half_size.max() <= 0.04 + 1e-9, it.name
        assert pot_contents(scene).tolist() == [0, 0, 0]
        assert [len(stock(scene, i)) for i in range(3)] == [3, 3, 3], seed
    assert shapes == {"box", "cylinder", "sphere"}


@pytest.mark.parametrize("n, height", [(4, None), (7, None), (7, KITCHEN_SIZES.box_height[0])])
def test_the_jaco_reaches_every_units_grasp_height_at_the_hard_levels_extreme_draws(n, height):
    """Too near the base the Jaco's forearm hits its upper arm before the fingers reach a unit (with
    the bins 3 cm nearer, 2 of 100 hard episodes timed out so): every bin's nearest and farthest unit,
    moved by the hard level's largest container and item offsets towards and away from the base and
    the bin turned by its largest yaw, is reached by the vertical approach a pick makes. The scene
    holds one unit per bin, at the bin's centre, so the open fingers meet no neighbour of a unit that
    is not there: this checks the arm, not the row. With a `height` the unit is that much tall (the
    mixed set's lowest, 2.5 cm, is grasped lowest)."""
    config = _config()
    layout, hard = config["layout"], config["randomization"]["hard"]
    shift = hard["container_xy"] + hard["item_xy"]
    yaw = np.radians(hard["container_yaw_deg"])
    half_row = (layout["units_per_bin"] - 1) / 2 * layout["item_pitch"]
    scene = build_kitchen_scene(_config(units=1), n)
    ex = Executor(scene)
    z = scene.item_pos(scene.items[0])[2] + config["plan"]["grasp_above_centre"]  # as add_plan grasps
    if height is not None:
        z += height / 2 - scene.items[0].half_height
    for x0, y0 in bin_centres(layout, n):
        inward = np.sign(y0) if y0 else 1.0
        for x, y in ((x0 - half_row * np.cos(yaw) - shift, y0 - inward * (half_row * np.sin(yaw) + shift)),
                     (x0 + half_row * np.cos(yaw) + shift, y0 + inward * (half_row * np.sin(yaw) + shift))):
            ex.reset()
            descent = (MoveArm((x, y, 0.15), None, "carry"), MoveArm((x, y, z), None, "approach"))
            result = ex.run(Plan("robot", (Primitive("move", descent),)))
            assert result.status == "ok", (round(x, 3), round(y, 3), result.detail)


def _containers_touching(scene) -> set[tuple[str, str]]:
    """Pairs of containers whose geoms touch (contacts from an awake forward pass: sleeping bodies
    are not collided)."""
    import mujoco

    m = scene.model
    awake = mujoco.MjData(m)
    awake.qpos[:] = scene.data.qpos
    m.opt.enableflags &= ~int(mujoco.mjtEnableBit.mjENBL_SLEEP)
    try:
        mujoco.mj_forward(m, awake)
    finally:
        m.opt.enableflags |= int(mujoco.mjtEnableBit.mjENBL_SLEEP)
    owner = {g: name for name, c in scene.containers.items() for g in c.geoms}
    return {
        tuple(sorted((owner[c.geom1], owner[c.geom2])))
        for c in awake.contact[: awake.ncon]
        if c.geom1 in owner and c.geom2 in owner and owner[c.geom1] != owner[c.geom2]
    }


def test_no_two_containers_touch_in_100_hard_scenes():
    """Bins drawn overlapping at the hard level rested one on another and never settled (81 of 100
    hard scenes before bins were redrawn): in none of 100 hard scenes, as built and settled, does a
    geom of one container touch another's."""
    config = _config("hard")
    touching = {}
    for seed in range(100):
        pairs = _containers_touching(build_kitchen_scene(config, 4, seed=seed))
        if pairs:
            touching[seed] = pairs
    assert touching == {}


def test_bins_that_cannot_be_placed_apart_are_one_clear_error():
    from cirl_mujoco.errors import UserError

    config = _config("hard")
    config["layout"]["bin_pitch"] = 0.05
    with pytest.raises(UserError, match="bins cannot be placed apart"):
        build_kitchen_scene(config, 4, seed=0)


def test_missing_asset_is_reported(monkeypatch, tmp_path):
    monkeypatch.setattr(cirl_mujoco.paths, "data_dir", lambda name: tmp_path)
    with pytest.raises(MissingAssetError, match="common/workspace.xml"):
        build_kitchen_scene()


def test_human_then_robot_add_and_contents_follow(ex):
    scene = ex.scene
    hand, seen = _noise(scene)
    first = ex.run(add_plan(scene, "human", 0, hand, seen))
    assert first.status == "ok", first.detail
    assert pot_contents(scene).tolist() == [1, 0]
    second = ex.run(add_plan(scene, "robot", 1, hand, seen))
    assert second.status == "ok", second.detail
    assert pot_contents(scene).tolist() == [1, 1]
    assert min(second.carry_contacts.values()) >= 2 and second.max_deviation < 0.01
    assert [len(stock(scene, i)) for i in range(2)] == [2, 2]
    waited = ex.run(wait_plan(scene, "robot"))
    assert waited.status == "ok" and pot_contents(scene).tolist() == [1, 1]


def test_farthest_bins_of_seven_both_agents():
    ex = Executor(build_kitchen_scene(_config(units=2), 7))
    hand, seen = _noise(ex.scene)
    for actor, ingredient in (("robot", 0), ("robot", 6), ("human", 6)):
        result = ex.run(add_plan(ex.scene, actor, ingredient, hand, seen))
        assert result.status == "ok", (actor, ingredient, result.detail)
    assert pot_contents(ex.scene).tolist() == [1, 0, 0, 0, 0, 0, 2]
    with pytest.raises(PlanError, match="empty"):
        add_plan(ex.scene, "human", 6, hand, seen)


def test_release_outside_the_pot_is_misplaced_and_shows_in_contents(ex):
    scene = ex.scene
    hand, seen = _noise(scene)
    plan = add_plan(scene, "robot", 0, hand, seen)
    prims = list(plan.primitives)
    i = next(k for k, p in enumerate(prims) if p.kind == "place")
    # Over bare table, between the bins and the pot, instead of over the pot.
    steps = (MoveArm((0.47, -0.30, 0.15), None, "carry"), MoveArm((0.47, -0.30, 0.03), None, "approach"),
             Release("arm"), MoveArm((0.47, -0.30, 0.15)))
    prims[i] = Primitive("place", steps, item=prims[i].item, container="pot")
    result = ex.run(Plan("robot", tuple(prims)))
    assert result.status == "misplaced"
    assert "ended in no container" in result.detail and "not the pot" in result.detail
    assert pot_contents(scene).tolist() == [0, 0]
    assert scene.item_pos(scene.item(prims[i].item))[2] < 0.03  # lying on the table
    # A real add after the failure still works and is what the pot shows.
    assert ex.run(add_plan(scene, "human", 0, hand, seen)).status == "ok"
    assert pot_contents(scene).tolist() == [1, 0]


def test_a_unit_still_in_the_fingers_over_the_pot_is_not_in_the_pot(ex):
    scene = ex.scene
    hand, seen = _noise(scene)
    plan = add_plan(scene, "robot", 1, hand, seen)
    place = next(p for p in plan.primitives if p.kind == "place")
    hovering = Primitive("place", place.steps[:2], item=place.item, container="pot")
    result = ex.run(Plan("robot", (plan.primitives[0], hovering)))
    assert result.status == "misplaced"
    assert pot_contents(scene).tolist() == [0, 0]


def test_bad_requests_are_refused(ex):
    hand, seen = _noise(ex.scene)
    with pytest.raises(ValueError, match="actor"):
        add_plan(ex.scene, "chef", 0, hand, seen)
    with pytest.raises(ValueError, match="ingredient"):
        add_plan(ex.scene, "robot", 2, hand, seen)
    with pytest.raises(ValueError, match="2 to 7"):
        build_kitchen_scene(_config(), 8)


def test_same_seed_is_bit_identical():
    finals = []
    for _ in range(2):
        scene = build_kitchen_scene(_config("nominal", units=2), 3, seed=5)
        ex = Executor(scene)
        hand, seen = _noise(scene, 5)
        statuses = [ex.run(add_plan(scene, "human", 2, hand, seen)).status,
                    ex.run(add_plan(scene, "robot", 0, hand, seen)).status]
        assert statuses == ["ok", "ok"]
        assert pot_contents(scene).tolist() == [1, 0, 1]
        finals.append((scene.data.qpos.copy(), scene.data.time))
    assert np.array_equal(finals[0][0], finals[1][0]) and finals[0][1] == finals[1][1]
