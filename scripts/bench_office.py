"""Office-supply physics figures: episode wall time, executor vs raw mj_step, Rerun logging share.

Prints, and with --json writes, {"episode_wall_s", "executor_steps_per_s", "raw_steps_per_s",
"executor_to_raw", "logging_share"}:
- episode_wall_s: median wall time of one whole physical episode (scene build included) without
  logging, over --episodes runs;
- executor_steps_per_s: physics steps per second of executor wall time inside those episodes;
- raw_steps_per_s: bare mj_step(nstep=...) on the same compiled model, in the same run;
- logging_share: median over logged episodes of (wall time inside the Rerun recording: opening,
  scene geometry, bulk transform/path/count sends, beliefs, decisions, final flush) / (that
  episode's wall time). A logged episode records frames and writes the full .rrd.
The logged episodes' median wall time is printed too: its excess over the unlogged median also holds
the frame sampling and Rerun's writer thread competing for the CPU.
Floors from issue 2: episode < 5 s, executor_to_raw ≥ 0.5, logging_share < 0.25.
"""

from __future__ import annotations

import argparse
import os
import statistics
import sys
import tempfile
from pathlib import Path

os.environ.setdefault("MUJOCO_GL", "egl")

import cirl_mujoco  # noqa: E402
from cirl_mujoco.results import package_versions, write_json  # noqa: E402
from cirl_mujoco.sim.executor import raw_steps_per_second  # noqa: E402


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--episodes", type=int, default=5)
    parser.add_argument("--theta", type=float, default=0.49)
    parser.add_argument("--human", default="best-response")
    parser.add_argument("--json", metavar="PATH")
    args = parser.parse_args(argv)

    task = cirl_mujoco.load("office-supplies", seed=0)
    plain, logged, shares, step_rates = [], [], [], []
    with tempfile.TemporaryDirectory() as tmp:
        for i in range(args.episodes):
            r = task.run_episode(theta=args.theta, human=args.human, record=False)
            plain.append(r["wall_seconds"])
            step_rates.append(r["steps_per_second"])
            r = task.run_episode(theta=args.theta, human=args.human, rrd=Path(tmp) / f"ep{i}.rrd")
            logged.append(r["wall_seconds"])
            shares.append(r["logging_seconds"] / r["wall_seconds"])
    scene = task.scene
    raw = statistics.median(raw_steps_per_second(scene, steps=4000) for _ in range(3))
    episode = statistics.median(plain)
    executor = statistics.median(step_rates)
    with_log = statistics.median(logged)
    figures = {
        "episode_wall_s": episode,
        "executor_steps_per_s": executor,
        "raw_steps_per_s": raw,
        "executor_to_raw": executor / raw,
        "logging_share": statistics.median(shares),
        "logged_episode_wall_s": with_log,
    }
    print(f"episode wall (median of {args.episodes}, no logging): {episode:.3f} s   [floor < 5 s]")
    print(f"episode wall with Rerun logging:                 {with_log:.3f} s")
    print(f"executor physics steps/s:                        {executor:,.0f}")
    print(f"raw mj_step steps/s, same model:                 {raw:,.0f}")
    print(f"executor / raw:                                  {figures['executor_to_raw']:.3f}   [floor ≥ 0.5]")
    print(f"logging share of a logged episode:               {figures['logging_share']:.3f}   [floor < 0.25]")
    if args.json:
        write_json(args.json, {**figures, "episodes": args.episodes, "versions": package_versions()})
        print(f"wrote {args.json}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
