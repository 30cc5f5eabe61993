"""`cirl-mujoco list`: every task spec in tasks/ with its kind and description."""

from __future__ import annotations

from cirl_mujoco.domains import registry
from cirl_mujoco.results import write_json


def register(subparsers) -> None:
    p = subparsers.add_parser("list", help="list the benchmark tasks")
    p.add_argument("--json", metavar="PATH", help="also write the list as JSON")
    p.add_argument("--seed", type=int, default=0, help="accepted for uniformity; listing is seed-free")
    p.add_argument("--out", metavar="DIR", help="accepted for uniformity; listing writes nothing else")
    p.set_defaults(func=run)


def run(args) -> int:
    rows = registry.describe_all()
    width = max((len(r["name"]) for r in rows), default=4)
    for row in rows:
        print(f"{row['name']:<{width}}  {row['kind']:<16}  {row['description']}")
    if args.json:
        write_json(args.json, {"tasks": rows})
    return 0


