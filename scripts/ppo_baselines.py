"""The PPO baselines of the README: train one MaskablePPO robot per default task against the
population, then score it on the test split beside irl and cirl-exact, on the abstraction and in
physics (the model was trained on the abstraction: the physics column is that gap).

    .venv/bin/python scripts/ppo_baselines.py [--steps 100000] [--episodes 100] [--physics-episodes 20]
        [--models baselines/ppo] [--out out/ppo-baselines] [--json out/ppo_baselines.json]

Training resumes or is skipped where `--models`/TASK already holds a finished run (the committed
models in baselines/ppo are those the README reports); every evaluation resumes from `--out`.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

from cirl_mujoco import cli
from cirl_mujoco.experiments.leaderboard import DEFAULT_TASKS

ROBOTS = ("irl", "bayes", "cirl-exact")


def evaluate(task: str, robot: str, episodes: int, physics: bool, out: Path) -> dict | None:
    folder = out / f"{task}-{robot.replace(':', '_').replace('/', '_')}-{'physics' if physics else 'abstract'}"
    argv = ["evaluate", task, "--robot", robot, "--human", "population", "--episodes", str(episodes),
            "--workers", "2", "--out", str(folder), *([] if physics else ["--abstract"])]
    if cli.main(argv) != 0:
        return None  # a robot that does not play the task (cirl-exact on goal reaching): said on stderr
    summary = json.loads((folder / "evaluate.json").read_text())["summary"]
    return {"normalized_score": summary["normalized_score"], "return": summary["return"]["mean"],
            "wall_seconds": summary["wall_seconds"]}


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=100_000)
    parser.add_argument("--episodes", type=int, default=100)
    parser.add_argument("--physics-episodes", type=int, default=20)
    parser.add_argument("--models", default="baselines/ppo")
    parser.add_argument("--out", default="out/ppo-baselines")
    parser.add_argument("--curves", default="docs/ppo_curves.png", help="the learning curves' figure")
    parser.add_argument("--json")
    args = parser.parse_args(argv)
    models, out = Path(args.models), Path(args.out)
    figures = {}
    for task in DEFAULT_TASKS:
        model = models / task
        start = time.perf_counter()
        if cli.main(["train", task, "--algo", "ppo", "--human", "population", "--steps", str(args.steps),
                     "--seed", "0", "--out", str(model)]) != 0:
            return 2
        record = json.loads((model / "train.json").read_text())
        row = {"train": {"steps": record["steps_done"], "wall_seconds": record["wall_seconds"],
                         "this_run_seconds": time.perf_counter() - start}}
        for robot in (f"ppo:{model}", *ROBOTS):
            name = "ppo" if robot.startswith("ppo:") else robot
            row[name] = {"abstract": evaluate(task, robot, args.episodes, False, out)}
            if name == "ppo":
                row[name]["physics"] = evaluate(task, robot, args.physics_episodes, True, out)
        figures[task] = row
        print(json.dumps({task: row}, indent=1), flush=True)
    curves(models, Path(args.curves))
    if args.json:
        Path(args.json).write_text(json.dumps(figures, indent=2))
    return 0


def curves(models: Path, path: Path) -> None:
    """One panel per default task: its model's learning curve (learning/ppo.learning_curve)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from cirl_mujoco.learning.ppo import learning_curve

    fig, axes = plt.subplots(1, len(DEFAULT_TASKS), figsize=(4 * len(DEFAULT_TASKS), 3))
    for ax, task in zip(axes, DEFAULT_TASKS, strict=True):
        ax.plot(*learning_curve(models / task))
        ax.set_title(task, fontsize=9)
        ax.set_xlabel("training steps")
    axes[0].set_ylabel("episode return (train split)")
    fig.suptitle("PPO (MaskablePPO) against the population, on the abstraction", fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)

if __name__ == "__main__":
    sys.exit(main())
