"""`cirl-mujoco evaluate TASK --robot R --human H --episodes N`: the benchmark's score for one robot.

See experiments/evaluate.py. The episodes run in this process, in --workers local processes, or as
Ray tasks (--executor ray [--address CLUSTER]); the rows are the same bits whichever.
"""

from __future__ import annotations

from pathlib import Path

from cirl_mujoco.errors import UserError
from cirl_mujoco.results import check_output_path, write_json

MAX_EPISODES = 100_000


def add_runner_options(p) -> None:
    """--workers, --executor, --address: where the units of a many-episode command run."""
    p.add_argument("--workers", type=int, default=1, help="worker processes (local) or CPUs (a local Ray runtime)")
    p.add_argument("--executor", default="local", help="where episodes run: local or ray")
    p.add_argument("--address", help="with --executor ray: an existing Ray cluster's address")


def register(subparsers) -> None:
    p = subparsers.add_parser("evaluate", help="score a robot against a human model on a task (resumable)")
    p.add_argument("task", help="task name (see `cirl-mujoco list`)")
    p.add_argument("--robot", required=True, help="robot: a name from `cirl-mujoco list`, or module:attr")
    p.add_argument("--human", help="human model (default: the spec's)")
    p.add_argument("--beta", type=float, help="the boltzmann human's β (default: the spec's)")
    p.add_argument("--episodes", type=int, default=20, help="seeded episodes (default 20)")
    p.add_argument("--seed", type=int, default=0, help="the first episode's seed (episodes use S, S+1, ...)")
    p.add_argument("--abstract", action="store_true", help="play the abstract game instead of physics")
    p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", help="override a spec value")
    add_runner_options(p)
    p.add_argument("--out", metavar="DIR", help="results folder; rerunning into it resumes")
    p.add_argument("--json", metavar="PATH", help="also write the result JSON here")
    p.set_defaults(func=run)


def check_runs(args, episodes: int) -> None:
    from cirl_mujoco.experiments.runner import check_executor

    if not 1 <= episodes <= MAX_EPISODES:
        raise UserError(f"--episodes must be in [1, {MAX_EPISODES:,}], got {episodes}")
    if args.seed < 0:
        raise UserError(f"--seed must be ≥ 0, got {args.seed}")
    check_executor(args.executor, args.address, args.workers)


def run(args) -> int:
    from cirl_mujoco.cli.experiment_cmd import parse_overrides
    from cirl_mujoco.domains import registry
    from cirl_mujoco.experiments import evaluate
    from cirl_mujoco.experiments.leaderboard import applicable

    check_runs(args, args.episodes)
    overrides = parse_overrides(args.set)
    task = registry.load(args.task, seed=args.seed, overrides=overrides)
    human = args.human or task.config["episode"]["human"]
    beta = task.beta_for(human, args.beta)
    for robot in (args.robot, *evaluate.REFERENCES):
        why = applicable(task, robot, human, beta)
        if why is not None:
            raise UserError(f"{robot} cannot play {task.name} with the {human} human: {why}")
    config = {"task": task.name, "robot": args.robot, "human": human, "beta": beta,
              "physics": not args.abstract, "overrides": overrides, "seed": args.seed}
    out = Path(args.out) if args.out else evaluate.default_out(config)
    check_output_path(out, directory=True)
    result = evaluate.run(config, args.episodes, out, args.workers, args.executor, args.address)
    if args.json:
        write_json(args.json, result)
    print(evaluate.format_summary(result))
    print(f"results: {out}/evaluate.json (rows: {out}/trials.jsonl)")
    return 0
