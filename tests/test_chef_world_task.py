"""The physical ChefWorld episode: pot contents from physics, the solved return, the .rrd, bad input."""

import json

import numpy as np
import pytest

import cirl_mujoco
from cirl_mujoco import cli
from cirl_mujoco.viz.rerun import entity_paths


@pytest.fixture(scope="module")
def task():
    return cirl_mujoco.load("chef-world", seed=0)


def _executed_adds(result, n):
    """Pot contents implied by the executed actions (both players' adds), for comparison with physics."""
    counts = np.zeros(n, dtype=int)
    for step in result["steps"]:
        for action in (step["human"], step["robot"]):
            if action.startswith("add"):
                counts[int(action[3:])] += 1
    return counts


@pytest.mark.parametrize("recipe", [0, 2])
def test_rational_episode_in_the_kitchen(task, tmp_path, recipe):
    rrd = tmp_path / "chef.rrd"
    r = task.run_episode(rrd=rrd, recipe=recipe)
    assert all(s["status"] == "ok" for s in r["statuses"]) and r["stopped_early"] is None
    # What physics holds in the pot is what the players' executed adds say it should.
    assert list(r["pot"].values()) == _executed_adds(r, 4).tolist()
    assert [s["observed_human"] for s in r["steps"]] == [s["human"] for s in r["steps"]]
    assert r["dish_complete"] and list(r["pot"].values()) == r["recipe_counts"]
    # A rational human and the solved policy earn exactly the solver's value, scored on physical states.
    assert r["return"] == pytest.approx(r["solver_value"], abs=1e-9)
    assert r["beliefs"][-1][recipe] == pytest.approx(1.0)
    paths = entity_paths(rrd)
    assert {"/belief/current", "/belief/theta/0", "/counts/tomato", "/decisions", "/paths/human_hand",
            "/paths/robot_end_effector"} <= paths
    assert any(p.startswith("/scene/bodies/jaco_arm") for p in paths)


def test_same_seed_same_json(tmp_path):
    runs = []
    for i in range(2):
        path = tmp_path / f"c{i}.json"
        argv = ["run", "chef-world-small", "--human", "boltzmann", "--beta", "2", "--seed", "4", "--json", str(path)]
        assert cli.main(argv) == 0
        runs.append({k: v for k, v in json.loads(path.read_text()).items()
                     if k not in ("wall_seconds", "solver_stats")})
    assert runs[0] == runs[1]


@pytest.mark.parametrize(
    "extra, message",
    [
        (["--recipe", "4"], "'episode.recipe' must index one of the 4 recipes"),
        (["--recipe", "-1"], "'episode.recipe' must index one of the 4 recipes"),
        (["--human", "oracle"], "'human' must be one of rational, boltzmann"),
        (["--human", "boltzmann", "--beta", "-0.5"], "(Boltzmann β) must be ≥ 0"),
        (["--solver", "magic"], "'solver' must be one of naive, generalized, point-based"),
        (["--seed", "-1"], "seed must be an integer ≥ 0"),
    ],
)
def test_bad_input(tmp_path, capsys, extra, message):
    out = tmp_path / "c.json"
    assert cli.main(["run", "chef-world", "--json", str(out)] + extra) == 2
    err = capsys.readouterr().err.strip()
    assert message in err and len(err.splitlines()) == 1
    assert not out.exists()


@pytest.mark.parametrize(
    "steps",
    [
        [(0, 1)],  # H's turn: H waits, R adds out of turn (R's unit is not H's action)
        [(1, 2)],  # H's turn: both add
        [(1, 0), (1, 0)],  # then R's turn: R waits, H adds out of turn
    ],
)
def test_moves_out_of_turn_ruin_the_dish_as_in_the_game(steps):
    from cirl_mujoco.domains.chef_world_episode import KitchenWorld
    from cirl_mujoco.domains.chef_world_game import chef_world
    from cirl_mujoco.sim.executor import FrameRecorder
    from cirl_mujoco.sim.kitchen import build_kitchen_scene, default_kitchen_config

    chef = chef_world([[1, 1], [2, 0]], 4)
    scene = build_kitchen_scene(default_kitchen_config(2, units_per_bin=2))
    world = KitchenWorld(chef, scene, FrameRecorder(scene, every=0), "human")
    state = world.observe_state()
    for a_h, a_r in steps:
        outcome = world.step(a_h, a_r)
        assert all(e.status == "ok" for e in outcome.executions)
        # Physics read back agrees with the abstract game: the same next state, H's true action.
        assert outcome.state == int(np.argmax(chef.game.transition[state, a_h, a_r]))
        assert outcome.human_action == a_h
        state = outcome.state
    assert state == chef.ruined and world.ruined
