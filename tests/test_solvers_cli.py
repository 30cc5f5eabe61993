"""`cirl-mujoco solve`: its JSON, its errors, and that a failed run leaves no file behind."""

import json

import pytest

from cirl_mujoco.cli import main


def test_solve_writes_the_result_json(tmp_path, capsys):
    path = tmp_path / "res" / "solve.json"
    assert main(["solve", "chef-world-small", "--solver", "naive", "--json", str(path)]) == 0
    result = json.loads(path.read_text())
    assert result["value"] == pytest.approx(0.95)
    assert result["game"] == {"states": 11, "theta": 2, "horizon": 4}
    assert result["seconds"] == result["stats"]["seconds"] > 0
    assert result["stats"]["coordinator_actions"] == 27
    assert "chef-world-small-v1: naive (rational) value 0.95" in capsys.readouterr().out


def test_solve_point_based_boltzmann_and_out_dir(tmp_path):
    assert (
        main(
            [
                "solve",
                "chef-world-small",
                "--solver",
                "point-based",
                "--points",
                "10",
                "--horizon",
                "2",
                "--out",
                str(tmp_path),
            ]
        )
        == 0
    )
    result = json.loads((tmp_path / "chef-world-small-v1-solve.json").read_text())
    assert result["game"]["horizon"] == 2
    assert result["stats"]["belief_points"] == 10
    assert result["stats"]["gap"] >= 0
    assert result["config"]["game"]["recipes"] == [[1, 1], [2, 0]]
    assert "numpy" in result["versions"]
    path = tmp_path / "b.json"
    assert (
        main(["solve", "chef-world-small", "--human", "boltzmann", "--beta", "0", "--json", str(path)]) == 0
    )
    assert json.loads(path.read_text())["stats"]["beta"] == 0.0


@pytest.mark.parametrize(
    "args, message",
    [
        (["--solver", "exact"], "unknown solver 'exact'"),
        (["--human", "boltzmann", "--beta", "-1"], "beta must be a finite number ≥ 0"),
        (["--horizon", "0"], "horizon must be an integer ≥ 1"),
        (["--solver", "naive", "--max-actions", "10"], "over max_actions=10"),
        (["--points", "4"], "unknown option"),
    ],
)
def test_solve_errors_are_one_line_and_write_nothing(tmp_path, capsys, args, message):
    path = tmp_path / "solve.json"
    assert main(["solve", "chef-world-small", *args, "--json", str(path)]) == 2
    err = capsys.readouterr().err.strip()
    assert message in err and len(err.splitlines()) == 1
    assert not path.exists() and list(tmp_path.iterdir()) == []


def test_unknown_task_is_a_clear_error(capsys):
    assert main(["solve", "no-such-task"]) == 2
    assert "unknown task 'no-such-task'" in capsys.readouterr().err


def test_a_task_without_a_finite_cirl_game_is_a_clear_error(tmp_path, capsys):
    path = tmp_path / "solve.json"
    assert main(["solve", "goal-reaching", "--json", str(path)]) == 2
    err = capsys.readouterr().err.strip()
    assert "has no finite CIRL game to solve" in err and len(err.splitlines()) == 1
    assert list(tmp_path.iterdir()) == []


def test_an_unwritable_output_path_is_one_line(tmp_path, capsys):
    blocker = tmp_path / "file"
    blocker.write_text("")
    assert main(["solve", "chef-world-small", "--json", str(blocker / "solve.json")]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("cirl-mujoco: error: cannot write") and len(err.splitlines()) == 1
    assert list(tmp_path.iterdir()) == [blocker]
