"""The physical office-supply task end to end: episodes, .rrd contents, determinism, bad input."""

import json

import pytest

import cirl_mujoco
from cirl_mujoco import cli
from cirl_mujoco.viz.rerun import entity_paths

EXPECTED_ENTITIES = {
    "/belief/before",
    "/belief/after",
    "/belief/mean",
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
    "human, theta, expected_h, expected_r",
    [
        ("expert", 0.49, [0, 2], [0, 90]),  # π_E below 1/2; IRL's reply to (0,2) is (0,90)
        ("best-response", 0.49, [1, 1], [50, 50]),  # br(br(π_E)) teaches by playing (1,1) on (41/92, 51/92)
    ],
)
def test_episode_counts_come_from_physics_and_match_actions(task, tmp_path, human, theta, expected_h, expected_r):
    rrd, out = tmp_path / "ep.rrd", tmp_path / "ep.json"
    result = task.run_episode(rrd=rrd, json_path=out, theta=theta, human=human)
    assert [s["status"] for s in result["statuses"]] == ["ok", "ok"]
    assert result["human_action"] == expected_h and result["robot_action"] == expected_r
    assert result["counts"] == {"paperclips": expected_h[0] + expected_r[0], "staples": expected_h[1] + expected_r[1]}
    p, q = result["counts"]["paperclips"], result["counts"]["staples"]
    assert result["reward"] == pytest.approx(theta * p + (1 - theta) * q)
    assert result["belief"]["mean_before"] == pytest.approx(0.5)
    assert result["sim_seconds"] > 1.0 and result["steps_per_second"] > 0
    assert json.loads(out.read_text())["counts"] == result["counts"]
    assert EXPECTED_ENTITIES <= entity_paths(rrd)
    assert not list(tmp_path.glob("*.partial"))


def test_irl_belief_moves_towards_observation(task):
    result = task.run_episode(theta=0.9, human="expert")
    assert result["human_action"] == [2, 0] and result["robot_action"] == [90, 0]
    assert result["belief"]["mean_after"] == pytest.approx(0.75, abs=1e-3)  # uniform on (0.5, 1]


def _without_wall_clock(result):
    return {k: v for k, v in result.items() if k not in ("wall_seconds", "steps_per_second")}


def test_same_seed_same_json(tmp_path):
    runs = []
    for i in range(2):
        path = tmp_path / f"run{i}.json"
        assert cli.main(["run", "office-supplies", "--theta", "0.3", "--seed", "7", "--json", str(path)]) == 0
        runs.append(_without_wall_clock(json.loads(path.read_text())))
    assert runs[0] == runs[1]


@pytest.mark.parametrize(
    "argv, message",
    [
        (["run", "no-such-task"], "unknown task 'no-such-task'"),
        (["run", "office-supplies", "--theta", "1.2"], "'theta' must lie in [0, 1]"),
        (["run", "office-supplies", "--theta", "-0.1"], "'theta' must lie in [0, 1]"),
        (["run", "office-supplies", "--human", "oracle"], "'human' must be one of"),
        (["run", "office-supplies", "--robot", "psychic"], "'robot' must be one of"),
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
