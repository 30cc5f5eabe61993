"""The physical ChefWorld episode: pot contents from physics, the solved return, the .rrd, bad input."""

import json

import numpy as np
import pytest
from physics_invariants import GraspInvariants
from volatile import EPISODE_WALL_CLOCK, comparable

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
    invariants = GraspInvariants()
    r = task.run_episode(rrd=rrd, recipe=recipe, observer=invariants)
    assert all(s["status"] == "ok" for s in r["statuses"]) and r["stopped_early"] is None
    # What physics holds in the pot is what the players' executed adds say it should.
    assert list(r["pot"].values()) == _executed_adds(r, 4).tolist()
    assert [s["observed_human"] for s in r["steps"]] == [s["human"] for s in r["steps"]]
    assert r["dish_complete"] and list(r["pot"].values()) == r["recipe_counts"]
    # A rational human and the solved policy earn the abstract game's return, paid on physics.
    abstract = task.run_episode(recipe=recipe, physics=False)
    assert r["return"] == pytest.approx(abstract["return"]) and r["return"] > 0.8
    assert r["beliefs"][-1][recipe] > 0.9
    # Physics as the issue asks: every unit R carried rode in its fingers, nothing welded to it.
    assert invariants.active_arm_equalities == 0 and invariants.carry_ticks
    assert min(invariants.fewest_fingers.values()) >= 2
    assert r["max_deviation_m"] < 0.01
    paths = entity_paths(rrd)
    assert {"/belief/current", "/belief/theta/0", "/counts/tomato", "/decisions", "/paths/human_hand",
            "/paths/robot_end_effector"} <= paths
    assert any(p.startswith("/scene/bodies/jaco_arm") for p in paths)


@pytest.mark.parametrize(
    "seed, recipe, classes",
    [
        (5, 0, {"sphere"}),  # R adds a tomato: a 3.6 cm, 200 g ball
        (2, 1, {"sphere"}),  # H takes a 243 g cylinder, then R a 3.8 cm, 191 g ball
        (1, 0, {"box"}),  # a 3.4 x 2.5 x 3.9 cm box, taken across its 2.5 cm side
    ],
)
def test_a_mixed_object_kitchen_episode_is_carried_by_contact_and_counted_from_physics(seed, recipe, classes):
    task = cirl_mujoco.load("chef-world-small", seed=seed, overrides={"scene": {"objects": "mixed"}})
    invariants = GraspInvariants()
    r = task.run_episode(recipe=recipe, observer=invariants)
    drawn = r["randomization"]["draws"]["objects"]
    picked = [p["item"] for p in r["primitives"] if p["actor"] == "robot" and p["kind"] == "pick"]
    assert {drawn[name]["shape"] for name in picked} == classes
    assert all(s["status"] == "ok" for s in r["statuses"]) and r["stopped_early"] is None
    # The pot holds, read back from physics, what the executed adds put there: the recipe.
    assert list(r["pot"].values()) == _executed_adds(r, 2).tolist() == r["recipe_counts"]
    # Held by the fingers' contacts alone, whatever the shape.
    assert invariants.active_arm_equalities == 0
    assert set(invariants.carry_ticks) == set(picked) and all(n > 10 for n in invariants.carry_ticks.values())
    assert min(invariants.fewest_fingers.values()) >= 2
    assert all(p["success"] for p in r["primitives"]) and r["max_deviation_m"] < 0.01


def test_same_seed_same_json(tmp_path):
    runs = []
    for i in range(2):
        path = tmp_path / f"c{i}.json"
        argv = ["run", "chef-world-small", "--human", "boltzmann", "--beta", "2", "--seed", "4", "--json", str(path)]
        assert cli.main(argv) == 0
        runs.append(comparable(json.loads(path.read_text()), EPISODE_WALL_CLOCK))
    assert runs[0] == runs[1]


@pytest.mark.parametrize(
    "extra, message",
    [
        (["--recipe", "4"], "'recipe' must index one of the 4 recipes"),
        (["--recipe", "-1"], "'recipe' must index one of the 4 recipes"),
        (["--human", "oracle"], "unknown human model 'oracle'"),
        (["--human", "boltzmann", "--beta", "-0.5"], "beta must be a finite number ≥ 0"),
        (["--robot", "magic"], "unknown robot 'magic'"),
        (["--human", "best-response"], "needs an apprenticeship game"),
        (["--seed", "-1"], "seed must be an integer in [0, 2^62)"),
        (["--set", "scene.layout.units_per_bin=1"], "'scene.layout.units_per_bin' must be ≥ 2"),
        (["--set", "scene.objects=mixed-tall"], "'scene.objects' must be one of boxes, mixed in the kitchen"),
    ],
)
def test_bad_input(tmp_path, capsys, extra, message):
    out = tmp_path / "c.json"
    assert cli.main(["run", "chef-world", "--json", str(out)] + extra) == 2
    err = capsys.readouterr().err.strip()
    assert message in err and len(err.splitlines()) == 1
    assert not out.exists()


def _world(steps_units=2):
    from cirl_mujoco.domains.kitchen.game import chef_world
    from cirl_mujoco.domains.kitchen.scene import build_kitchen_scene, default_kitchen_config
    from cirl_mujoco.domains.kitchen.world import KitchenWorld
    from cirl_mujoco.sim.recorder import FrameRecorder

    chef = chef_world([[1, 1], [2, 0]], 4)
    config = default_kitchen_config()
    config["randomization"]["level"] = "none"
    config["layout"]["units_per_bin"] = steps_units
    scene = build_kitchen_scene(config, 2)
    return chef, KitchenWorld(chef, scene, 0, 0, FrameRecorder(scene, every=0), "human")


@pytest.mark.parametrize(
    "steps",
    [
        [(0, 1)],  # H's turn: H waits, R adds out of turn (R's unit is not H's action)
        [(1, 2)],  # H's turn: both add
        [(1, 0), (1, 0)],  # then R's turn: R waits, H adds out of turn
    ],
)
def test_moves_out_of_turn_ruin_the_dish_as_in_the_game(steps):
    chef, world = _world()
    state = world.start()
    for a_h, a_r in steps:
        outcome = world.step(a_h, a_r)
        assert all(e.status == "ok" for e in outcome.executions)
        # Physics read back agrees with the abstract game: the same next state, H's true action.
        assert outcome.state == int(np.argmax(chef.game.transition[state, a_h, a_r]))
        assert outcome.human_action == a_h
        state = outcome.state
    assert world.ruined


def test_a_unit_r_knocks_in_is_rs_not_hs(monkeypatch):
    """R adds on its turn and, during its own plan, a second unit falls into the pot: H's observed
    action stays what H's own plan showed (a wait); the extra unit is R's doing."""
    from cirl_mujoco.domains.kitchen.scene import stock, wait_plan

    chef, world = _world(steps_units=3)
    assert world.step(0, 0).human_action == 0  # H waits on its turn
    scene, runner = world.scene, world.runner
    real_run = runner.run

    def clumsy_run(actor, action, make_plan):
        execution = real_run(actor, action, make_plan)
        if actor == "robot":  # a unit of ingredient 0 tips into the pot as R works
            unit = stock(scene, 0)[0]
            scene.data.qpos[unit.qpos_adr:unit.qpos_adr + 3] = scene.containers["pot"].to_world(
                scene.data, (0.05, 0.05)) + [0, 0, 0.04]
            runner.executor.run(wait_plan(scene, "robot"))
        return execution

    monkeypatch.setattr(runner, "run", clumsy_run)
    outcome = world.step(0, 1)  # R's turn: R adds ingredient 0, H waits
    assert world.contents().tolist() == [2, 0]
    assert outcome.human_action == 0  # H's wait, not "add0"
    assert not world.ruined and outcome.state == chef.state((2, 0), "human")


def test_malik_setting_both_move_every_step_in_the_kitchen():
    """first = "both": each step runs H's add and R's add, nobody is out of turn, and the pot holds
    what both added, as the abstract game says."""
    task = cirl_mujoco.load("chef-world-malik", seed=1)
    physical = task.run_episode(recipe=1)
    abstract = task.run_episode(recipe=1, physics=False)
    assert all(s["status"] == "ok" for s in physical["statuses"])
    assert list(physical["pot"].values()) == _executed_adds(physical, 4).tolist()
    assert physical["pot"] == abstract["pot"] and not physical["ruined"]
    assert physical["return"] == pytest.approx(abstract["return"]) and physical["return"] > 0.9


def test_trio_episode_in_physics_needs_the_robot_and_pays_what_the_pot_holds():
    """chef-world-trio: H's two turns cannot complete a three-unit recipe, so a dish that physics
    completes holds a unit R carried in its fingers; a robot that only waits earns nothing."""
    task = cirl_mujoco.load("chef-world-trio", seed=0)
    invariants = GraspInvariants()
    r = task.run_episode(recipe=0, robot="cirl-exact", human="rational", observer=invariants)
    assert all(s["status"] == "ok" for s in r["statuses"]) and r["stopped_early"] is None
    assert list(r["pot"].values()) == _executed_adds(r, 4).tolist()
    assert r["dish_complete"] and list(r["pot"].values()) == r["recipe_counts"] and r["return"] > 0
    assert any(s["actor"] == "robot" and s["action"].startswith("add") for s in r["statuses"])
    assert invariants.active_arm_equalities == 0 and min(invariants.fewest_fingers.values()) >= 2
    for recipe in range(4):
        waiting = task.run_episode(recipe=recipe, robot="plugin_agents:FirstActionRobot", human="expert",
                                   physics=False)
        assert waiting["return"] == 0.0 and not waiting["dish_complete"]
