"""`cirl-mujoco list`: every task spec in tasks/ with its kind and description.

A spec file that cannot be read does not hide the others: every readable task is listed, and each
broken file is named on stderr (and under "broken" in the JSON), one line each.
"""

from __future__ import annotations

import sys

from cirl_mujoco.domains import registry
from cirl_mujoco.results import stamp, write_json


def register(subparsers) -> None:
    p = subparsers.add_parser("list", help="list the benchmark tasks")
    p.add_argument("--json", metavar="PATH", help="also write the list as JSON")
    p.add_argument("--seed", type=int, default=0, help="accepted for uniformity; listing is seed-free")
    p.add_argument("--out", metavar="DIR", help="accepted for uniformity; listing writes nothing else")
    p.set_defaults(func=run)


def run(args) -> int:
    rows, broken = registry.describe_all()
    width = max((len(r["name"]) for r in rows), default=4)
    for row in rows:
        print(f"{row['name']:<{width}}  {row['kind']:<16}  {row['description']}")
    for bad in broken:
        print(f"cirl-mujoco: warning: skipped {bad['file']}: {' '.join(bad['error'].split())}", file=sys.stderr)
    if args.json:
        write_json(args.json, stamp({"tasks": rows, "broken": broken}, None, None))
    return 0
