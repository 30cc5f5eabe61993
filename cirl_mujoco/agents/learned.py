"""Learned robots played through the plug-in protocol: `ppo:DIR`, a policy `cirl-mujoco train` wrote.

`ppo:DIR` names the model in DIR/model.zip (sb3-contrib's MaskablePPO) and the run record beside
it (DIR/train.json: which task, with which `--set` overrides, it was trained on). Before any episode,
`check_task` refuses in one line a task whose game is not that one: another task, or a game
setting (anything outside the spec's `scene` and `episode` tables) that differs; the sandbox then
refuses a model whose observation or action space is not the task's (a folder whose record and
model do not belong together). Scene and physics settings are no mismatch (a model trained on the
abstraction is meant to play in physics), nor are the `episode` table's (who plays, timeouts, ε):
the human model it plays with is the evaluation's choice. The registry treats it as an outside agent: it
is built and played in a sandbox of its own (agents/sandbox.py), told only TaskInfo and
Observations, and its rows are keyed by a fingerprint of this code and of everything in DIR, so a
model retrained into the same folder is scored afresh. It sees exactly what it saw in training:
envs/history.History's arrays of everything R observed so far, and the mask of envs/masks.py, so
a model trained on the abstraction plays in physics unchanged (that gap is measured, not assumed).
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from cirl_mujoco.agents.protocol import Observation, TaskInfo

PREFIX = "ppo:"
MODEL_FILE, RECORD_FILE = "model.zip", "train.json"


def checkpoint_of(name: str) -> str | None:
    """DIR of a `ppo:DIR` name, or None when the name is not one."""
    return name[len(PREFIX):] if name.startswith(PREFIX) else None


def check_checkpoint(folder: str) -> dict:
    """The run record of a trained folder; a folder that is not one is a ValueError in one line."""
    path = Path(folder)
    if not folder or not (path / MODEL_FILE).is_file() or not (path / RECORD_FILE).is_file():
        raise ValueError(f"'{folder}' is not a folder that `cirl-mujoco train` wrote "
                         f"({MODEL_FILE} and {RECORD_FILE} expected)")
    return json.loads((path / RECORD_FILE).read_text())


def check_task(name: str, task) -> None:
    """For a robot `ppo:DIR` (any other name passes): a UserError naming how `task` (loaded with its
    overrides) differs from the game the model in DIR was trained on (see the module docstring)."""
    from cirl_mujoco.domains import registry
    from cirl_mujoco.errors import UserError

    folder = checkpoint_of(name)
    if folder is None:
        return
    try:
        record = check_checkpoint(folder)
    except (ValueError, OSError) as err:
        raise UserError(f"robot '{name}': {err}") from None
    config = record.get("config") if isinstance(record, dict) else None
    if not (isinstance(config, dict) and isinstance(config.get("overrides"), dict)):
        raise UserError(f"robot '{name}': {Path(folder) / RECORD_FILE} is not a run record that train wrote "
                        "(its config and overrides expected)")
    trained_on = record.get("task")
    if trained_on != task.name:
        raise UserError(f"robot '{name}': this model was trained on {trained_on}, not on {task.name}")
    trained = registry.load(trained_on, seed=0, overrides=config["overrides"] or None)
    differences = [f"{key} = {was!r} in training, {now!r} here"
                   for key, was, now in _differences(game_settings(trained.config), game_settings(task.config))]
    if differences:
        raise UserError(f"robot '{name}' was trained on another {task.name} game: {'; '.join(differences)}")


def game_settings(config: dict) -> dict:
    """The part of a task's resolved config that makes the game a policy sees: all but `scene`
    (physics) and `episode` (who plays, timeouts, the noise robots assume)."""
    return {k: v for k, v in config.items() if k not in ("scene", "episode")}


def _differences(a: dict, b: dict, prefix: str = "") -> list[tuple[str, object, object]]:
    """(dotted key, a's value, b's value) wherever the nested dicts differ (a missing key: None)."""
    out = []
    for key in sorted(set(a) | set(b)):
        x, y = a.get(key), b.get(key)
        if isinstance(x, dict) and isinstance(y, dict):
            out.extend(_differences(x, y, f"{prefix}{key}."))
        elif x != y:
            out.append((f"{prefix}{key}", x, y))
    return out


class PPORobot:
    """A MaskablePPO policy as a robot: deterministic (the most probable unmasked action)."""

    def __init__(self, checkpoint: str, device: str = "cpu"):
        import torch
        from sb3_contrib import MaskablePPO

        torch.set_num_threads(1)
        self.record = check_checkpoint(checkpoint)
        self.model = MaskablePPO.load(str(Path(checkpoint) / MODEL_FILE), device=device)
        self.history = None

    def reset(self, info: TaskInfo) -> None:
        from cirl_mujoco.envs.history import History

        trained_on = self.record.get("task")
        if trained_on != info.task:
            raise ValueError(f"this model was trained on {trained_on}, not on {info.task}")
        self.game = info.game
        self.history = History(info.game)
        actions = info.game.num_robot_actions
        if self.history.space != self.model.observation_space or actions != self.model.action_space.n:
            raise ValueError("the task's observation or action space is not the one this model was trained with")

    def act(self, observation: Observation) -> int:
        from cirl_mujoco.envs.masks import robot_action_mask

        arrays = self.history.observe(observation)
        mask = robot_action_mask(self.game, self.history.current_state)
        action, _ = self.model.predict(arrays, deterministic=True, action_masks=mask)
        return int(np.asarray(action).reshape(()))
