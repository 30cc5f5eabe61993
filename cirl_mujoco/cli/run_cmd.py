"""`cirl-mujoco run TASK`: one physical episode, headless, with its .rrd and results JSON.

Task-specific options (θ, recipe, feature count, η) are all parsed here and handed to the task's
`run_episode`, which rejects, with one line, any it does not take. `--set KEY=VALUE` overrides any
spec value for this run (validated like a spec file's keys, and recorded in the results' config),
e.g. `--set scene.items.friction=0.02 --set scene.randomization.level=hard`.
"""

from __future__ import annotations

from pathlib import Path

from cirl_mujoco.cli.evaluate_cmd import (
    add_agent_options,
    add_play_options,
    agent_args,
    agent_name,
    agent_user,
    play_participant,
    split_and_key,
    with_step_timeout,
)
from cirl_mujoco.domains import registry
from cirl_mujoco.errors import AgentFault
from cirl_mujoco.splits import episode_seed


def register(subparsers) -> None:
    p = subparsers.add_parser("run", help="run one physical episode of a task")
    p.add_argument("task", help="task name (see `cirl-mujoco list`)")
    p.add_argument("--seed", type=int, default=0, help="the episode's index in its split (default 0)")
    p.add_argument("--split", default="train", help="train (default), validation or test (splits.py)")
    p.add_argument("--test-key", metavar="FILE", help="with --split test: a file holding the test key")
    p.add_argument("--theta", type=float, help="the human's reward parameter θ (office-supplies)")
    p.add_argument("--human", type=agent_name, help="human model: a name from `cirl-mujoco list`, or module:attr")
    p.add_argument("--robot", type=agent_name, help="robot: a name from `cirl-mujoco list`, or module:attr")
    p.add_argument("--features", type=int, help="number of RBF features (goal-reaching)")
    p.add_argument("--recipe", type=int, help="the human's recipe index θ (chef-world)")
    p.add_argument("--beta", type=float, help="Boltzmann rationality β of the boltzmann human model")
    p.add_argument("--eta", type=float, help="instructive human's η (goal-reaching; default: cross-validated)")
    p.add_argument(
        "--set", action="append", default=[], metavar="KEY=VALUE",
        help="override a spec value for this run, e.g. --set scene.items.mass_scale=2",
    )
    add_agent_options(p)
    p.add_argument("--rrd", metavar="PATH", help="write the Rerun recording here")
    p.add_argument("--json", metavar="PATH", help="write the episode's results here")
    p.add_argument("--out", metavar="DIR", help="directory for <task>.rrd and <task>.json when not given")
    add_play_options(p)
    p.set_defaults(func=run)


_TASK_OPTIONS = ("theta", "human", "robot", "features", "recipe", "beta", "eta")


def run(args) -> int:
    from cirl_mujoco.cli.experiment_cmd import parse_overrides

    split, key = split_and_key(args)
    participant = play_participant(args)
    root = episode_seed(split, args.seed, key)
    overrides = with_step_timeout(parse_overrides(args.set), args.step_timeout)
    task = registry.load(args.task, seed=root, overrides=overrides)
    options = {k: getattr(args, k) for k in _TASK_OPTIONS if getattr(args, k) is not None}
    robot_args, human_args = agent_args(args.robot_arg, "--robot-arg"), agent_args(args.human_arg, "--human-arg")
    user = agent_user(args)
    if user and args.out:  # earlier results there hold θ; before the agents start below
        from cirl_mujoco.agents.agent_user import keep_results_private
        from cirl_mujoco.results import check_output_path

        check_output_path(Path(args.out), directory=True)
        keep_results_private(Path(args.out))
    if robot_args or human_args or user:
        names = (options.get("robot") or task.config["episode"]["robot"], options.get("human") or
                 task.config["episode"]["human"])
        eta = {"eta": args.eta} if task.family == "navigation" else {}  # the instructive human's, built here
        options["agents"] = task.agents(*names, task.beta_for(names[1], args.beta), robot_args=robot_args,
                                        human_args=human_args, user=user, **eta)
    out = Path(args.out) if args.out else None
    rrd = args.rrd or (args.outputs.claim(out / f"{task.name}.rrd") if out else None)
    json_path = args.json or (args.outputs.claim(out / f"{task.name}.json") if out else None)
    capture = None
    if args.record_play:
        from cirl_mujoco.play.record import PlayCapture
        from cirl_mujoco.splits import split_record

        human = options.get("human") or task.config["episode"]["human"]
        capture = options["play"] = PlayCapture(split, args.seed, split_record(split, key)["sealed"], overrides,
                                                human, task.beta_for(human, args.beta), participant=participant)
    try:
        result = task.run_episode(rrd=rrd, json_path=json_path, **options)
    except AgentFault as fault:
        raise fault.at(f"{split} seed {args.seed}") from None
    if capture is not None:
        from cirl_mujoco.play.record import write_play

        write_play(args.record_play, capture.records)
    print(task.format_result(result))
    if rrd:
        print(f"Rerun recording: {rrd}  (open with: rerun {rrd})")
    if json_path:
        print(f"results JSON:    {json_path}")
    if capture is not None:
        print(f"play record:     {args.record_play}  (participant {capture.records[0]['participant']})")
    return 0
