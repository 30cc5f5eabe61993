"""`cirl-mujoco leaderboard --episodes N --out DIR`: every built-in robot against every human model
on every task, as Markdown, JSON and a PNG (see experiments/leaderboard.py). Resumable."""

from __future__ import annotations

from pathlib import Path

from cirl_mujoco.cli.evaluate_cmd import (
    add_agent_user_option,
    add_runner_options,
    add_split_options,
    agent_name,
    agent_user,
    check_runs,
    split_and_key,
)


def register(subparsers) -> None:
    p = subparsers.add_parser("leaderboard", help="every robot x human model x task, one table (resumable)")
    p.add_argument("--episodes", type=int, default=20, help="seeded episodes per cell (default 20)")
    p.add_argument("--tasks", nargs="+",
                   help="tasks (default: office-supplies-rounds chef-world-shared chef-world-trio goal-reaching-k10)")
    p.add_argument("--robots", nargs="+", type=agent_name, help="robots (default: every built-in)")
    p.add_argument("--humans", nargs="+", type=agent_name,
                   help="human models or population members (default: population, then each member with "
                        "--abstract; population alone in physics)")
    p.add_argument("--beta", type=float, default=5.0, help="the boltzmann human's β (default 5)")
    p.add_argument("--seed", type=int, default=0, help="the first episode's index in its split")
    add_split_options(p)
    add_agent_user_option(p)
    p.add_argument("--abstract", action="store_true", help="play the abstract games instead of physics")
    add_runner_options(p)
    p.add_argument("--out", metavar="DIR", default="out/leaderboard", help="results folder (default out/leaderboard)")
    p.add_argument("--json", metavar="PATH", help="also write the leaderboard JSON here")
    p.set_defaults(func=run)


def run(args) -> int:
    from cirl_mujoco.experiments import leaderboard
    from cirl_mujoco.results import check_output_path, write_json
    from cirl_mujoco.splits import fingerprint

    check_runs(args, args.episodes)
    split, key = split_and_key(args)
    config = leaderboard.default_config(args.tasks, args.humans, args.robots, args.beta, not args.abstract, args.seed,
                                        split, fingerprint(key), agent_user(args))
    out = Path(args.out)
    check_output_path(out, directory=True)
    if config["agent_user"]:
        from cirl_mujoco.agents.agent_user import keep_results_private

        keep_results_private(out)
    result = leaderboard.run(config, args.episodes, out, args.workers, args.executor, args.address, key)
    if args.json:
        write_json(args.json, result)
    print((out / "leaderboard.md").read_text())
    print(f"results: {out}/leaderboard.md, {out}/leaderboard.json, {out}/leaderboard.png (rows: {out}/trials.jsonl)")
    return 0
