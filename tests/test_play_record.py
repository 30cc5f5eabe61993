"""The play record (play/record.py, docs/play-format.md): what run and evaluate write, and a reader
that refuses a malformed line naming the file and the line."""

import json

import pytest
from cli_errors import one_line_error

from cirl_mujoco import cli
from cirl_mujoco.domains import registry
from cirl_mujoco.play.record import FORMAT, VERSION, PlayRecordError, read_play, spec_hash

WALL = ("started_at", "wall_seconds")  # the only fields that differ between two plays of one seed


def _evaluate(tmp_path, name, *extra):
    play = tmp_path / f"{name}.jsonl"
    argv = ["evaluate", "chef-world-shared", "--robot", "bayes", "--human", "softmax", "--beta", "3", "--episodes", "4",
            "--abstract", "--out", str(tmp_path / name), "--json", str(tmp_path / f"{name}.json"),
            "--record-play", str(play), *extra]
    assert cli.main(argv) == 0
    return [r for _, r in read_play(play)], json.loads((tmp_path / f"{name}.json").read_text())


def _without_wall(record):
    return {**{k: v for k, v in record.items() if k not in WALL},
            "steps": [{k: v for k, v in s.items() if k != "wall"} for s in record["steps"]]}


def test_evaluate_writes_one_valid_line_per_episode_matching_its_rows(tmp_path, capsys):
    records, result = _evaluate(tmp_path, "a", "--participant", "alice")
    capsys.readouterr()
    game = registry.load("chef-world-shared").game
    assert [r["seed"] for r in records] == [e["seed"] for e in result["episodes"]] == [0, 1, 2, 3]
    for record, row in zip(records, result["episodes"], strict=True):
        assert record["format"] == FORMAT and record["version"] == VERSION
        assert record["participant"] == "alice" and record["human"] == "softmax" and record["beta"] == 3.0
        assert record["split"] == "test" and record["sealed"] is False and record["robot"] == "bayes"
        assert record["spec_hash"] == spec_hash(registry.load("chef-world-shared").config)
        assert record["theta"] == row["theta"] == record["theta_index"]
        assert record["return"] == pytest.approx(row["return"])
        steps = record["steps"]
        assert len(steps) <= game.horizon
        assert sum(s["reward"] * game.discount**s["t"] for s in steps) == pytest.approx(record["return"])
        for before, after in zip(steps, steps[1:], strict=False):  # each observation is built from the step before it
            assert after["observation"]["human_action"] == before["observed_human_action"]
            assert after["observation"]["robot_action"] == before["robot_action"]
            assert game.transition[before["observation"]["state"], before["human_action"],
                                   before["robot_action"], after["observation"]["state"]] > 0
            assert after["wall"] >= before["wall"]
        for step in steps:
            assert game.state_names[step["observation"]["state"]] == step["observation"]["state_name"]
            assert [s["actor"] for s in step["statuses"]] == ["human", "robot"]
            assert step["statuses"][0]["action"] == step["executed_human_action"]
            assert step["belief"] is not None and sum(step["belief"]) == pytest.approx(1.0)
    assert "play" not in result["episodes"][0]  # the results stay what they were


def test_same_seed_same_record_but_its_wall_clock(tmp_path, capsys):
    first, _ = _evaluate(tmp_path, "a")
    second, _ = _evaluate(tmp_path, "b")
    capsys.readouterr()
    assert first[0]["participant"] == "model:softmax@beta=3.0"
    assert [_without_wall(r) for r in first] == [_without_wall(r) for r in second]
    assert any(a["started_at"] != b["started_at"] for a, b in zip(first, second, strict=True))


def test_population_records_name_the_member_drawn(tmp_path, capsys):
    play = tmp_path / "pop.jsonl"
    assert cli.main(["evaluate", "chef-world-shared", "--robot", "irl", "--human", "population", "--episodes", "6",
                     "--abstract", "--out", str(tmp_path / "pop"), "--record-play", str(play)]) == 0
    capsys.readouterr()
    rows = json.loads((tmp_path / "pop" / "evaluate.json").read_text())["episodes"]
    records = [r for _, r in read_play(play)]
    assert [r["member"] for r in records] == [row["member"] for row in rows]
    assert all(r["participant"] == f"model:{r['member']}" for r in records)


def test_run_records_a_physical_episode(tmp_path, capsys):
    play = tmp_path / "run.jsonl"
    assert cli.main(["run", "office-supplies", "--theta", "0.3", "--human", "softmax", "--beta", "2",
                     "--record-play", str(play), "--participant", "carol"]) == 0
    assert "play record:" in capsys.readouterr().out
    (_, record), = read_play(play)
    assert record["physics"] is True and record["participant"] == "carol" and record["theta"] == 0.3
    assert record["theta_index"] == 300
    statuses = [s for step in record["steps"] for s in step["statuses"]]
    assert statuses and all(s["physics_steps"] > 0 for s in statuses)
    times = [s["sim_time"] for s in statuses]
    assert times == sorted(times) and times[-1] > 0


def test_bad_play_options_are_one_line_and_leave_nothing(tmp_path, capsys):
    play = tmp_path / "p.jsonl"
    one_line_error(capsys, ["run", "office-supplies", "--participant", "x"], "give --record-play FILE too")
    one_line_error(capsys, ["evaluate", "chef-world-shared", "--robot", "irl", "--abstract", "--episodes", "1",
                             "--record-play", str(play), "--participant", "a\nb"], "--participant must be")
    one_line_error(capsys, ["evaluate", "chef-world-shared", "--robot", "irl", "--abstract", "--episodes", "1",
                             "--record-play", str(tmp_path)], "is a directory")
    one_line_error(capsys, ["evaluate", "chef-world-shared", "--robot", "nosuch", "--abstract", "--episodes", "1",
                             "--out", str(tmp_path / "o"), "--record-play", str(play)], "unknown robot")
    assert not play.exists()


@pytest.fixture(scope="module")
def good_line(tmp_path_factory):
    folder = tmp_path_factory.mktemp("play")
    play = folder / "p.jsonl"
    assert cli.main(["evaluate", "chef-world-shared", "--robot", "irl", "--abstract", "--episodes", "1",
                     "--out", str(folder / "o"), "--record-play", str(play)]) == 0
    return json.loads(play.read_text().splitlines()[0])


def _broken(record, path, value):
    record = json.loads(json.dumps(record))
    *parents, last = path
    target = record
    for key in parents:
        target = target[key]
    if value is KeyError:
        del target[last]
    else:
        target[last] = value
    return json.dumps(record)


@pytest.mark.parametrize("path, value, message", [
    (("version",), 2, "format version 2 is not one this reader reads (1)"),
    (("format",), "other", "'format' is 'other'"),
    (("participant",), KeyError, "missing field participant"),
    (("extra",), 1, "unknown field extra"),
    (("seed",), -1, "'seed' must be an integer ≥ 0"),
    (("split",), "dev", "'split' must be train, validation or test"),
    (("steps",), [], "'steps' must be a non-empty list"),
    (("steps", 0, "t"), 5, "step 0: 't' is 5, not 0"),
    (("steps", 0, "human_action"), 9, "step 0: 'human_action' is 9, past the game's 5 actions"),
    (("steps", 0, "robot_action"), True, "step 0: 'robot_action' must be an integer ≥ 0"),
    (("steps", 0, "reward"), "1", "step 0: 'reward' must be a finite number"),
    (("theta_index",), None, "'theta_index' is null"),
])
def test_reader_refuses_a_malformed_line_naming_file_and_line(tmp_path, good_line, path, value, message):
    play = tmp_path / "bad.jsonl"
    good = json.dumps(good_line)
    play.write_text("\n".join([good, good, _broken(good_line, path, value), good]) + "\n")
    with pytest.raises(PlayRecordError) as err:
        read_play([play])
    assert str(err.value).startswith(f"{play}:3: ") and message in str(err.value), str(err.value)


@pytest.mark.parametrize("content, message", [
    (b"{not json\n", ":1: not JSON"),
    (b'{"a": NaN}\n', ":1: NaN is not a number"),
    (b"\xff\xfe\n", ":1: not UTF-8"),
    (b"[1, 2]\n", ":1: not a JSON object but list"),
    (b"\n", ":1: not JSON"),
])
def test_reader_refuses_lines_that_are_not_records(tmp_path, content, message):
    play = tmp_path / "bad.jsonl"
    play.write_bytes(content)
    with pytest.raises(PlayRecordError, match=message):
        read_play(play)


def test_reader_reads_good_files_in_order(tmp_path, good_line):
    a, b = tmp_path / "a.jsonl", tmp_path / "b.jsonl"
    a.write_text(json.dumps(good_line) + "\n" + json.dumps({**good_line, "participant": "second"}))  # no final newline
    b.write_text("")
    assert [(where, r["participant"]) for where, r in read_play([a, b])] == [
        (f"{a}:1", good_line["participant"]), (f"{a}:2", "second")]
    with pytest.raises(PlayRecordError, match="cannot read play file"):
        read_play([tmp_path / "missing.jsonl"])
