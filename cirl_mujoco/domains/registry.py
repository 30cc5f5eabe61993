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

import functools
import importlib
import json
from pathlib import Path

import numpy as np

from cirl_mujoco.domains.spec import SPEC_NAME, TaskSpec, check_spec_name, merge_config, read_toml, require
from cirl_mujoco.errors import SpecError, UnknownNameError, UserError
from cirl_mujoco.paths import tasks_dir

DOMAIN_MODULES = {
    "office-supplies": "cirl_mujoco.domains.office.task",
    "chef-world": "cirl_mujoco.domains.kitchen.task",
    "goal-reaching": "cirl_mujoco.domains.goal_reaching.task",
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
        check_spec_name(name)
        return name
    versions = sorted(
        (n for n in files if SPEC_NAME.fullmatch(n) and n.rsplit("-v", 1)[0] == name),
        key=lambda n: int(n.rsplit("-v", 1)[1]),
    )
    if not versions:
        raise UnknownNameError(f"unknown task '{name}' (known: {', '.join(files) or 'none'})")
    return versions[-1]


@functools.cache
def _defaults(kind: str) -> dict:
    """A kind's default config, built once per process (merge_config copies it, never changes it)."""
    return domain(kind).default_config()


def load_spec(name: str, overrides: dict | None = None) -> TaskSpec:
    """The spec `name` with `overrides`, validated. Specs are read once per process and content
    (a changed file is read again): an evaluation loads its task for every episode."""
    full = resolve_name(name)
    path = spec_files()[full]
    stat = path.stat()
    return _load_spec(full, path, stat.st_mtime_ns, stat.st_size, json.dumps(overrides or {}, sort_keys=True))


@functools.lru_cache(maxsize=256)
def _load_spec(full: str, path: Path, mtime_ns: int, size: int, overrides_json: str) -> TaskSpec:
    del mtime_ns, size  # part of the cache key only
    overrides = json.loads(overrides_json)
    raw = read_toml(path)
    kind = raw.pop("kind", None)
    if not isinstance(kind, str):
        raise SpecError(f"{path.name}: missing string key 'kind'")
    raw.pop("description", None)
    module = domain(kind)
    config = merge_config(_defaults(kind), raw, path.name)
    if overrides:
        config = merge_config(config, overrides, f"{full} (overrides)")
    module.validate(config, full)
    check_sizes(kind, config, full)
    return TaskSpec(name=full, kind=kind, config=config, source=str(path))


# The largest games each kind builds within memory and a minute, checked when a spec is loaded so an
# oversized one is refused before anything is allocated (the domains' validate checks the lower ends).
# Each entry: (key, its size in a config, the limit, why; the why goes into the error).
SIZE_LIMITS = {
    "office-supplies": (
        ("game.theta_resolution", lambda c: c["game"]["theta_resolution"], 1_000_001,
         "`reproduce` takes 6 s and 1 GB at the limit, growing linearly"),
    ),
    "chef-world": (
        ("game.recipes (their number, |Θ|)", lambda c: len(c["game"]["recipes"]), 16,
         "the exact solver's work doubles with each recipe: an abstract cirl-exact episode took 23 s "
         "with 16 recipes and over 300 s with 17"),
        ("scene.layout.units_per_bin", lambda c: c["scene"]["layout"]["units_per_bin"], 6,
         "a bin's row is centred on scene.layout.bin_x, so a longer one runs under the arm's base: "
         "with 10 a bin no action of a chef-world-small episode succeeded, and with 40 an episode took 42 s"),
    ),
    "goal-reaching": (
        ("grid.width × grid.height", lambda c: c["grid"]["width"] * c["grid"]["height"], 10_000,
         "an expert trial takes about 1 s at the limit, and the cost grows with the cells"),
        ("horizon", lambda c: c["horizon"], 1_000, "the demonstration and deployment plans grow with it"),
        ("instructive.beam_width", lambda c: c["instructive"]["beam_width"], 100_000,
         "the instructive search keeps this many partial demonstrations a step"),
        ("instructive.validation_samples", lambda c: c["instructive"]["validation_samples"], 100_000,
         "each sample is an IRL fit per η"),
        ("instructive.eta_grid (its length)", lambda c: len(c["instructive"]["eta_grid"]), 1_000,
         "each η is cross-validated on every validation sample"),
        ("irl.max_iters", lambda c: c["irl"]["max_iters"], 100_000, "each iteration is a Newton step"),
    ),
}


def check_sizes(kind: str, config: dict, where: str) -> None:
    """SpecError naming the key, the limit and why where a size of the spec exceeds SIZE_LIMITS."""
    for key, size_of, limit, why in SIZE_LIMITS.get(kind, ()):
        size = size_of(config)
        require(size <= limit, where, key, f"must be at most {limit:,}, got {size:,} ({why})")


def load(name: str, seed: int = 0, overrides: dict | None = None):
    """Build the task `name` (see `spec_files`) with the given seed (an integer ≥ 0, as numpy's
    generators take) and config overrides."""
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise UserError(f"seed must be an integer ≥ 0, got {seed!r}")
    spec = load_spec(name, overrides)
    return domain(spec.kind).build(spec, seed=seed)


def describe_all() -> tuple[list[dict], list[dict]]:
    """(rows, broken): name, kind and description of every readable spec, and the name and error of
    every spec file that cannot be read or is misnamed, so one broken file hides no other task."""
    rows, broken = [], []
    for name, path in spec_files().items():
        try:
            check_spec_name(name)
            raw = read_toml(path)
        except SpecError as err:
            broken.append({"name": name, "file": str(path), "error": str(err)})
            continue
        kind = raw.get("kind")
        if not isinstance(kind, str) or kind not in DOMAIN_MODULES:
            error = f"{path.name}: 'kind' must be one of {', '.join(sorted(DOMAIN_MODULES))}, got {kind!r}"
            broken.append({"name": name, "file": str(path), "error": error})
            continue
        rows.append({"name": name, "kind": kind, "description": str(raw.get("description", ""))})
    return rows, broken
