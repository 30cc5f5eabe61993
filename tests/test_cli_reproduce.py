"""`cirl-mujoco reproduce office-supplies` and `list`: the JSON contracts of the issue."""

import json

import pytest

from cirl_mujoco import cli


def test_reproduce_office_supplies_json(tmp_path, capsys):
    out = tmp_path / "office.json"
    assert cli.main(["reproduce", "office-supplies", "--json", str(out)]) == 0
    table = capsys.readouterr().out
    assert "br(br(π_E))" in table and "0.445652" in table
    r = json.loads(out.read_text())
    assert r["robot_response_to_expert"] == {"0,2": [0, 90], "1,1": [50, 50], "2,0": [90, 0]}
    rows = r["human_response_to_that_robot"]
    assert [row["action"] for row in rows] == [[0, 2], [1, 1], [2, 0]]
    assert [row["theta_from"] for row in rows] == pytest.approx([0.0, 41 / 92, 51 / 92], abs=1e-12)
    assert [row["theta_to"] for row in rows] == pytest.approx([41 / 92, 51 / 92, 1.0], abs=1e-12)
    assert r["differs_from_expert"] is True
    ex = r["deployment_example"]
    assert ex["observed"] == [0, 2] and ex["robot_action"] == [0, 90]
    # Uniform posterior on the grid points below 1/3: mean of 0, 0.001, ..., 0.333.
    assert ex["posterior_mean"] == pytest.approx(0.333 / 2, abs=1e-12)
    assert r["theta_resolution"] == 1001


def test_coarse_resolution_changes_the_grid_mean_not_the_switching_points(tmp_path):
    out = tmp_path / "office.json"
    assert cli.main(["reproduce", "office-supplies", "--resolution", "101", "--json", str(out)]) == 0
    r = json.loads(out.read_text())
    assert r["human_response_to_that_robot"][0]["theta_to"] == pytest.approx(41 / 92, abs=1e-12)
    assert r["deployment_example"]["posterior_mean"] == pytest.approx(0.33 / 2, abs=1e-12)


def test_list_finds_every_spec(tmp_path, capsys):
    out = tmp_path / "tasks.json"
    assert cli.main(["list", "--json", str(out)]) == 0
    names = {row["name"] for row in json.loads(out.read_text())["tasks"]}
    assert "office-supplies-v1" in names
    assert "office-supplies-v1" in capsys.readouterr().out
