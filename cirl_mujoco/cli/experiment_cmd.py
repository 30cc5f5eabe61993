"""`cirl-mujoco experiment NAME`: the paper's navigation experiments (figure0, Experiments 1 and 2)
and the fidelity experiment (physics against the abstraction, on office supplies or ChefWorld).

Options that change the task (σ, λ, grid, search, η grid, a scene's friction, ...) go through
`--set KEY=VALUE` into the task spec's overrides, so they are validated and recorded exactly like a
spec file's keys. Every experiment is resumable (rerun on the same --out) and runs its units in this
process, in --workers local processes, or as Ray tasks (--executor ray [--address CLUSTER]).
"""

from __future__ import annotations

import math
import tomllib
from pathlib import Path

from cirl_mujoco.cli.evaluate_cmd import agent_name
from cirl_mujoco.errors import UnknownNameError, UserError
from cirl_mujoco.results import check_output_path, write_json

DEFAULT_SAMPLES = {"figure0": 1, "instructive-vs-expert": 500, "lambda-sweep": 100}
# Experiment 1 as the paper ran it: every RBF count from 3 to 10, 500 θ_GT each.
DEFAULT_FEATURES = {"figure0": [3], "instructive-vs-expert": list(range(3, 11)), "lambda-sweep": [3]}


def register(subparsers) -> None:
    p = subparsers.add_parser("experiment", help="run an experiment: the paper's, or fidelity (resumable)")
    p.add_argument("name", help="figure0, instructive-vs-expert, lambda-sweep or fidelity")
    p.add_argument("--samples", type=int, help="θ_GT samples per condition (default 500; lambda-sweep 100)")
    p.add_argument("--features", type=int, nargs="+",
                   help="RBF feature counts (default 3 4 ... 10, the paper's; others 3)")
    p.add_argument("--eta", type=float, help="fix the instructive human's η instead of cross-validating it")
    p.add_argument(
        "--lambdas", type=float, nargs="+", help="λ values of lambda-sweep (default 9 from 1e-3 to 1e1)"
    )
    p.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="override a goal-reaching spec key, e.g. --set sigma=1.5 --set rationality=0.5",
    )
    p.add_argument("--task", help="the task spec (default goal-reaching; fidelity: office-supplies)")
    p.add_argument("--episodes", type=int, help=f"fidelity: seeded episodes (default {DEFAULT_EPISODES})")
    p.add_argument("--level", help="fidelity: randomization level none, nominal or hard (default: the spec's)")
    p.add_argument("--robot", type=agent_name, help="fidelity: the robot (default: the spec's)")
    p.add_argument("--human", type=agent_name, help="fidelity: the human model (default: the spec's)")
    p.add_argument("--beta", type=float, help="fidelity: the boltzmann human's β")
    p.add_argument("--workers", type=int, default=1, help="worker processes (local) or CPUs (a local Ray runtime)")
    p.add_argument("--executor", default="local", help="where units run: local or ray")
    p.add_argument("--address", help="with --executor ray: an existing Ray cluster's address")
    p.add_argument(
        "--physics", action="store_true", help="run every trial's demonstration and deployment in MuJoCo"
    )
    p.add_argument("--seed", type=int, default=0)
    p.add_argument(
        "--out", metavar="DIR", help="results folder; rerunning into it resumes (default out/NAME-HASH)"
    )
    p.add_argument("--json", metavar="PATH", help="also write the result JSON here")
    p.set_defaults(func=run)


def parse_overrides(items: list[str]) -> dict:
    """["a.b=1", "c=x"] -> {"a": {"b": 1}, "c": "x"}; values are TOML, bare words are strings."""
    overrides: dict = {}
    for item in items:
        key, sep, text = item.partition("=")
        if not sep or not key:
            raise UserError(f"--set expects KEY=VALUE, got '{item}'")
        parts = key.split(".")
        if not all(part.strip() for part in parts):
            raise UserError(f"--set {key}: a key is names joined by '.', each non-empty")
        try:
            value = tomllib.loads(f"v = {text}")["v"]
        except tomllib.TOMLDecodeError:
            value = text
        except RecursionError:
            raise UserError(f"--set {key}: the value is nested too deeply") from None
        *parents, leaf = parts
        node = overrides
        for depth, part in enumerate(parents):
            node = node.setdefault(part, {})
            if not isinstance(node, dict):
                raise UserError(f"--set {key} conflicts with --set {'.'.join(parts[:depth + 1])}: "
                                "that key is given a value, not a table")
        if isinstance(node.get(leaf), dict):
            raise UserError(f"--set {key} conflicts with the --set of a key inside it")
        node[leaf] = value
    return overrides


def run(args) -> int:
    from cirl_mujoco.experiments import navigation_experiments as experiments
    from cirl_mujoco.experiments.runner import check_executor

    known = (*experiments.EXPERIMENTS, "fidelity")
    if args.name not in known:
        raise UnknownNameError(f"unknown experiment '{args.name}' (known: {', '.join(known)})")
    check_executor(args.executor, args.address, args.workers)
    if args.name == "fidelity":
        return _fidelity(args)
    for option in ("episodes", "level", "robot", "human", "beta"):
        if getattr(args, option) is not None:
            raise UserError(f"--{option} applies to the fidelity experiment only")
    args.task = args.task or "goal-reaching"
    samples = DEFAULT_SAMPLES[args.name] if args.samples is None else args.samples
    features = DEFAULT_FEATURES[args.name] if args.features is None else args.features
    _check(args, samples, features)
    executor = _physics_executor() if args.physics else None  # the PathExecutor that plays trials in MuJoCo
    from cirl_mujoco.domains import registry
    from cirl_mujoco.domains.goal_reaching.task import KIND, check_num_features

    spec = registry.load_spec(args.task, parse_overrides(args.set))
    if spec.kind != KIND:
        raise UserError(f"experiment {args.name} needs a {KIND} task, '{spec.name}' is {spec.kind}")
    grid = spec.config["grid"]
    for k in features:
        check_num_features(k, grid["width"] * grid["height"], "--features")
    config = experiments.experiment_config(
        args.name, spec.name, spec.config, args.seed, samples, features, args.eta, args.physics, args.lambdas
    )
    out = Path(args.out) if args.out else experiments.default_out(config)
    check_output_path(out, directory=True)
    result = experiments.run(config, out, args.workers, executor, args.executor, args.address)
    if args.json:
        write_json(args.json, result)
    print(experiments.summary(result))
    print(f"results: {out}/{args.name}.json, {out}/{args.name}.png (rows: {out}/trials.jsonl)")
    return 0


DEFAULT_EPISODES = 100
MAX_EPISODES = 100_000


def _fidelity(args) -> int:
    from cirl_mujoco.domains import registry
    from cirl_mujoco.experiments import fidelity

    for option in ("samples", "features", "eta", "lambdas"):
        if getattr(args, option) is not None:
            raise UserError(f"--{option} applies to the navigation experiments only, not fidelity")
    if args.physics:
        raise UserError("fidelity always plays in physics (and on the abstraction): it takes no --physics")
    episodes = DEFAULT_EPISODES if args.episodes is None else args.episodes
    if not 1 <= episodes <= MAX_EPISODES:
        raise UserError(f"--episodes must be in [1, {MAX_EPISODES:,}], got {episodes}")
    if args.seed < 0:
        raise UserError(f"--seed must be ≥ 0, got {args.seed}")
    overrides = parse_overrides(args.set)
    if args.level is not None:
        overrides.setdefault("scene", {}).setdefault("randomization", {})["level"] = args.level
    task = registry.load(args.task or "office-supplies", seed=args.seed, overrides=overrides)
    if not getattr(task, "outcome_keys", ()):
        raise UserError(f"fidelity needs a finite-game task (office-supplies, chef-world), '{task.name}' is not one")
    episode = task.config["episode"]
    robot, human = args.robot or episode["robot"], args.human or episode["human"]
    task.agents(robot, human, args.beta)  # an unknown name or option is one line, before any work
    config = {
        "task": task.name,
        "level": task.config["scene"]["randomization"]["level"],
        "overrides": overrides,
        "robot": robot,
        "human": human,
        "beta": args.beta,
        "seed": args.seed,
    }
    out = Path(args.out) if args.out else fidelity.default_out(config)
    check_output_path(out, directory=True)
    result = fidelity.run(config, episodes, out, args.workers, args.executor, args.address)
    if args.json:
        write_json(args.json, result)
    print(fidelity.format_summary(result))
    print(f"results: {out}/fidelity.json, {out}/fidelity.png (rows: {out}/trials.jsonl)")
    return 0


# Upper ends of the sizes an experiment takes, so an absurd one is refused before any work: at the
# default settings 500 samples take about 20 s, so the sample limit is hours, not the machine's memory.
MAX_SAMPLES = 100_000
MAX_VALUES = 100  # of --features and of --lambdas: conditions, each a full set of trials
MAX_WORKERS = 256


def _check(args, samples: int, features: list[int]) -> None:
    if args.name == "figure0":
        if args.samples is not None:
            raise UserError("figure0 draws one game: it takes no --samples")
        if len(features) != 1:
            raise UserError(f"figure0 draws one game: give one --features value, got {features}")
    elif not 2 <= samples <= MAX_SAMPLES:
        raise UserError(
            f"--samples must be in [2, {MAX_SAMPLES:,}] (the statistics need two samples), got {samples}"
        )
    if any(k < 1 for k in features):
        raise UserError(f"--features must be ≥ 1, got {features}")
    if len(set(features)) != len(features):
        raise UserError(f"--features has repeated values: {features}")
    if len(features) > MAX_VALUES:
        raise UserError(f"--features takes at most {MAX_VALUES} values, got {len(features)}")
    if args.eta is not None and not 0 <= args.eta < math.inf:
        raise UserError(f"--eta must be ≥ 0 and finite, got {args.eta}")
    if args.lambdas is not None:
        if args.name != "lambda-sweep":
            raise UserError("--lambdas applies to lambda-sweep only")
        if not all(0 < lam < math.inf for lam in args.lambdas):
            raise UserError(f"--lambdas (λ) must all be > 0 and finite, got {args.lambdas}")
        if len(args.lambdas) > MAX_VALUES:
            raise UserError(f"--lambdas takes at most {MAX_VALUES} values, got {len(args.lambdas)}")
    if not 1 <= args.workers <= MAX_WORKERS:
        raise UserError(f"--workers must be in [1, {MAX_WORKERS}], got {args.workers}")
    if args.seed < 0:
        raise UserError(f"--seed must be ≥ 0, got {args.seed}")


def _physics_executor() -> str:
    """The physics executor factory's name, once it is known to import (else a one-line error)."""
    from cirl_mujoco.domains.goal_reaching.task import PHYSICS_EXECUTOR
    from cirl_mujoco.experiments.navigation_units import load_executor_factory

    load_executor_factory(PHYSICS_EXECUTOR)
    return PHYSICS_EXECUTOR
