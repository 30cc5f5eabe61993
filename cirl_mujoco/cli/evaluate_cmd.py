"""`cirl-mujoco evaluate TASK --robot R --human H --episodes N`: the benchmark's score for one robot.

See experiments/evaluate.py. The episodes run in this process, in --workers local processes, or as
Ray tasks (--executor ray [--address CLUSTER]); the rows are the same bits whichever.
"""

from __future__ import annotations

from pathlib import Path

from cirl_mujoco.errors import UserError
from cirl_mujoco.results import check_output_path, write_json

MAX_EPISODES = 100_000


def agent_name(text: str) -> str:
    """The argparse type of every robot and human-model option: a name that cannot name an agent
    (empty, which would otherwise mean the spec's default, or a ':' that is not module:attr) is a
    usage error, one line."""
    import argparse

    from cirl_mujoco.agents.registry import name_problem

    problem = name_problem(text)
    if problem:
        raise argparse.ArgumentTypeError(problem)
    return text


def add_runner_options(p) -> None:
    """--workers, --executor, --address: where the units of a many-episode command run."""
    p.add_argument("--workers", type=int, default=1, help="worker processes (local) or CPUs (a local Ray runtime)")
    p.add_argument("--executor", default="local", help="where episodes run: local or ray")
    p.add_argument("--address", help="with --executor ray: an existing Ray cluster's address")


def add_split_options(p) -> None:
    """--split and --test-key: which episodes a many-episode command plays (splits.py)."""
    p.add_argument("--split", default="test", help="episodes of train, validation or test (default test)")
    p.add_argument("--test-key", metavar="FILE",
                   help="a file holding the test key (else $CIRL_MUJOCO_TEST_KEY_FILE or $CIRL_MUJOCO_TEST_KEY)")


def add_agent_user_option(p) -> None:
    """--agent-user: the OS user outside agents run as (agents/agent_user.py)."""
    p.add_argument("--agent-user", metavar="USER",
                   help="start every outside agent as this unprivileged OS user (needs root; else "
                        "$CIRL_MUJOCO_AGENT_USER): it cannot read the runner's files, such as the test key's")


def agent_user(args) -> str | None:
    """The checked --agent-user (or $CIRL_MUJOCO_AGENT_USER); None: outside agents run as this user."""
    from cirl_mujoco.agents.agent_user import from_args

    return from_args(args.agent_user)


def add_agent_options(p) -> None:
    """--robot-arg, --human-arg, --step-timeout and --agent-user: how outside agents are built, timed
    and isolated."""
    p.add_argument("--robot-arg", action="append", default=[], metavar="KEY=VALUE",
                   help="a keyword argument for an outside robot's factory (repeatable), e.g. checkpoint=DIR")
    p.add_argument("--human-arg", action="append", default=[], metavar="KEY=VALUE",
                   help="a keyword argument for an outside human model's factory (repeatable)")
    p.add_argument("--step-timeout", type=float, metavar="SECONDS",
                   help="seconds an outside agent may take per act (spec key episode.step_timeout, default 5)")
    add_agent_user_option(p)


def add_play_options(p) -> None:
    """--record-play and --participant: keep the episodes as play records (play/record.py)."""
    p.add_argument("--record-play", metavar="FILE",
                   help="write each episode as a play record, one JSON line (docs/play-format.md)")
    p.add_argument("--participant", metavar="NAME",
                   help="with --record-play: the participant id the records carry (default: the human model's name)")


def play_participant(args) -> str | None:
    """The checked --participant (None: the human model's name), claiming --record-play's file."""
    from cirl_mujoco.play.record import check_participant

    if args.participant is not None and not args.record_play:
        raise UserError("--participant names whose play --record-play keeps; give --record-play FILE too")
    if args.record_play:
        args.outputs.claim(args.record_play)
    return None if args.participant is None else check_participant(args.participant)


def agent_args(items: list[str], flag: str) -> dict[str, str] | None:
    """["k=v", ...] as {k: v} (values stay strings: the factory parses them), None when empty."""
    args = {}
    for item in items:
        name, sep, value = item.partition("=")
        if not sep or not name.isidentifier():
            raise UserError(f"{flag} takes KEY=VALUE with KEY a Python identifier, got '{item}'")
        if name in args:
            raise UserError(f"{flag} {name} is given twice")
        args[name] = value
    return args or None


def split_and_key(args) -> tuple[str, str | None]:
    """The split asked for, and the test key where the split is test and a key is set."""
    from cirl_mujoco.splits import check_split, load_key

    split = check_split(args.split)
    return split, (load_key(args.test_key) if split == "test" else None)


def with_step_timeout(overrides: dict, step_timeout: float | None) -> dict:
    """The overrides, with --step-timeout as the spec key episode.step_timeout it stands for."""
    if step_timeout is None:
        return overrides
    episode = {**overrides.get("episode", {}), "step_timeout": step_timeout}
    return {**overrides, "episode": episode}


def register(subparsers) -> None:
    p = subparsers.add_parser("evaluate", help="score a robot against a human model on a task (resumable)")
    p.add_argument("task", help="task name (see `cirl-mujoco list`)")
    p.add_argument("--robot", required=True, type=agent_name,
                   help="robot: a name from `cirl-mujoco list`, or module:attr")
    p.add_argument("--human", type=agent_name, help="human model (default: the spec's)")
    p.add_argument("--beta", type=float, help="the boltzmann human's β (default: the spec's)")
    p.add_argument("--episodes", type=int, default=20, help="seeded episodes (default 20)")
    p.add_argument("--seed", type=int, default=0, help="the first episode's index in its split (S, S+1, ...)")
    add_split_options(p)
    add_agent_options(p)
    p.add_argument("--abstract", action="store_true", help="play the abstract game instead of physics")
    p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", help="override a spec value")
    add_runner_options(p)
    p.add_argument("--out", metavar="DIR", help="results folder; rerunning into it resumes")
    p.add_argument("--json", metavar="PATH", help="also write the result JSON here")
    add_play_options(p)
    p.set_defaults(func=run)


def check_runs(args, episodes: int) -> None:
    from cirl_mujoco.experiments.runner import check_executor

    if not 1 <= episodes <= MAX_EPISODES:
        raise UserError(f"--episodes must be in [1, {MAX_EPISODES:,}], got {episodes}")
    from cirl_mujoco.splits import MAX_INDEX

    if not 0 <= args.seed <= MAX_INDEX - episodes:
        raise UserError(f"--seed must be in [0, 2^62 − episodes], got {args.seed}")
    check_executor(args.executor, args.address, args.workers)


def run(args) -> int:
    from cirl_mujoco.cli.experiment_cmd import parse_overrides
    from cirl_mujoco.domains import registry
    from cirl_mujoco.experiments import evaluate
    from cirl_mujoco.experiments.leaderboard import applicable
    from cirl_mujoco.splits import fingerprint

    check_runs(args, args.episodes)
    split, key = split_and_key(args)
    participant = play_participant(args)
    overrides = with_step_timeout(parse_overrides(args.set), args.step_timeout)
    robot_args, human_args = agent_args(args.robot_arg, "--robot-arg"), agent_args(args.human_arg, "--human-arg")
    user = agent_user(args)
    task = registry.load(args.task, seed=0, overrides=overrides)
    human = args.human or task.config["episode"]["human"]
    beta = task.beta_for(human, args.beta)
    config = {"task": task.name, "robot": args.robot, "human": human, "beta": beta,
              "physics": not args.abstract, "overrides": overrides, "seed": args.seed, "split": split,
              "key_fingerprint": fingerprint(key), "robot_args": robot_args, "human_args": human_args,
              "agent_user": user}
    out = Path(args.out) if args.out else evaluate.default_out(config)
    check_output_path(out, directory=True)
    if user:  # before any agent starts: the applicability check below resets them
        from cirl_mujoco.agents.agent_user import keep_results_private

        keep_results_private(out)
    for robot in (args.robot, *evaluate.REFERENCES):
        why = applicable(task, robot, human, beta, robot_args if robot == args.robot else None, human_args, user)
        if why is not None:
            raise UserError(f"{robot} cannot play {task.name} with the {human} human: {why}")
    plays = [] if args.record_play else None
    result = evaluate.run(config, args.episodes, out, args.workers, args.executor, args.address, key, task.family,
                          plays)
    if args.json:
        write_json(args.json, result)
    if plays is not None:
        from cirl_mujoco.play.record import with_participant, write_play

        write_play(args.record_play, [with_participant(r, participant) for r in plays])
    print(evaluate.format_summary(result))
    print(f"results: {out}/evaluate.json (rows: {out}/trials.jsonl)")
    if plays is not None:
        print(f"play records: {args.record_play} ({len(plays)} episodes of {args.robot} with the {human} human)")
    return 0
