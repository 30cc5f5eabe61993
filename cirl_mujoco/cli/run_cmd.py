"""`cirl-mujoco run TASK`: one physical episode, headless, with its .rrd and results JSON.

Task-specific options (θ, human model, robot policy, feature count, recipe, solver) are all parsed
here and handed to the task's `run_episode`, which rejects, with one line, any it does not take.
"""

from __future__ import annotations

from pathlib import Path

from cirl_mujoco.domains import registry


def register(subparsers) -> None:
    p = subparsers.add_parser("run", help="run one physical episode of a task")
    p.add_argument("task", help="task name (see `cirl-mujoco list`)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--theta", type=float, help="the human's reward parameter θ (office-supplies)")
    p.add_argument("--human", help="human model (task-specific; e.g. expert, best-response)")
    p.add_argument("--robot", help="robot policy (office-supplies: irl or aware)")
    p.add_argument("--features", type=int, help="number of RBF features (goal-reaching)")
    p.add_argument("--recipe", type=int, help="the human's recipe index θ (chef-world)")
    p.add_argument("--solver", help="CIRL solver for the robot (chef-world)")
    p.add_argument("--beta", type=float, help="Boltzmann rationality β of the human model")
    p.add_argument("--eta", type=float, help="instructive human's η (goal-reaching; default: cross-validated)")
    p.add_argument("--rrd", metavar="PATH", help="write the Rerun recording here")
    p.add_argument("--json", metavar="PATH", help="write the episode's results here")
    p.add_argument("--out", metavar="DIR", help="directory for <task>.rrd and <task>.json when not given")
    p.set_defaults(func=run)


_TASK_OPTIONS = ("theta", "human", "robot", "features", "recipe", "solver", "beta", "eta")


def run(args) -> int:
    task = registry.load(args.task, seed=args.seed)
    options = {k: getattr(args, k) for k in _TASK_OPTIONS if getattr(args, k) is not None}
    out = Path(args.out) if args.out else None
    rrd = args.rrd or (args.outputs.claim(out / f"{task.name}.rrd") if out else None)
    json_path = args.json or (args.outputs.claim(out / f"{task.name}.json") if out else None)
    result = task.run_episode(rrd=rrd, json_path=json_path, **options)
    print(task.format_result(result))
    if rrd:
        print(f"Rerun recording: {rrd}  (open with: rerun {rrd})")
    if json_path:
        print(f"results JSON:    {json_path}")
    return 0
