"""`cirl-mujoco reproduce NAME`: recompute a result of the paper from its definition."""

from __future__ import annotations

from cirl_mujoco.domains.registry import check_sizes
from cirl_mujoco.errors import SpecError, UnknownNameError
from cirl_mujoco.results import stamp, write_json

REPRODUCTIONS = ("office-supplies",)


def register(subparsers) -> None:
    p = subparsers.add_parser("reproduce", help="reproduce an analysis of the paper")
    p.add_argument("name", help=f"one of: {', '.join(REPRODUCTIONS)}")
    p.add_argument("--resolution", type=int, default=1001, help="Θ grid points (office-supplies)")
    p.add_argument("--json", metavar="PATH", help="write the result as JSON")
    p.add_argument("--seed", type=int, default=0, help="accepted for uniformity; the analysis is exact")
    p.add_argument("--out", metavar="DIR", help="directory for the JSON when --json is not given")
    p.set_defaults(func=run)


def run(args) -> int:
    if args.name != "office-supplies":
        raise UnknownNameError(f"unknown reproduction '{args.name}' (known: {', '.join(REPRODUCTIONS)})")
    if args.resolution < 2:
        raise SpecError(f"--resolution must be ≥ 2, got {args.resolution}")
    config = {"game": {"theta_resolution": args.resolution}}
    check_sizes("office-supplies", config, "--resolution")
    target = args.json or (args.outputs.claim(f"{args.out}/reproduce-office-supplies.json") if args.out else None)
    from cirl_mujoco.experiments.office_analysis import analyse, format_table

    result = analyse(args.resolution)
    print(format_table(result))
    if target:
        write_json(target, stamp(result, config, args.seed))
        print(f"wrote {target}")
    return 0
