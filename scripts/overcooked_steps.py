"""Overcooked-AI's Python environment stepped with random joint actions: steps per second, one line.

Run by scripts/bench_envs.py (`--overcooked-python PYTHON`) under an interpreter that has
Overcooked-AI installed, so the reference figure comes from the same run and machine as ours. It is
not a dependency of the project; a separate environment holds it (the README says how):

    python3.11 -m venv .venv-overcooked
    .venv-overcooked/bin/pip install overcooked-ai==1.1.0 scipy "numpy<2"

`python scripts/overcooked_steps.py SECONDS [LAYOUT]` plays cramped_room (horizon 400, the layout
of Overcooked-AI's human data) with one seeded random generator and prints steps per CPU second
(as bench_envs measures its own).
"""

from __future__ import annotations

import random
import sys
import time

from overcooked_ai_py.mdp.actions import Action
from overcooked_ai_py.mdp.overcooked_env import OvercookedEnv
from overcooked_ai_py.mdp.overcooked_mdp import OvercookedGridworld


def steps_per_second(seconds: float, layout: str = "cramped_room") -> float:
    env = OvercookedEnv.from_mdp(OvercookedGridworld.from_layout_name(layout), horizon=400)
    rng, actions = random.Random(0), Action.ALL_ACTIONS
    env.reset()
    steps, start = 0, time.process_time()
    while time.process_time() - start < seconds:
        _, _, done, _ = env.step((rng.choice(actions), rng.choice(actions)))
        steps += 1
        if done:
            env.reset()
    return steps / (time.process_time() - start)


if __name__ == "__main__":
    print(f"{steps_per_second(float(sys.argv[1]), *sys.argv[2:3]):.1f}")
