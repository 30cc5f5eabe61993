"""Play whose answer is known: episodes played by softmax humans of given β, as play records.

What a fit must get back before it is trusted with people: each participant here is the softmax
human model (agents/imperfect.SoftmaxExpertHuman) at a β of its own, playing consecutive episodes
of a split (participant i the i-th block of `episodes` indices, so no two share an episode) with a
robot, on the abstract game or in physics; the records are exactly what `evaluate --record-play`
writes for those episodes (tests/test_fit_human.py, scripts/fit_human_recovery.py).
"""

from __future__ import annotations

from cirl_mujoco.domains import registry
from cirl_mujoco.play.record import PlayCapture
from cirl_mujoco.splits import episode_seed


def softmax_play(task_name: str, betas: dict[str, float], episodes: int, robot: str = "irl", split: str = "train",
                 physics: bool = False, first: int = 0) -> list[tuple[str, dict]]:
    """(label, record) of `episodes` episodes per participant {id: β}, from index `first` on."""
    records = []
    base = registry.load(task_name, seed=0)
    for block, (participant, beta) in enumerate(betas.items()):
        agents = base.agents(robot, "softmax", beta)
        for i in range(first + block * episodes, first + (block + 1) * episodes):
            root = episode_seed(split, i)
            task = registry.load(task_name, seed=root)
            capture = PlayCapture(split, i, False, {}, "softmax", beta, participant=participant)
            task.run_episode(**task.episode_options(root), physics=physics, record=False, agents=agents, play=capture)
            records.append((f"{participant}:{i}", capture.records[0]))
    return records
