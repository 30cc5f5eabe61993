"""The physical office scene: finger grasps, Cartesian motion, statuses and counts from the read-back."""

import mujoco
import numpy as np
import pytest

import cirl_mujoco.paths
from cirl_mujoco.domains.office.scene import (
    PlanError,
    build_office_scene,
    default_scene_config,
    human_plan,
    robot_plan,
    tray_counts,
)
from cirl_mujoco.paths import MissingAssetError
from cirl_mujoco.sim.executor import (
    Executor,
    Grasp,
    MoveArm,
    Plan,
    Primitive,
    Release,
    Settle,
    raw_steps_per_second,
)
from cirl_mujoco.sim.randomization import HandNoise, Perception, Ranges, stream
from cirl_mujoco.sim.readback import HELD, placements
from cirl_mujoco.sim.recorder import FrameRecorder

HUMAN_ACTIONS = [(0, 2), (1, 1), (2, 0)]
ROBOT_ACTIONS = [(0, 90), (50, 50), (90, 0)]


def _config(level="none", **items):
    config = default_scene_config()
    config["randomization"]["level"] = level
    config["items"].update(items)
    return config


def _noise(scene, seed=0):
    ranges = Ranges.of(scene.config["randomization"])
    return HandNoise(ranges, stream(seed, "hand")), Perception(scene, ranges, stream(seed, "perception"))


@pytest.fixture(scope="module")
def executor():
    return Executor(build_office_scene(_config()))


@pytest.fixture
def ex(executor):
    executor.reset()
    return executor


def _counts(action):
    return {"paperclips": action[0], "staples": action[1]}


def test_home_pose_touches_nothing_and_counts_nothing(ex):
    scene = ex.scene
    m, d = scene.model, scene.data
    assert not {g for c in d.contact[: d.ncon] for g in (c.geom1, c.geom2)} & scene.arm_geoms
    assert tray_counts(scene) == {"paperclips": 0, "staples": 0}
    assert d.site_xmat[scene.ee_site_id].reshape(3, 3)[:, 2][2] < -0.99
    # No attachment of any kind involves the Jaco: every equality is the hand proxy's.
    arm_bodies = {b for b in range(m.nbody) if m.body(b).name.startswith("jaco_arm/")}
    assert m.neq == len(scene.items)
    assert not arm_bodies & ({int(b) for b in m.eq_obj1id} | {int(b) for b in m.eq_obj2id})


def test_missing_asset_is_reported(monkeypatch, tmp_path):
    monkeypatch.setattr(cirl_mujoco.paths, "data_dir", lambda name: tmp_path)
    with pytest.raises(MissingAssetError, match="office/table.xml"):
        build_office_scene()


@pytest.mark.parametrize("action", HUMAN_ACTIONS)
def test_human_actions(ex, action):
    hand, _ = _noise(ex.scene)
    result = ex.run(human_plan(ex.scene, action, hand))
    assert result.status == "ok", result.detail
    assert tray_counts(ex.scene) == _counts(action)


@pytest.mark.parametrize("action", ROBOT_ACTIONS)
def test_robot_actions_carry_crates_in_the_fingers(ex, action):
    _, seen = _noise(ex.scene)
    result = ex.run(robot_plan(ex.scene, action, seen))
    assert result.status == "ok", result.detail
    assert tray_counts(ex.scene) == _counts(action)
    picks = [o for o in result.outcomes if o.kind == "pick"]
    assert len(picks) == 2 and all(o.success for o in picks)
    assert len(result.carry_contacts) == 2 and min(result.carry_contacts.values()) >= 2
    assert result.max_deviation < 0.01  # straight Cartesian segments
    assert not ex.scene.data.eq_active.any()


def test_release_over_bare_table_is_misplaced_and_counted_where_it_lies(ex):
    _, seen = _noise(ex.scene)
    plan = robot_plan(ex.scene, (90, 0), seen)
    prims = list(plan.primitives)
    second_place = [i for i, p in enumerate(prims) if p.kind == "place"][1]
    over_table = (0.30, -0.02, 0.03)
    steps = (MoveArm((0.30, -0.02, 0.12), None, "carry"), MoveArm(over_table, None, "approach"), Release("arm"),
             MoveArm((0.30, -0.02, 0.12)))
    prims[second_place] = Primitive("place", steps, item=prims[second_place].item, container="paperclip")
    result = ex.run(Plan("robot", tuple(prims)))
    assert result.status == "misplaced"
    assert "paperclip_crate_40 ended in no container" in result.detail
    assert [o.success for o in result.outcomes if o.kind == "place"] == [True, False]
    assert tray_counts(ex.scene) == {"paperclips": 50, "staples": 0}


def test_a_failed_carry_lets_go_and_counts_only_where_the_crate_came_to_rest(ex):
    """A carry sent out of reach fails with the crate in the fingers (straining, the arm lets it shift
    past the carry tolerance: `dropped`); the hand must open, the arm go home, and the crate count only
    where physics left it. It once stayed welded above the tray after a failed carry, counted, with
    full reward."""
    _, seen = _noise(ex.scene)
    plan = robot_plan(ex.scene, (90, 0), seen)
    first_place = next(p for p in plan.primitives if p.kind == "place")
    carry_away = Primitive("place", (MoveArm((1.0, 0.0, 0.15), None, "carry"), *first_place.steps[1:]),
                           item=first_place.item, container="paperclip")
    result = ex.run(Plan("robot", (plan.primitives[0], carry_away)))
    assert result.status == "dropped" and f"{first_place.item} moved" in result.detail
    assert not ex.carried and not ex.scene.data.eq_active.any()
    assert np.all(ex.scene.data.qpos[ex.scene.finger_qpos_adr] < 0.4)  # the fingers opened
    where = placements(ex.scene)[first_place.item]
    assert where.reason != HELD
    assert tray_counts(ex.scene)["paperclips"] == (50 if where.container == "paperclip" else 0)


def test_a_settle_that_times_out_names_the_body_still_moving():
    config = _config()
    config["physics"]["sleep"] = False  # a sleeping body ignores the kick below
    config["executor"]["max_settle_time"] = 0.4
    ex = Executor(build_office_scene(config))
    model, data = ex.scene.model, ex.scene.data
    crate = model.body("staple_crate_50/").id
    data.qvel[model.jnt_dofadr[model.body_jntadr[crate]] + 2] = 2.5  # tossed up: in the air for 0.5 s
    result = ex.run(Plan("robot", (Primitive("settle", (Settle(),)),)))
    assert result.status == "timeout" and "(fastest: staple_crate_50, " in result.detail


def test_grasping_air_is_a_missed_pick(ex):
    plan = Plan("robot", (Primitive("pick", (Grasp("arm", "staple_crate_50"),), item="staple_crate_50"),))
    result = ex.run(plan)
    assert result.status == "missed" and result.failed_primitive == 0
    assert result.outcomes[0].success is False
    # After the failure the fingers opened and the arm went home.
    assert np.all(ex.scene.data.qpos[ex.scene.finger_qpos_adr] < 0.4)


def test_unreachable_target_times_out(ex):
    plan = Plan("robot", (Primitive("move", (MoveArm((2.0, 0.0, 0.1)),)),))
    result = ex.run(plan)
    assert result.status == "timeout"
    assert "did not reach" in result.detail


def test_blow_up_is_unstable(ex):
    # Twice: MuJoCo resets mjData on a blow-up (its warning count ends at 1 each time), so the
    # second one must be caught too.
    for _ in range(2):
        ex.scene.data.qvel[ex.scene.items[0].dof_adr] = 1e11
        result = ex.run(Plan("robot", (Primitive("settle", (Settle(),)),)))
        assert result.status == "unstable"


def test_impossible_actions_are_refused(ex):
    hand, seen = _noise(ex.scene)
    with pytest.raises(PlanError):
        robot_plan(ex.scene, (30, 60), seen)
    with pytest.raises(PlanError):
        human_plan(ex.scene, (3, 0), hand)


def test_held_item_counts_nowhere_and_a_moved_tray_is_read_where_it_is(ex):
    scene = ex.scene
    _, seen = _noise(scene)
    # Stop a carry over the tray, crate still in the fingers: it is over the tray, but held.
    plan = robot_plan(scene, (90, 0), seen)
    first_place = next(p for p in plan.primitives if p.kind == "place")
    hold = Primitive("place", first_place.steps[:2], item=first_place.item, container="paperclip")
    ex.run(Plan("robot", (plan.primitives[0], hold)))
    assert placements(scene)["paperclip_crate_50"].reason == HELD
    assert tray_counts(scene)["paperclips"] == 0
    ex.reset()
    # Slide the paperclip tray 12 cm after the build: its region moves with it.
    tray = scene.model.body("paperclip_tray").id
    adr = scene.model.jnt_qposadr[scene.model.body_jntadr[tray]]
    scene.data.qpos[adr] += 0.12
    hand, seen = _noise(scene)
    assert ex.run(human_plan(scene, (2, 0), hand)).status == "ok"
    assert tray_counts(scene) == {"paperclips": 2, "staples": 0}


@pytest.mark.parametrize("items", [{"friction": 0.02}, {"mass_scale": 1000.0}])
def test_impossible_physics_fails_honestly(items):
    ex = Executor(build_office_scene(_config(**items)))
    _, seen = _noise(ex.scene)
    result = ex.run(robot_plan(ex.scene, (90, 0), seen))
    assert result.status in ("missed", "dropped")
    assert not any(o.success for o in result.outcomes if o.kind == "pick")
    assert tray_counts(ex.scene) == {"paperclips": 0, "staples": 0}  # what physics left
    # The fingers closed on the crate before it slipped: its carry is counted, and is a count of
    # finger geoms (a missed pick once reported the sentinel 1073741824).
    assert result.carry_contacts and all(0 <= c <= 6 for c in result.carry_contacts.values())


def test_carry_contacts_count_the_whole_carry_from_the_grip_closing():
    """Right after the grip closes a finger can lose contact for a control update or two (seed 1,
    nominal: the second crate is touched by one finger geom during its lift). carry_contacts is the
    fewest over the whole carry, the lift included; it once counted the place phase only."""
    scene = build_office_scene(_config("nominal"), 1)
    seen = {}

    def observe(executor):
        held = executor.carried.get("arm")
        if held is not None:
            seen.setdefault(held.item.name, []).append((executor.phase, executor._finger_contacts(held.item)))

    ex = Executor(scene, observer=observe)
    _, perception = _noise(scene, 1)
    result = ex.run(robot_plan(scene, (90, 0), perception))
    assert result.status == "ok", result.detail
    assert set(result.carry_contacts) == set(seen)
    least = {name: min(c for _, c in log) for name, log in seen.items()}
    assert all(result.carry_contacts[name] <= least[name] for name in seen)
    dipped = [name for name, log in seen.items() if min(c for phase, c in log if phase == "pick") < 2]
    assert dipped, "no lift in this run loses a finger contact: the test no longer exercises the lift"
    assert all(result.carry_contacts[name] == least[name] for name in dipped)


def test_recorder_frames_match_physics(ex):
    recorder = FrameRecorder(ex.scene, every=7)
    recorder.record()
    hand, _ = _noise(ex.scene)
    result = ex.run(human_plan(ex.scene, (1, 1), hand), recorder)
    frames = recorder.arrays()
    n = len(frames["time"])
    assert n == 1 + result.steps // 7
    nbody = ex.scene.model.nbody
    assert frames["xpos"].shape == (n, nbody, 3) and frames["xquat"].shape == (n, nbody, 4)
    assert frames["hand"].shape == (n, 3) and frames["ee"].shape == (n, 3)
    assert np.all(np.diff(frames["time"]) > 0)
    assert raw_steps_per_second(ex.scene, steps=200) > 0


def _episode_qpos(seed, level):
    scene = build_office_scene(_config(level), seed)
    ex = Executor(scene)
    hand, seen = _noise(scene, seed)
    statuses = [ex.run(human_plan(scene, (1, 1), hand)).status, ex.run(robot_plan(scene, (50, 50), seen)).status]
    return statuses, scene.data.qpos.copy()


def test_same_seed_is_bit_identical_and_another_seed_is_other_physics():
    (s1, q1), (s2, q2), (_, q3) = _episode_qpos(3, "nominal"), _episode_qpos(3, "nominal"), _episode_qpos(4, "nominal")
    assert s1 == s2 == ["ok", "ok"]
    assert np.array_equal(q1, q2)
    assert not np.allclose(q1, q3)


def test_randomization_moves_items_and_trays_within_their_ranges():
    plain = build_office_scene(_config("none"), 0)
    hard = build_office_scene(_config("hard"), 0)
    ranges = Ranges.of(hard.config["randomization"])
    for item in plain.items:
        offset = hard.item_pos(hard.item(item.name))[:2] - plain.item_pos(item)[:2]
        assert np.all(np.abs(offset) <= ranges.item_xy + 0.005)
    draws = hard.extra.draws
    assert any(abs(d["dyaw"]) > 0.01 for d in draws["items"].values())
    assert any(abs(d["dx"]) > 0.001 for d in draws["trays"].values())
    assert all(d["dx"] == 0 and d["dyaw"] == 0 for d in plain.extra.draws["items"].values())


def _awake_office():
    """An office scene with island sleeping off, so bodies the tests set in motion are integrated."""
    config = _config()
    config["physics"]["sleep"] = False
    return Executor(build_office_scene(config))


def _set_body(scene, body: str, pos, quat=(1.0, 0.0, 0.0, 0.0)) -> None:
    model, data = scene.model, scene.data
    joint = model.body_jntadr[model.body(body).id]
    qadr, vadr = model.jnt_qposadr[joint], model.jnt_dofadr[joint]
    data.qpos[qadr : qadr + 7] = [*pos, *quat]
    data.qvel[vadr : vadr + 6] = 0.0
    mujoco.mj_forward(model, data)


def test_a_crate_that_has_just_begun_to_tip_off_a_rim_is_not_at_rest():
    """A crate set on the tray's outer wall with its centre of mass 2 mm inside it tips into the tray.
    16 ms in it barely moves (the read-back once counted it then, from its speed at that instant);
    watched over the rest window it is moving. Once settled it counts where it came to rest."""
    ex = _awake_office()
    scene = ex.scene
    tray = scene.containers["paperclip"]
    wall_top = 0.036
    rim = tray.to_world(scene.data, (0.148, 0.0))
    _set_body(scene, "paperclip_crate_50/", (rim[0], rim[1], wall_top + 0.02 + 1e-4))
    mujoco.mj_step(scene.model, scene.data, nstep=4)  # 16 ms
    assert placements(scene)["paperclip_crate_50"].reason == "moving"
    result = ex.run(Plan("robot", (Primitive("settle", (Settle(),)),)))
    assert result.status == "misplaced" and "moved from no container to paperclip" in result.detail
    assert placements(scene)["paperclip_crate_50"].container == "paperclip"


def test_a_tray_lying_upside_down_on_a_crate_holds_nothing():
    ex = _awake_office()
    scene = ex.scene
    centre = scene.containers["paperclip"].to_world(scene.data, (0.0, 0.0))
    _set_body(scene, "paperclip_crate_50/", (centre[0], centre[1], 0.02))
    # Turned over about x, its floor's (now downward) face resting on the crate's top.
    _set_body(scene, "paperclip_tray", (centre[0], centre[1], 0.04 + 0.005 + 1e-4), (0.0, 1.0, 0.0, 0.0))
    ex.run(Plan("robot", (Primitive("settle", (Settle(),)),)))
    assert placements(scene)["paperclip_crate_50"].container is None
    assert tray_counts(scene)["paperclips"] == 0
    floor = scene.containers["paperclip"].floor_geom
    assert scene.data.geom_xmat[floor].reshape(3, 3)[2, 2] < -0.9  # it still lies upside down


def test_a_settle_judges_displacement_not_a_sampled_speed():
    """Kicked every control update, a crate on the table reads 0.039 rad/s at every update (a rate
    that once kept settles going, judged against the 0.02 m/s speed limit, till they timed out) but
    friction stops each kick within a step: it turns microradians. It is at rest, and the settle ends
    after its minimum time."""
    ex = _awake_office()
    scene = ex.scene
    crate = scene.item("staple_crate_50")

    def kick(executor):
        scene.data.qvel[crate.dof_adr + 5] = 0.039

    ex.observer = kick
    yaw0 = scene.item_yaw(crate)
    result = ex.run(Plan("robot", (Primitive("settle", (Settle(),)),)))
    assert result.status == "ok", result.detail
    assert result.sim_seconds < 0.5
    assert abs(scene.item_yaw(crate) - yaw0) < 1e-3


def test_the_rest_rule_measures_turns_and_moves_and_calls_045_rad_s_moving():
    from cirl_mujoco.sim.rest import Poses, RestRule, rates

    angle = 0.045  # 0.45 rad/s over 0.1 s
    q = [np.cos(angle / 2), 0.0, 0.0, np.sin(angle / 2)]
    before = Poses(0.0, np.zeros((2, 3)), np.array([[1.0, 0, 0, 0], [1.0, 0, 0, 0]]))
    after = Poses(0.1, np.array([[0.0, 0.0, 0.0], [0.0005, 0.0, 0.0]]), np.array([q, [1.0, 0, 0, 0]]))
    linear, angular = rates(before, after)
    assert np.allclose(linear, [0.0, 0.005]) and np.allclose(angular, [0.45, 0.0])
    rule = RestRule.of(default_scene_config())
    assert rule.window >= 0.1
    assert rule.resting(before, after).tolist() == [False, True]


def test_the_rounds_scene_stocks_a_third_token_apart_from_the_others_and_on_its_pad():
    """Three rounds need three tokens a kind: each new token goes outward from the outermost one
    (a third token once landed on the first), and the visual stock pad stretches under all three."""
    scene = build_office_scene(default_scene_config(), seed=0, tokens_per_kind=3)
    for kind in ("paperclip", "staple"):
        tokens = [it for it in scene.items if it.owner == "human" and it.kind == kind]
        xy = np.array([scene.item_pos(it)[:2] for it in tokens])
        assert len(tokens) == 3
        gaps = [np.linalg.norm(a - b) for i, a in enumerate(xy) for b in xy[i + 1:]]
        assert min(gaps) > 0.1, (kind, xy)
        pad = scene.model.geom(f"human_{kind}_stock")
        assert np.all(np.abs(xy[:, 1] - pad.pos[1]) < pad.size[1]), (kind, xy, pad.pos, pad.size)
    paper = build_office_scene(default_scene_config(), seed=0)
    assert paper.model.geom("human_paperclip_stock").size[1] == pytest.approx(0.10)  # the paper's pad as drawn
