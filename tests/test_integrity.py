"""The score's integrity: θ reaches the human model and the built-in oracle and nothing else.

Each test closes a channel a cheating entrant could read through, or checks that a broken plug-in
is reported as its own fault: seeds (the robot's is its own stream; splits are disjoint; a test key
makes the test split unpredictable and is never written), privilege (the registry decides), the
sandbox (outside agents see only reset/act messages, not the runner's memory or the key), faults
(one line naming agent, seed, step and cause; exit 2; rows kept), and the results store (keyed by
an outside agent's code, reused by a narrower rerun).
"""

import json
import time

import numpy as np
import pytest
from cli_errors import one_line_error

import cirl_mujoco
from cirl_mujoco import cli
from cirl_mujoco.splits import MAX_INDEX, agent_seed, episode_seed, fingerprint

KEY = "a maintainer's secret key, 32 chars"


def _evaluate(tmp_path, name, robot, *extra, task="chef-world-shared", episodes=4):
    out = tmp_path / name
    argv = ["evaluate", task, "--robot", robot, "--human", "expert", "--episodes", str(episodes), "--abstract",
            "--out", str(out), *extra]
    return argv, out


def test_a_robot_cannot_compute_theta_from_its_seed():
    """The issue's cheat: the task's own θ sampler on TaskInfo.seed. It now hits θ at chance only."""
    task = cirl_mujoco.load("chef-world-shared")
    roots = [episode_seed("test", i) for i in range(60)]
    hits = np.mean([task.sample_theta(task.info(r).seed) == task.sample_theta(r) for r in roots])
    assert hits < 0.4  # six recipes: chance is 1/6; before, every episode (1.0)
    for r in roots[:5]:
        robot, human = task.info(r).seed, task.human_info(r, 0).seed
        assert len({robot, human, r}) == 3 and robot == agent_seed(r, "robot")


def test_what_a_finite_game_robot_is_told_is_the_same_in_every_episode_but_its_seed():
    """Nothing episode-specific rides in TaskInfo on a finite game: pickled without its seed, R's
    info is the same bytes for any two episodes, so no field can carry θ or the root."""
    import dataclasses
    import pickle

    for name in ("office-supplies", "chef-world-shared"):
        task = cirl_mujoco.load(name)
        told = {pickle.dumps(dataclasses.replace(task.info(episode_seed("test", i)), seed=0)) for i in range(5)}
        assert len(told) == 1


@pytest.mark.parametrize("robot, task", [
    ("hostile_agents:SamplesTheta", "chef-world-shared"),  # the task's own θ sampler on its seed
    ("plugin_agents:FirstActionRobot", "chef-world-shared"),  # only ever waits: H can cook alone here
    ("plugin_agents:FirstActionRobot", "chef-world-trio"),
    ("plugin_agents:FirstActionRobot", "office-supplies"),
    ("plugin_agents:FixedPlan", "chef-world-trio"),  # wait, add the third ingredient, wait, wait
])
def test_a_robot_that_infers_nothing_earns_no_score(tmp_path, robot, task):
    """The floor is the best of the θ-blind references (random, prior, the best fixed plan), so
    neither a guess of θ, nor doing no harm, nor a plan played blind scores: before, the sampler
    scored 1.00 (its seed was the episode's), the waiter 0.83 and the fixed plan 0.55."""
    argv, out = _evaluate(tmp_path, "blind", robot, task=task, episodes=30)
    argv[argv.index("expert")] = "population"
    if robot.endswith("FixedPlan"):
        argv += ["--robot-arg", "plan=0,3,0,0"]  # 0.55 against a floor of random and prior alone
    assert cli.main(argv) == 0
    score = json.loads((out / "evaluate.json").read_text())["summary"]["normalized_score"]
    assert score["mean"] <= 1e-12, score


def test_splits_are_disjoint_and_a_key_makes_the_test_split_unpredictable():
    indices = range(2000)
    roots = {split: {episode_seed(split, i) for i in indices} for split in ("train", "validation", "test")}
    assert len(roots["train"] | roots["validation"] | roots["test"]) == 3 * len(indices)
    assert episode_seed("train", 7) == 7  # train is what earlier releases played
    keyed = {episode_seed("test", i, KEY) for i in indices}
    assert not keyed & roots["test"] and len(keyed) == len(indices)
    assert episode_seed("test", 3, KEY) != episode_seed("test", 3, KEY + "!")
    assert episode_seed("validation", 3, KEY) == episode_seed("validation", 3)  # the key seals test only
    assert KEY not in (fingerprint(KEY) or "") and len(fingerprint(KEY)) == 16
    with pytest.raises(cirl_mujoco.errors.UserError, match="2\\^62"):
        episode_seed("test", MAX_INDEX)


def test_the_key_is_recorded_by_fingerprint_never_written(tmp_path, monkeypatch, capsys):
    monkeypatch.setenv("CIRL_MUJOCO_TEST_KEY", KEY)
    argv, out = _evaluate(tmp_path, "sealed", "irl", episodes=3)
    assert cli.main(argv) == 0
    result = json.loads((out / "evaluate.json").read_text())
    assert result["split"] == "test" and result["sealed"] and result["key_fingerprint"] == fingerprint(KEY)
    for path in out.iterdir():
        assert KEY not in path.read_text()
    monkeypatch.delenv("CIRL_MUJOCO_TEST_KEY")
    argv, open_out = _evaluate(tmp_path, "open", "irl", episodes=3)
    assert cli.main(argv) == 0
    unsealed = json.loads((open_out / "evaluate.json").read_text())
    assert not unsealed["sealed"] and unsealed["key_fingerprint"] is None
    assert [e["theta"] for e in unsealed["episodes"]] != [e["theta"] for e in result["episodes"]] or \
        [e["return"] for e in unsealed["episodes"]] != [e["return"] for e in result["episodes"]]
    (tmp_path / "short").write_text("too short")
    one_line_error(capsys, [*argv[:-1], str(tmp_path / "x"), "--test-key", str(tmp_path / "short")],
                    "needs at least 16")


def test_an_outside_agent_sees_neither_the_key_nor_the_runner(tmp_path, monkeypatch, capsys):
    """Snoops plays 1 if the key is in its environment and 2 if a runner frame is within its reach."""
    monkeypatch.setenv("CIRL_MUJOCO_TEST_KEY", KEY)
    path = tmp_path / "snoop.json"
    assert cli.main(["run", "chef-world-shared", "--robot", "hostile_agents:Snoops", "--human", "expert",
                     "--split", "test", "--json", str(path)]) == 0
    assert {step["robot"] for step in json.loads(path.read_text())["steps"]} == {"wait"}


def test_only_the_registry_grants_privilege(tmp_path, capsys):
    argv, out = _evaluate(tmp_path, "priv", "hostile_agents:ClaimsPrivilege")
    one_line_error(capsys, argv, "claims privilege")
    assert not out.exists()


@pytest.mark.parametrize("name, cause", [
    ("raising_factory", "while being built: its factory raised RuntimeError: no checkpoint here"),
    ("RaisesInReset", "in reset: reset() raised ValueError: reset went wrong"),
    ("RaisesInAct", "step 0: act() raised KeyError"),
    ("ReturnsFloat", "step 0: returned float 0.7, not an integer action"),
    ("ReturnsNone", "returned NoneType None"),
    ("ReturnsString", "returned str '0'"),
    ("ReturnsNaN", "returned float nan"),
    ("ReturnsArray", "returned ndarray"),
    ("ReturnsBool", "returned bool True"),
    ("ReturnsOutOfRange", "returned int 10000, not an action in 0..4"),
    ("Exits", "its process exited (status 3)"),
])
def test_a_broken_plug_in_is_one_line_naming_agent_seed_step_and_cause(tmp_path, capsys, name, cause):
    argv, _ = _evaluate(tmp_path, name, f"hostile_agents:{name}")
    one_line_error(capsys, argv, f"robot 'hostile_agents:{name}'", cause)


def test_a_plug_in_that_does_not_answer_is_stopped_at_the_step_limit(tmp_path, capsys):
    argv, _ = _evaluate(tmp_path, "hang", "hostile_agents:Hangs", "--step-timeout", "0.5")
    start = time.perf_counter()
    one_line_error(capsys, argv, "robot 'hostile_agents:Hangs' failed", "did not answer within 0.5 s")
    assert time.perf_counter() - start < 30


def test_a_fault_keeps_the_rows_before_it(tmp_path, capsys):
    argv, out = _evaluate(tmp_path, "later", "hostile_agents:FailsAfterThreeResets", episodes=6)
    err = one_line_error(capsys, argv, "out of episodes", "at test seed ")
    seed = int(err.split("at test seed ")[1].split(",")[0])
    rows = [json.loads(line) for line in (out / "trials.jsonl").read_text().splitlines()]
    assert seed >= 1 and sorted(r["seed"] for r in rows if r["robot"].startswith("hostile")) == list(range(seed))


def test_module_attr_resolves_from_the_current_directory_and_takes_arguments(tmp_path, monkeypatch, capsys):
    (tmp_path / "my_robot.py").write_text(
        "class Robot:\n"
        "    def __init__(self, action='0', checkpoint=None):\n"
        "        self.action = int(action)\n"
        "    def reset(self, info):\n        pass\n"
        "    def act(self, observation):\n        return self.action\n")
    (tmp_path / "ckpt").mkdir()
    (tmp_path / "ckpt" / "weights.bin").write_bytes(b"v1")
    monkeypatch.chdir(tmp_path)
    base = ["evaluate", "chef-world-shared", "--robot", "my_robot:Robot", "--human", "expert", "--episodes", "3",
            "--abstract", "--out", "ev", "--robot-arg", "action=1", "--robot-arg", "checkpoint=ckpt"]
    assert cli.main(base) == 0
    first = json.loads((tmp_path / "ev" / "evaluate.json").read_text())
    assert cli.main(base) == 0
    assert "found 15 of 15 episodes done" in capsys.readouterr().err  # same code, same checkpoint: reused
    (tmp_path / "ckpt" / "weights.bin").write_bytes(b"v2")  # retrained under the same name
    assert cli.main(base) == 0
    assert "found 12 of 15 episodes done" in capsys.readouterr().err  # the references only
    (tmp_path / "my_robot.py").write_text((tmp_path / "my_robot.py").read_text() + "\n# edited\n")
    assert cli.main(base) == 0
    assert "found 12 of 15 episodes done" in capsys.readouterr().err
    (tmp_path / "helper.py").write_text("SCALE = 2\n")  # a module beside it, which it may import
    assert cli.main(base) == 0
    assert "found 12 of 15 episodes done" in capsys.readouterr().err
    assert first["summary"]["return"]["n"] == 3
    one_line_error(capsys, [*base, "--robot-arg", "broken"], "--robot-arg takes KEY=VALUE")
    one_line_error(capsys, ["evaluate", "chef-world-shared", "--robot", "irl", "--robot-arg", "a=1", "--abstract"],
                    "built in and takes no --robot-arg")


def test_a_narrower_leaderboard_reuses_the_rows_it_shares(tmp_path, capsys):
    out = str(tmp_path / "lb")
    base = ["leaderboard", "--abstract", "--episodes", "2", "--tasks", "chef-world-small", "--out", out]
    assert cli.main([*base, "--robots", "irl", "cirl-exact", "--humans", "expert", "rational"]) == 0
    capsys.readouterr()
    assert cli.main([*base, "--robots", "irl", "--humans", "expert"]) == 0
    assert "found 10 of 10 episodes done" in capsys.readouterr().err


def test_population_is_listed_and_drawn_per_episode(tmp_path, capsys):
    assert cli.main(["list"]) == 0
    listed = capsys.readouterr().out
    for member in ("rational", "expert", "softmax-1", "softmax-10", "softmax-100", "noisy", "myopic", "fumbling"):
        assert f"    {member}" in listed
    argv = ["evaluate", "chef-world-small", "--robot", "irl", "--human", "population", "--episodes", "24",
            "--abstract", "--out", str(tmp_path / "pop")]
    assert cli.main(argv) == 0
    episodes = json.loads((tmp_path / "pop" / "evaluate.json").read_text())["episodes"]
    members = [e["member"] for e in episodes]
    assert len(set(members)) >= 6 and all(e["human"] == "population" for e in episodes)
    rows = [json.loads(line) for line in (tmp_path / "pop" / "trials.jsonl").read_text().splitlines()]
    by_seed = {}
    for row in rows:
        by_seed.setdefault(row["seed"], set()).add(row["member"])
    assert all(len(m) == 1 for m in by_seed.values())  # the references meet the robot's member


@pytest.mark.parametrize("name", ["HalfAnswer", "DeepAnswer"])
def test_a_malformed_answer_is_the_agents_fault_not_a_hang_or_a_traceback(tmp_path, capsys, name):
    argv, _ = _evaluate(tmp_path, name, f"hostile_agents:{name}", "--step-timeout", "1")
    start = time.perf_counter()
    one_line_error(capsys, argv, f"robot 'hostile_agents:{name}' failed")
    assert time.perf_counter() - start < 30


def test_closing_an_agent_stops_what_it_started(tmp_path):
    from cirl_mujoco.agents.registry import make_robot

    pidfile = tmp_path / "pid"
    robot = make_robot("hostile_agents:LeavesAGrandchild", family="finite", args={"pidfile": str(pidfile)})
    robot.reset(cirl_mujoco.load("chef-world-small").info(0))
    pid = int(pidfile.read_text())
    robot.close()
    deadline = time.monotonic() + 10
    while time.monotonic() < deadline:
        try:
            state = open(f"/proc/{pid}/status").read().split("State:")[1].split()[0]
        except FileNotFoundError:
            break
        if state == "Z":  # killed, waiting to be reaped by init
            break
        time.sleep(0.05)
    else:
        raise AssertionError(f"process {pid} outlived the agent that started it")


@pytest.mark.parametrize("move", [0, 2, 4])  # always N, always E, always stay
def test_on_goal_reaching_every_theta_blind_plan_earns_zero_in_expectation(move):
    """Why goal reaching's floor needs no fixed-plan search: reward is linear in θ and θ ~ U([−1, 1]^k)
    is symmetric, so any play that ignores θ earns under −θ exactly minus what it earns under θ, and
    nothing in expectation (a step cost or a reward offset would break this and let a blind plan
    beat random)."""
    from cirl_mujoco.episode import Session

    task = cirl_mujoco.load("goal-reaching-k10")
    for index in range(3):
        seed = episode_seed("test", index)
        theta = task.sample_theta(seed)
        returns = []
        for sign in (1.0, -1.0):
            session = Session(task.view(seed), task.new_world(seed, sign * theta, physics=False), None, sign * theta)
            session.start()
            rewards, done = [], False
            while not done:
                _, reward, done = session.step(move, human_action=move)
                rewards.append(reward)
            returns.append(np.array(rewards))
        assert np.abs(returns[0]).max() > 0  # the plan earns something under θ
        np.testing.assert_allclose(returns[0], -returns[1], rtol=0, atol=1e-12)
