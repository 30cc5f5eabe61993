"""`cirl-mujoco solve TASK`: solve a task's abstract CIRL game and report its value and statistics."""

from __future__ import annotations

from pathlib import Path

from cirl_mujoco.core.game import CIRLGame
from cirl_mujoco.core.solvers import solve
from cirl_mujoco.core.solvers.pomdp import HUMANS, METHODS
from cirl_mujoco.domains import registry
from cirl_mujoco.errors import UserError
from cirl_mujoco.results import stamp, write_json

# The sizes `solve` takes, as (least, most): an absurd one is refused before the solver allocates.
# The least horizon is the solver's to check (it says why); the others' least values are checked here
# because below them the solver's own message would not name the option. The most horizon is what
# finishes within about a minute: chef-world-large took 11 s at horizon 100 and 77 s at 1,000.
LIMITS = {"horizon": (None, 500), "points": (1, 100_000), "max_actions": (1, 10**9)}


def register(subparsers) -> None:
    p = subparsers.add_parser("solve", help="solve a task's abstract CIRL game (no physics)")
    p.add_argument("task", help="task name (see `cirl-mujoco list`)")
    p.add_argument(
        "--solver", default="generalized", help=f"one of {', '.join(METHODS)} (default generalized)"
    )
    p.add_argument("--human", default="rational", help=f"human model: {', '.join(HUMANS)} (default rational)")
    p.add_argument("--beta", type=float, help="Boltzmann rationality β ≥ 0 (default 5; boltzmann only)")
    p.add_argument("--horizon", type=int, help="solve over this many steps instead of the task's horizon")
    p.add_argument("--points", type=int, help="belief points for --solver point-based")
    p.add_argument("--max-actions", type=int, help="coordinator-action limit for --solver naive")
    p.add_argument("--seed", type=int, default=0, help="task seed (and belief-point seed for point-based)")
    p.add_argument("--json", metavar="PATH", help="write the result here")
    p.add_argument("--out", metavar="DIR", help="write DIR/<task>-solve.json (with spec and versions)")
    p.set_defaults(func=run)


def _check_sizes(args) -> None:
    for name, (least, most) in LIMITS.items():
        value = getattr(args, name)
        option = "--" + name.replace("_", "-")
        if value is not None and least is not None and value < least:
            raise UserError(f"{option} must be ≥ {least}, got {value}")
        if value is not None and value > most:
            raise UserError(f"{option} must be at most {most:,}, got {value:,}")


def run(args) -> int:
    _check_sizes(args)
    task = registry.load(args.task, seed=args.seed)
    if not isinstance(task.game, CIRLGame):
        raise UserError(
            f"{task.name} ({task.spec.kind}) has no finite CIRL game to solve; "
            "solve takes the office-supplies and chef-world tasks"
        )
    path = args.outputs.claim(Path(args.out) / f"{task.name}-solve.json") if args.out else None
    opts = {"seed": args.seed} if args.solver == "point-based" else {}
    if args.points is not None:
        opts["points"] = args.points
    if args.max_actions is not None:
        opts["max_actions"] = args.max_actions
    result = solve(task.game, args.solver, args.human, args.beta, horizon=args.horizon, **opts)
    game, stats = result.policy.game, result.stats
    payload = {
        "value": result.value,
        "seconds": stats["seconds"],
        "stats": stats,
        "game": {"states": game.num_states, "theta": game.num_theta, "horizon": game.horizon},
        "task": task.name,
        "options": {"solver": args.solver, "human": args.human, "beta": args.beta, "horizon": args.horizon, **opts},
    }
    payload = stamp(payload, task.spec.config, args.seed)
    print(
        f"{task.name}: {args.solver} ({args.human}) value {result.value:.9g} in {stats['seconds']:.3f} s, "
        f"{stats['alpha_vectors']} α-vectors over {stats['state_steps']} (t, s)"
    )
    if "gap" in stats:
        print(f"  upper bound {stats['upper_bound']:.9g}, gap {stats['gap']:.3g}")
    for target in (args.json, path):
        if target:
            write_json(target, payload)
            print(f"results JSON: {target}")
    return 0
