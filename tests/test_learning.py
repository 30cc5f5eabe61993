"""`cirl-mujoco train` and the `ppo:DIR` robot: what training writes, resuming, determinism, what
the learner is shown, and the learned robot scored like any other."""

import json

import numpy as np
import pytest
from cli_errors import one_line_error

from cirl_mujoco import cli

BASE = ["train", "chef-world-trio", "--human", "rational", "--envs", "2", "--seed", "3"]


def _params(folder):
    from sb3_contrib import MaskablePPO

    model = MaskablePPO.load(str(folder / "model.zip"), device="cpu")
    return [p.detach().numpy().copy() for p in model.policy.parameters()]


@pytest.fixture(scope="module")
def trained(tmp_path_factory):
    out = tmp_path_factory.mktemp("ppo") / "run"
    assert cli.main([*BASE, "--steps", "512", "--out", str(out)]) == 0
    return out


def test_train_writes_the_model_its_logs_its_curve_and_its_record(trained):
    for name in ("model.zip", "train.json", "progress.csv", "episodes.csv", "curve.png"):
        assert (trained / name).stat().st_size > 0, name
    record = json.loads((trained / "train.json").read_text())
    assert record["steps_done"] == 512 and record["resumes"] == 0
    assert record["config"]["split"] == "train" and record["config"]["human"] == "rational"
    assert {"stable-baselines3", "sb3-contrib", "torch"} <= set(record["versions"])
    rows = (trained / "episodes.csv").read_text().splitlines()
    assert rows[0] == "step,return" and len(rows) > 50  # every episode of 4 steps: about 128


def test_the_same_seed_trains_the_same_policy_bit_for_bit(trained, tmp_path):
    again = tmp_path / "again"
    assert cli.main([*BASE, "--steps", "512", "--out", str(again)]) == 0
    for a, b in zip(_params(trained), _params(again), strict=True):
        assert np.array_equal(a, b)
    other = tmp_path / "other"
    assert cli.main([*BASE[:-1], "4", "--steps", "512", "--out", str(other)]) == 0
    assert not all(np.array_equal(a, b) for a, b in zip(_params(trained), _params(other), strict=True))


def test_a_rerun_asking_for_more_steps_resumes_and_other_settings_are_refused(tmp_path, capsys):
    out = tmp_path / "run"
    assert cli.main([*BASE, "--steps", "256", "--out", str(out)]) == 0
    assert cli.main([*BASE, "--steps", "512", "--out", str(out)]) == 0
    assert "resuming" in capsys.readouterr().out
    record = json.loads((out / "train.json").read_text())
    assert record["steps_done"] == 512 and record["resumes"] == 1
    one_line_error(capsys, ["train", "chef-world-trio", "--human", "expert", "--envs", "2", "--seed", "3", "--steps",
                            "512", "--out", str(out)], "other settings (human)")


@pytest.mark.parametrize("argv, message", [
    (["--steps", "0"], "--steps must be in"),
    (["--algo", "dqn"], "--algo must be one of ppo"),
    (["--envs", "99"], "--envs must be in"),
])
def test_bad_training_input_is_one_line(tmp_path, capsys, argv, message):
    one_line_error(capsys, [*BASE, "--out", str(tmp_path / "x"), *argv], message)


def test_the_learner_is_shown_history_rewards_masks_and_statuses_never_theta():
    """What the learner reads during training, captured from its own rollouts: the observation's
    keys are the History's and nothing else, and info carries only what the environment documents,
    so no path hands it θ (its only channels are H's moves and the rewards, as any robot's)."""
    from sb3_contrib import MaskablePPO
    from stable_baselines3.common.callbacks import BaseCallback

    from cirl_mujoco.learning.ppo import _vector_env

    seen = {"obs": set(), "info": set()}

    class Spy(BaseCallback):
        def _on_step(self):
            seen["obs"] |= set(self.locals["new_obs"])
            for info in self.locals["infos"]:
                seen["info"] |= set(info)
            return True

    venv = _vector_env("chef-world-shared", "population", False, 0, 0, 2, None, None)
    MaskablePPO("MultiInputPolicy", venv, n_steps=64, batch_size=64, n_epochs=1, seed=0, device="cpu").learn(
        256, callback=Spy())
    assert seen["obs"] == {"t", "state", "human_actions", "robot_actions"}
    documented = {"statuses", "action_mask", "return", "physics_failed"}
    assert seen["info"] - documented <= {"terminal_observation", "TimeLimit.truncated"}, seen["info"]


def test_a_learned_robot_is_scored_like_any_robot_and_a_retrained_one_afresh(trained, tmp_path, capsys):
    out = tmp_path / "ev"
    argv = ["evaluate", "chef-world-trio", "--robot", f"ppo:{trained}", "--human", "expert", "--episodes", "8",
            "--abstract", "--out", str(out)]
    assert cli.main(argv) == 0
    result = json.loads((out / "evaluate.json").read_text())
    assert result["robot"] == f"ppo:{trained}" and result["summary"]["normalized_score"]["mean"] is not None
    (trained / "episodes.csv").write_text((trained / "episodes.csv").read_text() + "0,0.0\n")  # the folder changed
    capsys.readouterr()
    assert cli.main(argv) == 0
    assert "found 32 of 40 episodes done" in capsys.readouterr().err  # the references only
    assert cli.main(["evaluate", "office-supplies", "--robot", f"ppo:{trained}", "--human", "rational",
                     "--episodes", "2", "--abstract", "--out", str(tmp_path / "office")]) == 2
    assert "trained on chef-world-trio-v1, not on office-supplies-v1" in capsys.readouterr().err
    assert cli.main(["evaluate", "chef-world-trio", "--robot", "ppo:", "--episodes", "2", "--abstract"]) == 2
    assert "is not a folder that `cirl-mujoco train` wrote" in capsys.readouterr().err


@pytest.mark.parametrize("record, message", [
    ("{oops", "is not a run record that train wrote"),
    ('{"steps_done": 5}', "config, steps_done and resumes expected"),
    ("[]", "config, steps_done and resumes expected"),
])
def test_a_damaged_run_folder_is_one_line(tmp_path, capsys, record, message):
    out = tmp_path / "run"
    out.mkdir()
    (out / "train.json").write_text(record)
    (out / "model.zip").write_bytes(b"not a zip")
    one_line_error(capsys, [*BASE, "--steps", "256", "--out", str(out)], message)


def test_a_damaged_model_or_a_missing_one_is_refused_not_restarted(trained, tmp_path, capsys):
    import shutil

    out = tmp_path / "copy"
    shutil.copytree(trained, out)
    (out / "model.zip").write_bytes(b"truncated")
    assert cli.main([*BASE, "--steps", "1024", "--out", str(out)]) == 2
    assert "cannot be resumed" in capsys.readouterr().err
    (out / "model.zip").unlink()
    assert cli.main([*BASE, "--steps", "1024", "--out", str(out)]) == 2
    assert "holds a run record but no model.zip" in capsys.readouterr().err


def test_a_model_plays_only_the_game_it_was_trained_on_scene_settings_aside(trained, tmp_path, capsys):
    evaluate = ["evaluate", "chef-world-trio", "--human", "rational", "--episodes", "1", "--abstract", "--split",
                "validation"]
    one_line_error(capsys, [*evaluate, "--robot", f"ppo:{trained}", "--set", "game.discount=0.9",
                            "--out", str(tmp_path / "a")], "game.discount = 0.95 in training, 0.9 here")
    other = tmp_path / "discount"
    assert cli.main([*BASE, "--steps", "256", "--set", "game.discount=0.9", "--out", str(other)]) == 0
    one_line_error(capsys, [*evaluate, "--robot", f"ppo:{other}", "--out", str(tmp_path / "b")],
                   "game.discount = 0.9 in training, 0.95 here")
    one_line_error(capsys, ["evaluate", "chef-world-shared", "--robot", f"ppo:{other}", "--episodes", "1",
                            "--abstract", "--set", "game.discount=0.9"],
                   "trained on chef-world-trio-v1, not on chef-world-shared-v1")
    assert cli.main([*evaluate, "--robot", f"ppo:{other}", "--set", "game.discount=0.9", "--out",
                     str(tmp_path / "c")]) == 0  # the game it was trained on
    # Scene and episode settings are no mismatch: a model of the abstraction plays a changed scene in physics.
    assert cli.main(["run", "chef-world-trio", "--robot", f"ppo:{trained}", "--human", "rational", "--set",
                     "scene.randomization.level=hard", "--step-timeout", "10", "--json",
                     str(tmp_path / "run.json")]) == 0
    assert json.loads((tmp_path / "run.json").read_text())["physics"] is True


def test_a_record_and_a_model_that_do_not_belong_together_are_refused_in_one_line(trained, tmp_path, capsys):
    import shutil

    folder = tmp_path / "mixed"
    shutil.copytree(trained, folder)
    shutil.copy("baselines/ppo/chef-world-shared/model.zip", folder / "model.zip")  # another task's spaces
    one_line_error(capsys, ["evaluate", "chef-world-trio", "--robot", f"ppo:{folder}", "--episodes", "1",
                            "--abstract"], "observation or action space is not the one this model was trained with")


@pytest.mark.parametrize("task", ["office-supplies-rounds", "chef-world-shared", "chef-world-trio",
                                  "goal-reaching-k10"])
def test_the_committed_baseline_models_load_and_play(task, tmp_path):
    out = tmp_path / "ev"
    assert cli.main(["evaluate", task, "--robot", f"ppo:baselines/ppo/{task}", "--human", "population",
                     "--episodes", "2", "--abstract", "--split", "validation", "--out", str(out)]) == 0
    episodes = json.loads((out / "evaluate.json").read_text())["episodes"]
    assert len(episodes) == 2 and all(isinstance(e["return"], float) for e in episodes)
