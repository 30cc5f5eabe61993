"""`cirl-mujoco list`: every task spec in tasks/ with its kind and description, then every robot and
human model (built-in, and those pip-installed packages register under the `cirl_mujoco.robots` /
`cirl_mujoco.humans` entry-point groups) with the game families it plays (agents/registry.py).

A spec file that cannot be read does not hide the others: every readable task is listed, and each
broken file is named on stderr (and under "broken" in the JSON), one line each.
"""

from __future__ import annotations

import sys

from cirl_mujoco.agents.registry import FAMILIES, listing
from cirl_mujoco.domains import registry
from cirl_mujoco.results import stamp, write_json


def register(subparsers) -> None:
    p = subparsers.add_parser("list", help="list the benchmark tasks, robots and human models")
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
    agents = listing()
    for kind, title in (("robots", "robots"), ("humans", "human models")):
        print(f"\n{title} (--{kind[:-1]} NAME, or module:attr):")
        width = max(len(a["name"]) for a in agents[kind])
        for agent in agents[kind]:
            source = "" if agent["source"] == "built-in" else f"  [{agent['source']}]"
            print(f"  {agent['name']:<{width}}  {agent['description']}  (games: {', '.join(agent['families'])})"
                  f"{source}")
    print("\nthe human population (--human population: each episode draws one member; a member's name plays it):")
    for family, members in agents["population"].items():
        print(f"  {FAMILIES[family]}:")
        width = max(len(m["name"]) for m in members)
        for m in members:
            print(f"    {m['name']:<{width}}  {m['why']}")
    if args.json:
        write_json(args.json, stamp({"tasks": rows, "broken": broken, **agents}, None, None))
    return 0
