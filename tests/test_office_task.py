"""The physical office-supply task end to end: episodes, .rrd contents, determinism, bad input."""

import json

import pytest
from physics_invariants import GraspInvariants
from volatile import EPISODE_WALL_CLOCK, comparable

import cirl_mujoco
from cirl_mujoco import cli
from cirl_mujoco.viz.rerun import entity_paths

EXPECTED_ENTITIES = {
    "/counts/paperclips",
    "/counts/staples",
    "/decisions",
    "/paths/human_hand",
    "/paths/robot_end_effector",
    "/scene/bodies/hand_proxy",
    "/scene/bodies/jaco_arm",
    "/scene/bodies/paperclip_tray",
    "/scene/bodies/staple_crate_50",
}


@pytest.fixture(scope="module")
def task():
    return cirl_mujoco.load("office-supplies", seed=0)


@pytest.mark.parametrize(
    "human, robot, theta, expected_h, expected_r",
    [
        ("expert", "irl", 0.49, "0,2", "0,90"),  # π_E below 1/2; IRL's reply to (0,2) is (0,90)
        ("best-response", "irl", 0.49, "1,1", "50,50"),  # br(br(π_E)) teaches with (1,1) on (41/92, 51/92)
        ("expert", "oracle", 0.9, "2,0", "90,0"),
    ],
)
def test_episode_counts_come_from_physics(task, tmp_path, human, robot, theta, expected_h, expected_r):
    rrd, out = tmp_path / "ep.rrd", tmp_path / "ep.json"
    invariants = GraspInvariants()
    result = task.run_episode(rrd=rrd, json_path=out, theta=theta, human=human, robot=robot, observer=invariants)
    assert [s["status"] for s in result["statuses"]] == ["ok", "ok"], result["statuses"]
    assert [s["human"] for s in result["steps"]][:1] == [expected_h]
    assert result["steps"][1]["robot"] == expected_r and result["steps"][1]["observed_human"] is None
    assert result["steps"][0]["human"] == result["steps"][1]["state"][1:]  # R acted in the state physics showed
    h, r = (tuple(map(int, a.split(","))) for a in (expected_h, expected_r))
    assert result["counts"] == {"paperclips": h[0] + r[0], "staples": h[1] + r[1]}
    p, q = result["counts"]["paperclips"], result["counts"]["staples"]
    assert result["return"] == pytest.approx(theta * p + (1 - theta) * q)
    # Physics as the issue asks: the crates rode in the fingers, nothing welded to the arm.
    assert invariants.active_arm_equalities == 0 and invariants.ticks > 100
    assert len(invariants.carry_ticks) == 2 and all(n > 10 for n in invariants.carry_ticks.values())
    assert min(invariants.fewest_fingers.values()) >= 2
    assert result["max_deviation_m"] < 0.01
    assert all(p["success"] for p in result["primitives"])
    assert json.loads(out.read_text())["counts"] == result["counts"]
    paths = entity_paths(rrd)
    assert EXPECTED_ENTITIES <= paths
    # The oracle holds no belief; a learning robot's is logged at each decision.
    assert ({"/belief/current", "/belief/mean"} <= paths) == (robot != "oracle")
    assert not list(tmp_path.glob("*.partial"))


def test_irl_belief_moves_towards_the_observation(task):
    result = task.run_episode(theta=0.9, human="expert", robot="irl")
    assert result["steps"][1]["robot"] == "90,0"
    before, after = result["beliefs"]
    theta = task.game.theta_values
    assert sum(p * t for p, t in zip(before, theta, strict=True)) == pytest.approx(0.5)
    # uniform on (0.5, 1] but for the execution-noise floor ε/|A_H| everywhere
    mean = sum(p * t for p, t in zip(after, theta, strict=True))
    assert 0.70 < mean < 0.75


def test_abstract_and_physical_episodes_agree_when_physics_succeeds(task):
    physical = task.run_episode(theta=0.49, human="best-response", robot="aware")
    abstract = task.run_episode(theta=0.49, human="best-response", robot="aware", physics=False)
    assert all(s["status"] == "ok" for s in physical["statuses"])
    assert physical["counts"] == abstract["counts"] and physical["return"] == pytest.approx(abstract["return"])


def test_same_seed_same_json_and_another_seed_other_physics(tmp_path):
    runs = []
    for i, seed in enumerate((7, 7, 8)):
        path = tmp_path / f"run{i}.json"
        assert cli.main(["run", "office-supplies", "--theta", "0.3", "--seed", str(seed), "--json", str(path)]) == 0
        runs.append(comparable(json.loads(path.read_text()), EPISODE_WALL_CLOCK))
    assert runs[0] == runs[1]
    assert runs[0]["randomization"] != runs[2]["randomization"]
    assert runs[0]["sim_seconds"] != runs[2]["sim_seconds"]


@pytest.mark.parametrize("override", ["scene.items.friction=0.02", "scene.items.mass_scale=1000"])
def test_impossible_physics_fails_honestly_and_is_recorded(tmp_path, override):
    out = tmp_path / "r.json"
    assert cli.main(["run", "office-supplies", "--theta", "0.9", "--set", override, "--json", str(out)]) == 0
    result = json.loads(out.read_text())
    robot = [s for s in result["statuses"] if s["actor"] == "robot"]
    assert robot and robot[0]["status"] in ("missed", "dropped")
    assert not any(p["success"] for p in result["primitives"] if p["kind"] == "pick" and p["actor"] == "robot")
    assert result["counts"]["paperclips"] == 2 and result["return"] == pytest.approx(0.9 * 2)
    key, value = override.split("=")
    assert result["config"]["scene"]["items"][key.split(".")[-1]] == float(value)


@pytest.mark.parametrize(
    "argv, message",
    [
        (["run", "no-such-task"], "unknown task 'no-such-task'"),
        (["run", "office-supplies", "--theta", "1.2"], "'theta' must lie in [0, 1]"),
        (["run", "office-supplies", "--theta", "-0.1"], "'theta' must lie in [0, 1]"),
        (["run", "office-supplies", "--human", "psychic"], "unknown human model 'psychic'"),
        (["run", "office-supplies", "--robot", "psychic"], "unknown robot 'psychic'"),
        (["run", "office-supplies", "--robot", "no.such.module:Robot"], "robot 'no.such.module:Robot': cannot import"),
        (["run", "office-supplies", "--set", "scene.items.friction=-1"], "'scene.items.friction' must be in"),
        (["run", "office-supplies", "--set", "scene.randomization.level=chaos"], "level must be one of"),
        (["run", "office-supplies", "--set", "scene.physics.timestep=-0.1"], "'scene.physics.timestep'"),
        (["run", "office-supplies", "--set", "scene.objects=jelly"],
         "'scene.objects' must be one of boxes, mixed, mixed-tall, got 'jelly'"),
        (["reproduce", "office-supplies", "--resolution", "1"], "--resolution must be ≥ 2"),
        (["reproduce", "chess"], "unknown reproduction 'chess'"),
    ],
)
def test_bad_input_is_one_line_nonzero_and_writes_nothing(tmp_path, capsys, argv, message):
    out = tmp_path / "result.json"
    assert cli.main(argv + ["--json", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert message in err and len(err.splitlines()) == 1
    assert not out.exists() and not list(tmp_path.iterdir())


def test_missing_asset_is_reported_by_name(tmp_path, capsys, monkeypatch):
    import cirl_mujoco.paths as paths

    real = paths.data_dir
    empty_assets = tmp_path / "assets"
    empty_assets.mkdir()
    monkeypatch.setattr(paths, "data_dir", lambda name: empty_assets if name == "assets" else real(name))
    out = tmp_path / "out" / "result.json"
    assert cli.main(["run", "office-supplies", "--json", str(out), "--rrd", str(tmp_path / "out" / "x.rrd")]) == 2
    err = capsys.readouterr().err.strip()
    assert "missing asset: office/" in err and len(err.splitlines()) == 1
    assert not (tmp_path / "out").exists() or not list((tmp_path / "out").iterdir())


def test_spec_with_unknown_key_is_rejected_with_key_named():
    from cirl_mujoco.domains.registry import load_spec
    from cirl_mujoco.errors import SpecError

    with pytest.raises(SpecError, match="unknown key 'game.theta_resolutoin'"):
        load_spec("office-supplies", overrides={"game": {"theta_resolutoin": 11}})
    with pytest.raises(SpecError, match="'game.theta_resolution' must be ≥ 2"):
        load_spec("office-supplies", overrides={"game": {"theta_resolution": 1}})
    with pytest.raises(SpecError, match="'game.theta_resolution' must be of type int"):
        load_spec("office-supplies", overrides={"game": {"theta_resolution": "many"}})


def test_rrd_path_that_is_a_directory_is_one_line_and_writes_nothing(tmp_path, capsys):
    target = tmp_path / "taken"
    target.mkdir()
    out = tmp_path / "result.json"
    assert cli.main(["run", "office-supplies", "--rrd", str(target), "--json", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert "is a directory" in err and len(err.splitlines()) == 1
    assert sorted(p.name for p in tmp_path.iterdir()) == ["taken"] and not list(target.iterdir())


@pytest.mark.parametrize("flag", ["--json", "--rrd"])
def test_an_output_path_that_cannot_be_written_is_refused_before_any_work(tmp_path, capsys, flag):
    blocker = tmp_path / "a-file"
    blocker.write_text("")
    assert cli.main(["run", "office-supplies", flag, str(blocker / "x")]) == 2
    assert "is not a writable directory" in capsys.readouterr().err
    assert cli.main(["run", "office-supplies", flag, str(tmp_path)]) == 2
    assert "it is a directory" in capsys.readouterr().err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a-file"]


def test_results_and_recording_ids_record_the_options_as_run(task, tmp_path):
    from rerun.chunk import RrdReader

    ids = []
    for theta in (0.2, 0.8):
        rrd = tmp_path / f"t{theta}.rrd"
        episode = task.run_episode(rrd=rrd, theta=theta, robot="aware", human="best-response")["config"]["episode"]
        assert (episode["theta"], episode["robot"], episode["human"]) == (theta, "aware", "best-response")
        (recording,) = RrdReader(str(rrd)).recordings()
        ids.append(recording.recording_id)
    assert ids[0] != ids[1]  # two episodes that differ only in θ do not merge in the viewer


def test_the_rounds_office_in_physics_h_makes_three_items_and_r_reads_all_of_them(tmp_path):
    """office-supplies-rounds-v1: three H rounds of one token each, every one carried by the hand
    proxy into its tray, then R's crates; the counts are physics' own."""
    task = cirl_mujoco.load("office-supplies-rounds-v1", seed=3)
    invariants = GraspInvariants()
    result = task.run_episode(theta=0.8, human="softmax", beta=1.0, robot="irl", observer=invariants,
                              json_path=tmp_path / "ep.json")
    made = [tuple(map(int, s["human"].split(","))) for s in result["steps"][:3]]
    assert [s["status"] for s in result["statuses"]] == ["ok"] * 4, result["statuses"]
    # what physics showed of each of H's moves is the move (R saw all three), and nothing of R's round
    assert [s["observed_human"] for s in result["steps"]] == [s["human"] for s in result["steps"][:3]] + [None]
    h = [sum(units) for units in zip(*made, strict=True)]
    assert result["steps"][3]["state"] == f"H{h[0]},{h[1]}"  # R acted in the state physics read back
    r = tuple(map(int, result["steps"][3]["robot"].split(",")))
    assert result["counts"] == {"paperclips": h[0] + r[0], "staples": h[1] + r[1]}
    assert result["return"] == pytest.approx(0.8 * result["counts"]["paperclips"] + 0.2 * result["counts"]["staples"])
    assert invariants.active_arm_equalities == 0 and min(invariants.fewest_fingers.values()) >= 2
    scene = task.build_scene(3)
    assert sum(it.owner == "human" for it in scene.items) == 6  # three tokens of each kind in stock
    paper = cirl_mujoco.load("office-supplies").build_scene(3)
    assert sum(it.owner == "human" for it in paper.items) == 4  # the paper's scene is as it was


def test_the_rounds_office_game_is_the_paper_s_when_h_plays_one_round_of_two():
    from cirl_mujoco.domains.office.game import office_supply_game

    game = office_supply_game(101, human_rounds=3, items=1)
    assert game.horizon == 4 and game.num_human_actions == 2
    assert game.state_names[-5:] == ("H0,3", "H1,2", "H2,1", "H3,0", "sink")
    # (50,50) is R's best reply exactly where the posterior mean of θ lies in (0.444, 0.556)
    final = game.state_names.index("H2,1")
    rewards = game.reward[final, 0]  # [a_R, θ]
    theta = game.theta_values
    best = rewards.argmax(axis=0)
    assert set(best[(theta > 0.45) & (theta < 0.55)]) == {1} and set(best[theta > 0.56]) == {2}
    with pytest.raises(cirl_mujoco.errors.UserError, match="game.human_rounds × game.items"):
        cirl_mujoco.load("office-supplies-rounds", overrides={"game": {"human_rounds": 2, "items": 2}})


@pytest.mark.parametrize(
    "seed, theta, robot, classes",
    [
        (2, 0.9, "90,0", {"cylinder", "sphere"}),  # a 392 g cylinder and a 4.7 cm, 319 g sphere
        (7, 0.1, "0,90", {"box", "cylinder"}),  # a 4.8 x 3.3 x 5 cm box and a 6.3 cm tall cylinder
    ],
)
def test_a_mixed_object_episode_is_carried_by_contact_and_counted_from_physics(seed, theta, robot, classes):
    task = cirl_mujoco.load("office-supplies", seed=seed, overrides={"scene": {"objects": "mixed"}})
    invariants = GraspInvariants()
    result = task.run_episode(theta=theta, human="expert", robot="oracle", observer=invariants)
    drawn = result["randomization"]["draws"]["objects"]
    picked = [p["item"] for p in result["primitives"] if p["actor"] == "robot" and p["kind"] == "pick"]
    assert {drawn[name]["shape"] for name in picked} == classes
    assert [s["status"] for s in result["statuses"]] == ["ok", "ok"], result["statuses"]
    assert result["steps"][1]["robot"] == robot
    h = tuple(map(int, result["steps"][0]["human"].split(",")))
    r = tuple(map(int, robot.split(",")))
    assert result["counts"] == {"paperclips": h[0] + r[0], "staples": h[1] + r[1]}
    # Held by the fingers' contacts alone, whatever the shape.
    assert invariants.active_arm_equalities == 0
    assert set(invariants.carry_ticks) == set(picked) and all(n > 10 for n in invariants.carry_ticks.values())
    assert min(invariants.fewest_fingers.values()) >= 2
    assert all(p["success"] for p in result["primitives"]) and result["max_deviation_m"] < 0.01


def test_a_tall_box_is_taken_from_the_side_carried_by_contact_and_counted_from_physics():
    """scene.objects=mixed-tall, seed 2: R's (90,0) takes an 11.1 cm tall, 360 g box from the side
    (its tool tilted, turned in joint space: sim/side_grasp.py) and a 392 g cylinder from above."""
    task = cirl_mujoco.load("office-supplies", seed=2, overrides={"scene": {"objects": "mixed-tall"}})
    invariants = GraspInvariants()
    result = task.run_episode(theta=0.9, human="expert", robot="oracle", observer=invariants)
    drawn = result["randomization"]["draws"]["objects"]
    picks = [p for p in result["primitives"] if p["actor"] == "robot" and p["kind"] == "pick"]
    taken = {drawn[p["item"]].get("class", drawn[p["item"]]["shape"]): p.get("approach", "top") for p in picks}
    assert taken == {"tall box": "side", "cylinder": "top"}, taken
    tall = next(p["item"] for p in picks if p.get("approach") == "side")
    assert 2 * drawn[tall]["size"][2] > 0.096  # taller than the planner's side threshold
    assert [s["status"] for s in result["statuses"]] == ["ok", "ok"], result["statuses"]
    assert result["steps"][1]["robot"] == "90,0"
    h = tuple(map(int, result["steps"][0]["human"].split(",")))
    assert result["counts"] == {"paperclips": h[0] + 90, "staples": h[1]}
    # Held by the fingers' contacts alone, the side grasp's included, from the grip to the release.
    assert invariants.active_arm_equalities == 0
    assert set(invariants.carry_ticks) == {p["item"] for p in picks}
    assert all(n > 10 for n in invariants.carry_ticks.values())
    assert min(invariants.fewest_fingers.values()) >= 2 and result["carry_contacts"][tall] >= 2
    assert all(p["success"] for p in result["primitives"]) and result["max_deviation_m"] < 0.01


def test_the_v2_office_in_physics_h_passes_and_r_makes_a_set_from_the_added_crates(tmp_path):
    """office-supplies-rounds-v2 (the default leaderboard task): H makes a paperclip, a staple and
    nothing, each read back as made; R's (70,70) takes the 40 and the added 30 crate of each kind."""
    task = cirl_mujoco.load("office-supplies-rounds", seed=10)
    assert task.name == "office-supplies-rounds-v2"
    invariants = GraspInvariants()
    result = task.run_episode(theta=0.7, human="softmax", beta=1.0, robot="bayes", observer=invariants,
                              json_path=tmp_path / "ep.json")
    made = [s["human"] for s in result["steps"][:3]]
    assert sorted(made) == ["0,0", "0,1", "1,0"] and result["steps"][3]["robot"] == "70,70", result["steps"]
    assert [s["status"] for s in result["statuses"]] == ["ok"] * 4, result["statuses"]
    assert [s["observed_human"] for s in result["steps"]] == [*made, None]  # a pass is seen as a pass
    assert result["steps"][3]["state"] == "H1,1+1"  # a paperclip, a staple and a pass
    assert result["counts"] == {"paperclips": 71, "staples": 71}
    assert result["return"] == pytest.approx(0.7 * 71 + 0.3 * 71)
    assert invariants.active_arm_equalities == 0 and min(invariants.fewest_fingers.values()) >= 2
    crates = sorted((it.kind, it.units) for it in task.build_scene(10).items if it.owner == "robot")
    assert crates == [("paperclip", 30), ("paperclip", 40), ("paperclip", 50),
                      ("staple", 30), ("staple", 40), ("staple", 50)]


def test_the_v2_office_game_every_robot_set_is_best_somewhere_and_the_models_read_h_apart():
    """R's five sets split Θ into five bands (so R must read how far θ is from ½), and the same three
    moves, two paperclips and a staple, send irl (an expert never errs: θ > ½, mean 0.75) and bayes
    (a minority move says θ is near ½) to different sets."""
    from cirl_mujoco.agents.finite import bayes_robot, irl_robot
    from cirl_mujoco.agents.protocol import Observation, TaskInfo

    task = cirl_mujoco.load("office-supplies-rounds")
    game = task.game
    final = game.state_names.index("H2,1+0")
    best = game.reward[final, 0].argmax(axis=0)  # [θ]
    theta = game.theta_values
    names = [game.robot_action_names[a] for a in best]
    bands = [names[i] for i in range(len(names)) if i == 0 or names[i] != names[i - 1]]
    assert bands == ["0,90", "50,80", "70,70", "80,50", "90,0"]
    for lo, hi, name in ((0.17, 0.33, "50,80"), (0.34, 0.66, "70,70"), (0.67, 0.83, "80,50")):
        assert {names[i] for i in range(theta.size) if lo <= theta[i] <= hi} == {name}
    paperclip, staple = game.human_action_names.index("1,0"), game.human_action_names.index("0,1")
    replies = {}
    for robot_name, robot in (("irl", irl_robot()), ("bayes", bayes_robot())):
        robot.reset(TaskInfo(task.name, game, 0.005, 0, task.tie_preference))
        s, a_h, a_r = 0, None, None
        for t, move in enumerate((paperclip, paperclip, staple, None)):
            action = robot.act(Observation(t, s, a_h, a_r))
            if move is not None:
                s, a_h, a_r = int(game.transition[s, move, action].argmax()), move, action
        replies[robot_name] = game.robot_action_names[action]
    assert replies == {"irl": "80,50", "bayes": "70,70"}


def test_an_office_menu_the_crates_cannot_make_is_refused_naming_the_key():
    with pytest.raises(cirl_mujoco.errors.UserError, match="game.robot_actions.*crates"):
        cirl_mujoco.load("office-supplies-rounds", overrides={"game": {"robot_actions": [[1, 0], [3, 0], [7, 0]]}})
    with pytest.raises(cirl_mujoco.errors.UserError, match=r"game.robot_actions\) must be distinct"):
        cirl_mujoco.load("office-supplies-rounds", overrides={"game": {"robot_actions": [[0, 90], [0, 90]]}})
    from cirl_mujoco.domains.office.game import ROBOT_ACTIONS
    from cirl_mujoco.domains.office.scene import crate_stock, default_scene_config

    assert crate_stock(default_scene_config(), ROBOT_ACTIONS) == {"paperclip": [], "staple": []}
