"""Learned robots played through the plug-in protocol: `ppo:DIR`, a policy `cirl-mujoco train` wrote.

`ppo:DIR` names the model in DIR/model.zip (sb3-contrib's MaskablePPO) and the run record beside
it (DIR/train.json: which task it was trained on). The registry treats it as an outside agent: it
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
        if self.history.space != self.model.observation_space:
            raise ValueError("the task's observation space is not the one this model was trained with")

    def act(self, observation: Observation) -> int:
        from cirl_mujoco.envs.masks import robot_action_mask

        arrays = self.history.observe(observation)
        mask = robot_action_mask(self.game, self.history.current_state)
        action, _ = self.model.predict(arrays, deterministic=True, action_masks=mask)
        return int(np.asarray(action).reshape(()))
