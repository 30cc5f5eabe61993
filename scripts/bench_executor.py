"""Where the executor's time goes in R's actions: the share of its CPU time spent inside mj_step.

Runs --episodes office episodes (the spec's agents) and times, in this thread's CPU time, every
executor run of R's plans and every mj_step call inside it (the executor's module reference to
mujoco is wrapped for this run only). The physics share, CPU in mj_step over CPU in the executor,
is 1 for an executor that costs nothing beyond physics; being a ratio of two times taken in the same
control updates, it moves little with the machine's load, where rates a minute apart do not.
Prints the share, the executor's and mj_step's physics steps per CPU second, the median CPU
seconds of a whole episode (scene build included), and the median CPU time of one arm update
(CartesianArm.apply, timed the same way; the median, so the process's first call, which loads the
compiled law, does not count). Run against another checkout with PYTHONPATH=that checkout.
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import time

os.environ.setdefault("MUJOCO_GL", "egl")

import mujoco  # noqa: E402

import cirl_mujoco  # noqa: E402
from cirl_mujoco.sim import controllers  # noqa: E402
from cirl_mujoco.sim import executor as executor_module  # noqa: E402


class _TimedMujoco:
    """mujoco, with mj_step timed into `seconds`."""

    def __init__(self):
        self.seconds = 0.0

    def __getattr__(self, name):
        return getattr(mujoco, name)

    def mj_step(self, model, data, nstep=1):
        start = time.thread_time()
        mujoco.mj_step(model, data, nstep=nstep)
        self.seconds += time.thread_time() - start


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--episodes", type=int, default=5)
    parser.add_argument("--task", default="office-supplies")
    args = parser.parse_args(argv)
    timed = _TimedMujoco()
    executor_module.mujoco = timed
    totals = {"physics": 0.0, "executor": 0.0, "steps": 0}
    run = executor_module.Executor.run

    def timed_run(executor, plan, recorder=None):
        physics, start = timed.seconds, time.thread_time()
        result = run(executor, plan, recorder)
        if plan.actor == "robot":
            totals["executor"] += time.thread_time() - start
            totals["physics"] += timed.seconds - physics
            totals["steps"] += result.steps
        return result

    executor_module.Executor.run = timed_run
    arm_updates = []
    apply = controllers.CartesianArm.apply

    def timed_apply(arm, t_now):
        start = time.thread_time_ns()
        apply(arm, t_now)
        arm_updates.append(time.thread_time_ns() - start)

    controllers.CartesianArm.apply = timed_apply
    episodes = []
    for seed in range(args.episodes):
        task = cirl_mujoco.load(args.task, seed=seed)
        start = time.process_time()
        task.run_episode(record=False)
        episodes.append(time.process_time() - start)
    share = totals["physics"] / totals["executor"]
    print(f"{args.task}, {args.episodes} episodes: physics share of the executor's CPU in R's actions {share:.3f}; "
          f"executor {totals['steps'] / totals['executor']:,.0f} steps per CPU second, mj_step alone "
          f"{totals['steps'] / totals['physics']:,.0f}; episode CPU median {statistics.median(episodes):.3f} s; "
          f"arm update CPU median {statistics.median(arm_updates) / 1000:.1f} µs (n={len(arm_updates):,}); "
          f"load average {os.getloadavg()[0]:.2f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
