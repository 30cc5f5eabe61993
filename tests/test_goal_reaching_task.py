"""The physical goal-reaching episode through the episode loop: what physics realized, both regrets,
the .rrd, determinism, bad input, the η cache."""

import json

import numpy as np
import pytest
from volatile import EPISODE_WALL_CLOCK, comparable

import cirl_mujoco
from cirl_mujoco import cli
from cirl_mujoco.domains.spec import EPISODE_SHARED
from cirl_mujoco.viz.rerun import entity_paths


@pytest.fixture(scope="module")
def task():
    return cirl_mujoco.load("goal-reaching", seed=0)


@pytest.mark.parametrize("human, eta", [("expert", None), ("instructive", 3.0)])
def test_physical_episode(task, tmp_path, human, eta):
    rrd, out = tmp_path / "g.rrd", tmp_path / "g.json"
    r = task.run_episode(rrd=rrd, json_path=out, human=human, features=3, eta=eta)
    # 2 placements (the middle cell, R's deployment start) + 8 teleoperated + 8 deployment moves
    assert [s["status"] for s in r["statuses"]] == ["ok"] * 18
    assert [s["action"] for s in r["statuses"]].count("place") == 2 and r["stopped_early"] is None
    # With every move ok, physics realized exactly the planned cells, and R fitted on them.
    assert r["demonstration"]["realized"] == r["demonstration"]["planned"] == r["demonstration"]["observed"]
    assert r["deployment"]["realized"] == r["deployment"]["planned"]
    assert r["deployment"]["realized"][0] == r["deployment"]["start"]
    # Learning steps pay nothing; the return is what the deployment moves were paid.
    assert r["rewards"][:8] == [0.0] * 8 and r["return"] == pytest.approx(sum(r["rewards"][8:]))
    # The physical regret scores the arm's actual positions, which sit within a few mm of cell centres.
    assert r["regret"]["abstract"] >= -1e-9
    assert r["regret"]["physical"] == pytest.approx(r["regret"]["abstract"], abs=0.05)
    assert r["max_deviation_m"] < 0.05 and r["sim_seconds"] > 0 and r["primitives"]
    assert np.all(np.abs(r["theta_hat"]) <= 1.0) and r["irl_iterations"] >= 1
    written = json.loads(out.read_text())
    assert written["theta_hat"] == r["theta_hat"]
    assert written["config"]["episode"] == {"human": human, "robot": "irl", **EPISODE_SHARED,
                                            **({"eta": eta} if eta else {})}
    expected = {"/paths/demonstration/physical", "/paths/deployment/physical", "/paths/deployment/abstract",
                "/reward/true", "/reward/inferred", "/rbf/centres", "/irl/theta_hat/0", "/scene/bodies/jaco_arm",
                "/decisions"}
    assert expected <= entity_paths(rrd)


def test_same_seed_same_episode(tmp_path):
    runs = []
    for i in range(2):
        path = tmp_path / f"g{i}.json"
        assert cli.main(["run", "goal-reaching", "--human", "expert", "--features", "2", "--seed", "5",
                         "--json", str(path)]) == 0
        runs.append(json.loads(path.read_text()))
    assert runs[0]["command"] != runs[1]["command"]  # the --json paths differ; nothing else may
    assert comparable(runs[0], EPISODE_WALL_CLOCK) == comparable(runs[1], EPISODE_WALL_CLOCK)


@pytest.mark.parametrize(
    "extra, message",
    [
        (["--features", "0"], "'num_features' must be in [1, 100]"),
        (["--human", "teacher"], "unknown human model 'teacher' (known: expert, fumbling, instructive"),
        (["--human", "boltzmann"], "human model 'boltzmann' does not apply to the navigation game"),
        (["--robot", "cirl-exact"], "robot 'cirl-exact' does not apply to the navigation game (goal reaching)"),
        (["--robot", "nope"], "unknown robot 'nope' (known: bayes, irl, oracle, prior, random"),
        (["--beta", "2"], "human model 'expert' takes no option --beta"),
        (["--human", "instructive", "--eta", "-1"], "η must be ≥ 0"),
        (["--human", "instructive", "--eta", "nan"], "η must be ≥ 0 and finite"),
        (["--seed", "-1"], "seed must be an integer in [0, 2^62)"),
        (["--theta", "0.3"], "does not take --theta"),
        (["--human", "expert", "--eta", "1"], "human model 'expert' takes no option --eta"),
    ],
)
def test_bad_input(tmp_path, capsys, extra, message):
    out = tmp_path / "g.json"
    assert cli.main(["run", "goal-reaching", "--json", str(out)] + extra) == 2
    err = capsys.readouterr().err.strip()
    assert message in err and len(err.splitlines()) == 1
    assert not out.exists()


def test_a_grid_too_large_for_the_table_is_a_spec_error():
    from cirl_mujoco.errors import SpecError

    task = cirl_mujoco.load("goal-reaching", seed=0, overrides={"grid": {"width": 40, "height": 40}})
    with pytest.raises(SpecError, match="goal-reaching scene: .*grid"):
        task.run_episode(human="expert", features=2)


def test_the_cross_validated_eta_is_cached_and_says_so(tmp_path, monkeypatch):
    """The second run with the same settings reads η from the cache (same η, same curve); another
    seed is another key; the instructive human cross-validates on seed 0's validation trials."""
    monkeypatch.setenv("CIRL_MUJOCO_CACHE_DIR", str(tmp_path / "cache"))
    small = {"instructive": {"validation_samples": 2, "eta_grid": [0.0, 1.0, 10.0]}}
    from cirl_mujoco.domains.goal_reaching import instructive_eta as episode

    task = cirl_mujoco.load("goal-reaching", seed=1, overrides=small)
    first = episode.cross_validated_eta(task.game, 2, task.config, 0)
    again = episode.cross_validated_eta(task.game, 2, task.config, 0)
    assert first["cached"] is False and again["cached"] is True and again["cache"] == first["cache"]
    assert (again["eta"], again["curve"]) == (first["eta"], first["curve"])
    assert [c["eta"] for c in first["curve"]] == [0.0, 1.0, 10.0]
    other = episode.cross_validated_eta(task.game, 2, task.config, 1)
    assert other["cached"] is False and other["cache"] != first["cache"]
    assert len(list((tmp_path / "cache" / "eta").iterdir())) == 2
    result = task.run_episode(human="instructive", features=2)
    assert result["eta"]["source"] == "cross-validation" and result["eta"]["cached"] is True
    assert result["eta"]["eta"] == first["eta"]


def test_physical_episode_with_ten_features_and_the_bayes_robot():
    """goal-reaching-k10 (a default leaderboard task) in physics: ten RBF markers in the reach scene,
    the bayes robot deploying on its posterior mean, every move read back where it was planned."""
    task = cirl_mujoco.load("goal-reaching-k10", seed=2)
    r = task.run_episode(robot="bayes", human="expert")
    assert len(r["theta"]) == len(r["theta_hat"]) == 10
    assert [s["status"] for s in r["statuses"]] == ["ok"] * 18 and r["stopped_early"] is None
    assert r["demonstration"]["realized"] == r["demonstration"]["planned"] == r["demonstration"]["observed"]
    assert r["deployment"]["realized"] == r["deployment"]["planned"]
    assert r["rewards"][:8] == [0.0] * 8 and r["return"] == pytest.approx(sum(r["rewards"][8:]))
    assert np.all(np.abs(r["theta_hat"]) <= 1.0)
