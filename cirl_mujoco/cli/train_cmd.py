"""`cirl-mujoco train TASK --algo ppo --human H --steps N --seed S --out DIR`: a learned robot.

See learning/ppo.py. Trains on the train split (the abstraction unless --physics), writes the
model, its logs, its learning curve and its run record to DIR, and resumes from DIR when rerun.
`ppo:DIR` then plays it: `cirl-mujoco evaluate TASK --robot ppo:DIR --human population`.
"""

from __future__ import annotations

from pathlib import Path

from cirl_mujoco.errors import UserError

ALGOS = ("ppo",)


def register(subparsers) -> None:
    p = subparsers.add_parser("train", help="train a robot with PPO (Stable-Baselines3; resumable)")
    p.add_argument("task", help="task name (see `cirl-mujoco list`)")
    p.add_argument("--algo", default="ppo", help="the learner: ppo (sb3-contrib's MaskablePPO)")
    p.add_argument("--human", help="human model to train with, or population (default: the spec's)")
    p.add_argument("--beta", type=float, help="the boltzmann or softmax human's β")
    p.add_argument("--steps", type=int, default=100_000, help="environment steps in all (default 100,000)")
    p.add_argument("--envs", type=int, default=4, help="environment copies stepped together (default 4)")
    p.add_argument("--seed", type=int, default=0, help="the run's seed: the learner's and its episode streams'")
    p.add_argument("--physics", action="store_true", help="train in physics (0.5 steps/s), not the abstraction")
    p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", help="override a spec value")
    p.add_argument("--out", metavar="DIR", required=True, help="where the model and its logs go; rerunning resumes")
    p.add_argument("--json", metavar="PATH", help="also write the run record here")
    p.set_defaults(func=run)


def run(args) -> int:
    from cirl_mujoco.agents import population
    from cirl_mujoco.agents.registry import make_human
    from cirl_mujoco.cli.experiment_cmd import parse_overrides
    from cirl_mujoco.domains import registry
    from cirl_mujoco.learning import ppo
    from cirl_mujoco.results import write_json

    if args.algo not in ALGOS:
        raise UserError(f"--algo must be one of {', '.join(ALGOS)}, got '{args.algo}'")
    overrides = parse_overrides(args.set)
    task = registry.load(args.task, seed=0, overrides=overrides)
    human = args.human or task.config["episode"]["human"]
    if human != population.NAME:
        from cirl_mujoco.agents.registry import is_outside
        from cirl_mujoco.domains.spec import human_options

        if is_outside(human, "human model"):
            raise UserError("train plays built-in human models and the population only (an outside human "
                            "model would run in a sandbox at every step)")
        make_human(human, family=task.family, **human_options(task.config, human, task.beta_for(human, args.beta)))
    record = ppo.train(task.name, human, args.steps, args.seed, Path(args.out), physics=args.physics,
                       envs=args.envs, beta=args.beta, overrides=overrides or None)
    print(f"trained {record['steps_done']:,} steps in {record['wall_seconds']:.0f} s; model, logs and curve "
          f"in {args.out} (play it as --robot ppo:{args.out})")
    if args.json:
        write_json(args.json, record)
    return 0
