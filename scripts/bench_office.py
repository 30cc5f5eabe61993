"""Office-supply physics figures: episode wall time, executor vs raw mj_step, Rerun logging share.

Prints, and with --json writes:
- episode_wall_s: median wall time of one whole physical episode (scene build included) without
  logging, over --episodes seeds (nominal randomization, the spec's defaults);
- executor_steps_per_s: median over those episodes of the physics steps per second of executor
  wall time inside R's actions (every control update, the Cartesian IK, the carry checks);
- raw_steps_per_s: bare mj_step(nstep=...) on the same compiled model from a state captured while
  the Jaco carries a crate in its fingers (contacts on: their number is printed), in the same run;
- logging_share: median over logged episodes of (wall time inside the Rerun recording) / (that
  episode's wall time). A logged episode records frames and writes the full .rrd;
- resting_sleep_steps_per_s / resting_awake_steps_per_s: raw mj_step on the scene at rest with
  MuJoCo's island sleeping on (as shipped) and off, in the same run;
- the same executor and raw figures in this thread's CPU time (executor_cpu_steps_per_s,
  raw_cpu_steps_per_s, executor_to_raw_cpu): on a machine shared with other work, wall-clock rates
  measured a minute apart see different loads, CPU time does not (R's executor runs are timed by
  wrapping Executor.run here).
Targets from the issues: episode ≤ 1 s, executor_to_raw ≥ 0.8 with contacts on, logging_share < 0.25.
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import tempfile
import time
from pathlib import Path

os.environ.setdefault("MUJOCO_GL", "egl")

import mujoco  # noqa: E402

import cirl_mujoco  # noqa: E402
from cirl_mujoco.results import package_versions, write_json  # noqa: E402
from cirl_mujoco.sim.executor import Executor, raw_steps_per_second  # noqa: E402


class RobotCPU:
    """Thread CPU time and physics steps of R's executor runs, by wrapping Executor.run."""

    def __init__(self):
        self.seconds, self.steps = 0.0, 0
        self._run = Executor.run
        cpu = self

        def run(executor, plan, recorder=None):
            start = time.thread_time()
            result = cpu._run(executor, plan, recorder)
            if plan.actor == "robot":
                cpu.seconds += time.thread_time() - start
                cpu.steps += result.steps
            return result

        Executor.run = run


def carry_state(task) -> tuple:
    """(scene, state) with the state copied when the Jaco first holds a crate 8 cm above the table."""
    captured = {}

    def observer(executor):
        held = executor.carried.get("arm")
        if held is not None and "state" not in captured and executor.scene.item_pos(held.item)[2] > 0.08:
            d = executor.scene.data
            captured["scene"] = executor.scene
            captured["state"] = (d.qpos.copy(), d.qvel.copy(), d.ctrl.copy(), d.mocap_pos.copy(), d.eq_active.copy())

    task.run_episode(theta=0.9, human="expert", robot="irl", record=False, observer=observer)
    return captured["scene"], captured["state"]


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--episodes", type=int, default=5)
    parser.add_argument("--theta", type=float, default=0.49)
    parser.add_argument("--human", default="best-response")
    parser.add_argument("--json", metavar="PATH")
    args = parser.parse_args(argv)

    plain, logged, shares, step_rates, cpu_rates = [], [], [], [], []
    robot_cpu = RobotCPU()
    with tempfile.TemporaryDirectory() as tmp:
        for seed in range(args.episodes):
            task = cirl_mujoco.load("office-supplies", seed=seed)
            seconds, steps = robot_cpu.seconds, robot_cpu.steps
            r = task.run_episode(theta=args.theta, human=args.human, record=False)
            plain.append(r["wall_seconds"])
            step_rates.append(r["robot_steps_per_second"])
            cpu_rates.append((robot_cpu.steps - steps) / (robot_cpu.seconds - seconds))
            r = task.run_episode(theta=args.theta, human=args.human, rrd=Path(tmp) / f"ep{seed}.rrd")
            logged.append(r["wall_seconds"])
            shares.append(r["logging_seconds"] / r["wall_seconds"])
    scene, (qpos, qvel, ctrl, mocap, eq) = carry_state(cirl_mujoco.load("office-supplies", seed=0))
    d = scene.data
    d.qpos[:], d.qvel[:], d.ctrl[:], d.mocap_pos[:], d.eq_active[:] = qpos, qvel, ctrl, mocap, eq
    mujoco.mj_forward(scene.model, d)
    contacts = int(d.ncon)
    raw = statistics.median(raw_steps_per_second(scene, steps=2000) for _ in range(3))
    raw_cpu = statistics.median(raw_steps_per_second(scene, steps=2000, clock=time.thread_time) for _ in range(3))
    resting = {}
    for sleep in (True, False):
        config = cirl_mujoco.load("office-supplies", seed=0, overrides={"scene": {"physics": {"sleep": sleep}}})
        at_rest = config.build_scene(0)
        mujoco.mj_step(at_rest.model, at_rest.data, nstep=500)  # long enough for the items to fall asleep
        resting[sleep] = statistics.median(raw_steps_per_second(at_rest, steps=3000) for _ in range(3))
    episode = statistics.median(plain)
    executor = statistics.median(step_rates)
    figures = {
        "episode_wall_s": episode,
        "executor_steps_per_s": executor,
        "raw_steps_per_s": raw,
        "raw_contacts": contacts,
        "executor_to_raw": executor / raw,
        "logging_share": statistics.median(shares),
        "logged_episode_wall_s": statistics.median(logged),
        "resting_sleep_steps_per_s": resting[True],
        "resting_awake_steps_per_s": resting[False],
        "executor_cpu_steps_per_s": statistics.median(cpu_rates),
        "raw_cpu_steps_per_s": raw_cpu,
        "executor_to_raw_cpu": statistics.median(cpu_rates) / raw_cpu,
        "load_average": os.getloadavg(),
    }
    print(f"episode wall (median of {args.episodes} seeds, no logging): {episode:.3f} s   [target ≤ 1 s]")
    print(f"episode wall with Rerun logging:                  {figures['logged_episode_wall_s']:.3f} s")
    print(f"executor physics steps/s in R's actions:           {executor:,.0f}")
    print(f"raw mj_step steps/s, same model, mid-carry state:  {raw:,.0f}  ({contacts} contacts)")
    print(f"executor / raw:                                    {figures['executor_to_raw']:.3f}   [target ≥ 0.8]")
    print(f"the same in CPU time: executor {figures['executor_cpu_steps_per_s']:,.0f}, raw {raw_cpu:,.0f} steps/s: "
          f"{figures['executor_to_raw_cpu']:.3f}")
    print(f"logging share of a logged episode:                 {figures['logging_share']:.3f}   [floor < 0.25]")
    print(f"raw mj_step at rest, island sleeping on / off:     {resting[True]:,.0f} / {resting[False]:,.0f}"
          f"  ({resting[True] / resting[False]:.1f}x)")
    print("load average (1, 5, 15 min) at the end: " + ", ".join(f"{v:.2f}" for v in figures["load_average"]))
    if args.json:
        write_json(args.json, {**figures, "episodes": args.episodes, "versions": package_versions()})
        print(f"wrote {args.json}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
