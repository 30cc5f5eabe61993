"""The benchmark protocol: evaluate's normalized score, the leaderboard, plug-in robots, Ray."""

import json

import numpy as np
import pytest

from cirl_mujoco import cli
from cirl_mujoco.experiments.episodes import normalized


def _evaluate(tmp_path, name, robot, *extra, task="chef-world-small"):
    out = tmp_path / name
    argv = ["evaluate", task, "--robot", robot, "--episodes", "6", "--abstract", "--out", str(out), *extra]
    assert cli.main(argv) == 0
    return json.loads((out / "evaluate.json").read_text())


def test_the_references_score_exactly_zero_and_one(tmp_path):
    human = ("--human", "softmax", "--beta", "10")  # (with boltzmann β 1 a fixed plan earns the oracle's return)
    oracle = _evaluate(tmp_path, "o", "oracle", *human)
    random = _evaluate(tmp_path, "r", "random", *human)
    prior = _evaluate(tmp_path, "p", "prior", *human)
    assert oracle["summary"]["normalized_score"]["mean"] == 1.0
    floor = oracle["summary"]["floor"]
    assert floor in ("random", "prior", "blind")
    blind = _evaluate(tmp_path, "b", oracle["summary"]["blind_plan"], *human)  # the fixed plan, as a robot
    scores = {"random": random, "prior": prior, "blind": blind}
    assert scores[floor]["summary"]["normalized_score"]["mean"] == 0.0
    assert all(scores[name]["summary"]["normalized_score"]["mean"] <= 0.0 for name in scores)
    # the same seeds, the same reference episodes
    assert oracle["summary"]["references"] == random["summary"]["references"] == prior["summary"]["references"]
    assert set(oracle["summary"]["references"]) == {"random", "prior", "blind", "oracle"}
    assert [e["seed"] for e in oracle["episodes"]] == list(range(6))


@pytest.mark.parametrize("where", [["--abstract"], []])
def test_goal_reaching_is_scored_between_its_references(tmp_path, where):
    def evaluate(robot):
        out = tmp_path / f"{robot}{len(where)}"
        argv = ["evaluate", "goal-reaching", "--robot", robot, "--human", "expert", "--episodes", "4", *where,
                "--out", str(out)]
        assert cli.main(argv) == 0
        return json.loads((out / "evaluate.json").read_text())

    results = {robot: evaluate(robot) for robot in ("oracle", "random", "irl")}
    assert results["oracle"]["summary"]["normalized_score"]["mean"] == 1.0
    random = results["random"]["summary"]
    assert random["normalized_score"]["mean"] == (0.0 if random["floor"] == "random" else pytest.approx(
        (random["references"]["random"]["mean"] - random["references"]["prior"]["mean"])
        / (random["references"]["oracle"]["mean"] - random["references"]["prior"]["mean"])))
    irl = results["irl"]
    assert irl["summary"]["references"] == results["oracle"]["summary"]["references"]
    assert {e["seed"] for e in irl["episodes"]} == set(range(4)) and len(irl["episodes"][0]["theta"]) == 3
    assert irl["summary"]["statuses"] == {"ok": 4 * 18}
    if where:  # on the abstraction no robot beats the one that knows θ
        assert irl["summary"]["normalized_score"]["mean"] <= 1.0 + 1e-12


def test_evaluate_reports_episodes_and_a_summary_and_resumes(tmp_path, capsys):
    first = _evaluate(tmp_path, "e", "cirl-exact", "--human", "rational", task="chef-world-shared")
    assert {"seed", "return", "theta", "statuses"} <= set(first["episodes"][0])
    for key in ("return", "normalized_score"):
        assert set(first["summary"][key]) >= {"mean", "low", "high"}
    assert first["summary"]["normalized_score"]["mean"] == pytest.approx(1.0)  # the optimum, as the oracle
    capsys.readouterr()
    again = _evaluate(tmp_path, "e", "cirl-exact", "--human", "rational", task="chef-world-shared")
    assert "found 30 of 30 episodes done" in capsys.readouterr().err
    assert again["episodes"] == first["episodes"]


def test_normalized_score_is_measured_from_the_better_of_the_two_theta_blind_references():
    # columns: robot, random, prior, oracle
    paired = np.array([[2.0, 1.0, 0.0, 5.0], [4.0, 1.0, 0.0, 5.0]])
    assert normalized(paired) == pytest.approx((3.0 - 1.0) / (5.0 - 1.0))  # random is the floor
    paired[:, 2] = 2.0
    assert normalized(paired) == pytest.approx((3.0 - 2.0) / (5.0 - 2.0))  # prior is the floor
    assert np.isnan(normalized(np.array([[1.0, 1.0, 1.0, 1.0]])))
    assert np.isnan(normalized(np.array([[1.0, 0.0, 2.0, 1.5]])))  # the oracle below the floor: no room


def test_a_plug_in_robot_is_scored_like_a_built_in(tmp_path):
    result = _evaluate(tmp_path, "p", "plugin_agents:FirstActionRobot", "--human", "expert")
    assert result["robot"] == "plugin_agents:FirstActionRobot"
    assert result["summary"]["normalized_score"]["mean"] is not None


def test_ray_episodes_are_the_local_episodes(tmp_path):
    local = _evaluate(tmp_path, "l", "irl", "--human", "expert", "--workers", "2", task="office-supplies")
    ray = _evaluate(tmp_path, "y", "irl", "--human", "expert", "--executor", "ray", "--workers", "2",
                    task="office-supplies")
    assert local["episodes"] == ray["episodes"]
    assert local["summary"]["normalized_score"] == ray["summary"]["normalized_score"]


def test_leaderboard_writes_its_table_and_says_what_does_not_apply(tmp_path):
    out = tmp_path / "lb"
    argv = ["leaderboard", "--episodes", "3", "--abstract", "--tasks", "chef-world-small", "office-supplies",
            "--robots", "random", "oracle", "irl", "aware", "--humans", "expert", "best-response", "--out", str(out)]
    assert cli.main(argv) == 0
    result = json.loads((out / "leaderboard.json").read_text())
    table = (out / "leaderboard.md").read_text()
    assert "### chef-world-small-v1" in table and "### office-supplies-v1" in table
    assert (out / "leaderboard.png").stat().st_size > 0
    cells = {(e["task"], e["robot"], e["human"]): e for e in result["entries"]}
    assert cells[("office-supplies-v1", "oracle", "expert")]["normalized_score"]["mean"] == 1.0
    floor = cells[("office-supplies-v1", "random", "expert")]["floor"]
    assert floor == "prior"  # the prior robot's (50,50) beats a random pick of R's three actions
    assert cells[("office-supplies-v1", "random", "expert")]["normalized_score"]["mean"] < 0.0
    skipped = {(s["task"], s["robot"], s["human"]) for s in result["not_applicable"]}
    assert ("chef-world-small-v1", "aware", "expert") in skipped
    assert ("chef-world-small-v1", "irl", "best-response") in skipped
    assert "- chef-world-small-v1: aware × expert" in table and "needs an apprenticeship game" in table


def test_leaderboard_scores_goal_reaching_and_says_which_agents_do_not_play_it(tmp_path):
    out = tmp_path / "lb"
    argv = ["leaderboard", "--episodes", "2", "--abstract", "--tasks", "goal-reaching", "chef-world-small",
            "--robots", "random", "oracle", "irl", "cirl-exact", "--humans", "expert", "best-response", "--out",
            str(out)]
    assert cli.main(argv) == 0
    result = json.loads((out / "leaderboard.json").read_text())
    cells = {(e["task"], e["robot"], e["human"]): e for e in result["entries"]}
    assert {k for k in cells if k[0] == "goal-reaching-v1"} == {
        ("goal-reaching-v1", robot, "expert") for robot in ("random", "oracle", "irl")}
    assert cells[("goal-reaching-v1", "oracle", "expert")]["normalized_score"]["mean"] == 1.0
    why = {(s["task"], s["robot"], s["human"]): s["why"] for s in result["not_applicable"]}
    assert "does not apply to the navigation game" in why[("goal-reaching-v1", "cirl-exact", "expert")]
    assert "does not apply to the navigation game" in why[("goal-reaching-v1", "irl", "best-response")]
    table = (out / "leaderboard.md").read_text()
    assert "### goal-reaching-v1" in table
    across = sum(s["other_family"] for s in result["not_applicable"])
    assert across > 0 and f"{across} pairs whose robot or human model plays another game family" in table
    assert "cirl-exact × expert" not in table


@pytest.mark.parametrize(
    "argv, message",
    [
        (["evaluate", "chef-world", "--robot", "nope"], "unknown robot 'nope'"),
        (["evaluate", "chef-world", "--robot", "irl", "--episodes", "0"], "--episodes must be in [1, 100,000]"),
        (["evaluate", "chef-world", "--robot", "aware"], "aware cannot play chef-world-v1"),
        (["evaluate", "goal-reaching", "--robot", "cirl-exact"],
         "cirl-exact cannot play goal-reaching-v1 with the expert human: robot 'cirl-exact' does not apply"),
        (["evaluate", "goal-reaching", "--robot", "irl", "--human", "boltzmann"], "'boltzmann' does not apply"),
        (["evaluate", "chef-world", "--robot", "irl", "--executor", "slurm"], "--executor must be one of"),
        (["leaderboard", "--episodes", "-2"], "--episodes must be in [1, 100,000]"),
    ],
)
def test_bad_benchmark_input_is_one_line(tmp_path, capsys, argv, message):
    out = tmp_path / "o"
    assert cli.main(argv + ["--out", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert message in err and len(err.splitlines()) == 1
    assert not out.exists()


def test_a_cell_above_one_is_marked():
    from cirl_mujoco.experiments.leaderboard import _cell

    assert _cell({"mean": 1.04, "low": 0.98, "high": 1.1, "n": 20}).endswith("↑")
    assert "↑" not in _cell({"mean": 1.0, "low": 1.0, "high": 1.0, "n": 20})
    assert _cell({"mean": None, "low": None, "high": None, "n": 20}) == "n/a"


@pytest.mark.parametrize("n", [1, 7, 100])
def test_the_bootstrap_over_all_resamples_at_once_is_the_one_resample_at_a_time_loop(n):
    """bootstrap's batched statistics (the mean, the normalized score) give the bits the plain loop
    over resamples gives, ties and rooms of zero included."""
    from cirl_mujoco.experiments.episodes import bootstrap

    rng = np.random.default_rng(n)
    paired = rng.normal(50.0, 10.0, size=(n, 5))
    paired[:, 2] = paired[:, 1]  # two floor references tie
    paired[:, -1] += 15.0  # the oracle above the floor on the whole (not in every resample of few)
    flat = np.ones((n, 4))  # the oracle does not beat the floor: NaN in every resample

    def looped(values, statistic):
        draws = np.random.default_rng(3)
        samples = np.array([statistic(values[draws.integers(0, len(values), size=len(values))])
                            for _ in range(2000)])
        samples = samples[np.isfinite(samples)]
        return None if samples.size == 0 else (float(np.quantile(samples, 0.025)), float(np.quantile(samples, 0.975)))

    for values, statistic in ((paired, normalized), (paired[:, 0], np.mean), (flat, normalized)):
        result = bootstrap(values, statistic, seed=3)
        expected = looped(values, statistic)
        assert (None if result["low"] is None else (result["low"], result["high"])) == expected


def test_the_default_physics_leaderboard_plays_the_population_and_the_abstract_one_every_member():
    from cirl_mujoco.agents import population
    from cirl_mujoco.experiments import leaderboard

    assert leaderboard.default_config(physics=True)["humans"] == [population.NAME]
    abstract = leaderboard.default_config(physics=False)["humans"]
    assert abstract[0] == population.NAME
    assert {m.name for family in ("finite", "navigation") for m in population.members(family)} <= set(abstract)
    assert leaderboard.default_config(humans=["expert"], physics=True)["humans"] == ["expert"]
