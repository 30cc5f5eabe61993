"""Environment throughput a learner gets: steps per second on the abstraction, random legal actions.

For each task, one process and one thread (torch and BLAS held to one), the Gymnasium environment
(`physics=False`, its default human model, or `--human`) is stepped with uniformly random unmasked
actions for `--seconds` of the process's CPU time, resets included; the figure is steps per CPU
second (on a machine shared with other jobs, wall time would count the time others held the core;
on an idle one the two agree). An action is the legal action a
uniform from a block drawn in advance points at (uniform over the unmasked actions; drawing each
with Generator.choice cost the loop about as much as a fast environment's step). The baseline in
the same run is the same loop over a trivial Gymnasium environment made as gymnasium.make makes
the tasks (a Discrete(5) observation and action, an all-true mask in its info, one reset every 6
steps), so a slow machine shows as a lower baseline, not as a slower benchmark. Overcooked-AI's
Python environment, stepped with random joint actions on cramped_room for as much CPU time, is
measured in the same run by scripts/overcooked_steps.py under `--overcooked-python`, an interpreter
of a separate environment that has it (it pins numpy below 2, so it is not a dependency; that
script's docstring says how to make one).

    .venv/bin/python scripts/bench_envs.py [--seconds 3] [--human rational] [--json out/bench_envs.json]
        [--overcooked-python .venv-overcooked/bin/python]
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import time
from pathlib import Path

os.environ.setdefault("OMP_NUM_THREADS", "1")

import gymnasium  # noqa: E402
import numpy as np  # noqa: E402

TASKS = ("office-supplies", "office-supplies-rounds", "chef-world", "chef-world-shared", "chef-world-trio",
         "goal-reaching", "goal-reaching-k10")
TRIVIAL = "cirl_bench/Trivial-v0"
BLOCK = 1 << 16  # uniforms drawn at once


class _Trivial(gymnasium.Env):
    observation_space = gymnasium.spaces.Discrete(5)
    action_space = gymnasium.spaces.Discrete(5)
    mask = np.ones(5, dtype=bool)

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        self.t = 0
        return 0, {"action_mask": self.mask.copy()}

    def step(self, action):
        self.t += 1
        return int(action), 0.0, self.t >= 6, False, {"action_mask": self.mask.copy()}


def rate(env, seconds: float) -> float:
    rng = np.random.default_rng(0)
    uniforms, k = rng.random(BLOCK), 0
    _, info = env.reset(seed=0)
    steps, start = 0, time.process_time()
    while time.process_time() - start < seconds:
        legal = np.flatnonzero(info["action_mask"])
        _, _, terminated, truncated, info = env.step(int(legal[int(uniforms[k] * legal.size)]))
        k = (k + 1) % BLOCK
        if k == 0:
            uniforms = rng.random(BLOCK)
        steps += 1
        if terminated or truncated:
            _, info = env.reset()
    return steps / (time.process_time() - start)


def overcooked(seconds: float, python: str | None) -> float | None:
    """Overcooked-AI's steps per CPU second from its own interpreter (None: not asked for)."""
    if python is None:
        return None
    script = Path(__file__).with_name("overcooked_steps.py")
    done = subprocess.run([python, str(script), str(seconds)], capture_output=True, text=True, check=False)
    if done.returncode != 0:
        raise SystemExit(f"bench_envs: error: {python} {script.name} failed: {done.stderr.strip().splitlines()[-1:]}")
    return float(done.stdout.split()[-1])


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=3.0)
    parser.add_argument("--human", help="human model (default: each spec's)")
    parser.add_argument("--json")
    parser.add_argument("--overcooked-python", help="an interpreter with overcooked-ai installed")
    args = parser.parse_args(argv)
    from threadpoolctl import threadpool_limits

    import cirl_mujoco
    from cirl_mujoco.envs.gym_env import gym_id

    gymnasium.register(TRIVIAL, entry_point=_Trivial, max_episode_steps=6)
    figures = {"baseline (trivial env)": rate(gymnasium.make(TRIVIAL), args.seconds)}
    with threadpool_limits(1):
        for task in TASKS:
            kwargs = {"physics": False} | ({"human": args.human} if args.human else {})
            env = gymnasium.make(gym_id(cirl_mujoco.load(task).name), **kwargs)
            figures[task] = rate(env, args.seconds)
    figures["overcooked-ai cramped_room"] = overcooked(args.seconds, args.overcooked_python)
    base = figures["baseline (trivial env)"]
    for name, value in figures.items():
        shown = ("not measured (--overcooked-python)" if value is None
                 else f"{value:10,.0f} steps/s  ({value / base:.3f} of the baseline)")
        print(f"{name:32s} {shown}")
    if args.json:
        with open(args.json, "w") as fh:
            json.dump(figures, fh, indent=2)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
