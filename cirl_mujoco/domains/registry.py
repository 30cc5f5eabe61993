"""The task registry: finds every spec in tasks/ and the domain module that builds its kind.

A domain module (one per task kind) provides:
  KIND: str                                   the `kind` its specs declare
  default_config() -> dict                    defaults, which are also the schema of its specs
  validate(config: dict, where: str) -> None  range checks; raises SpecError naming the key
  build(spec: TaskSpec, seed: int) -> Task    the task object: .name, .spec, .config, .game,
                                              .run_episode(rrd=, json_path=, **options) -> dict
                                              and .format_result(result) -> str
Modules are imported lazily, so listing tasks or solving an abstract game never loads MuJoCo.
"""

from __future__ import annotations

import importlib
from pathlib import Path

import numpy as np

from cirl_mujoco.domains.spec import TaskSpec, merge_config, read_toml
from cirl_mujoco.errors import SpecError, UnknownNameError, UserError
from cirl_mujoco.paths import tasks_dir

DOMAIN_MODULES = {
    "office-supplies": "cirl_mujoco.domains.office_supplies",
    "chef-world": "cirl_mujoco.domains.chef_world",
    "goal-reaching": "cirl_mujoco.domains.goal_reaching",
}


def domain(kind: str):
    if kind not in DOMAIN_MODULES:
        raise UnknownNameError(f"unknown task kind '{kind}' (known: {', '.join(sorted(DOMAIN_MODULES))})")
    return importlib.import_module(DOMAIN_MODULES[kind])


def spec_files() -> dict[str, Path]:
    """Every task spec by name: `office-supplies-v1` for tasks/office-supplies-v1.toml."""
    return {p.stem: p for p in sorted(tasks_dir().glob("*.toml"))}


def resolve_name(name: str) -> str:
    """A full name (`office-supplies-v1`) or a kind's short name (`office-supplies`: newest version)."""
    files = spec_files()
    if name in files:
        return name
    versions = sorted(
        (n for n in files if n.rsplit("-v", 1)[0] == name and n.rsplit("-v", 1)[-1].isdigit()),
        key=lambda n: int(n.rsplit("-v", 1)[1]),
    )
    if not versions:
        raise UnknownNameError(f"unknown task '{name}' (known: {', '.join(files) or 'none'})")
    return versions[-1]


def load_spec(name: str, overrides: dict | None = None) -> TaskSpec:
    full = resolve_name(name)
    path = spec_files()[full]
    raw = read_toml(path)
    kind = raw.pop("kind", None)
    if not isinstance(kind, str):
        raise SpecError(f"{path.name}: missing string key 'kind'")
    raw.pop("description", None)
    module = domain(kind)
    config = merge_config(module.default_config(), raw, path.name)
    if overrides:
        config = merge_config(config, overrides, f"{full} (overrides)")
    module.validate(config, full)
    return TaskSpec(name=full, kind=kind, config=config, source=str(path))


def load(name: str, seed: int = 0, overrides: dict | None = None):
    """Build the task `name` (see `spec_files`) with the given seed (an integer ≥ 0, as numpy's
    generators take) and config overrides."""
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise UserError(f"seed must be an integer ≥ 0, got {seed!r}")
    spec = load_spec(name, overrides)
    return domain(spec.kind).build(spec, seed=seed)


def describe_all() -> list[dict]:
    rows = []
    for name, path in spec_files().items():
        raw = read_toml(path)
        rows.append({"name": name, "kind": raw.get("kind", "?"), "description": raw.get("description", "")})
    return rows
