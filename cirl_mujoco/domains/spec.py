"""Task specs are data: tasks/<name>-v<N>.toml, checked against the domain's `default_config()`.

The defaults are the schema: a spec may only use keys the defaults have, with values of the same
type (ints are accepted where floats are expected) and finite. Anything else is rejected with the
dotted key named, so a typo never silently falls back to a default. Overrides (from the CLI or from code)
go through the same check and are recorded in the resolved config that results carry.
"""

from __future__ import annotations

import copy
import math
import re
import tomllib
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from cirl_mujoco.errors import SpecError


@dataclass(frozen=True)
class TaskSpec:
    """A resolved task spec: its name, its kind, and the full config (defaults merged with file)."""

    name: str
    kind: str
    config: dict
    source: str


# A spec's file name: lower-case words joined by '-', then the version (`chef-world-v1`). Gymnasium
# registers each task under this name in CamelCase, and `resolve_name` finds the newest version by it.
SPEC_NAME = re.compile(r"[a-z][a-z0-9]*(?:-[a-z0-9]+)*-v[1-9][0-9]*")


def check_spec_name(name: str) -> None:
    """SpecError unless `name` (a spec file's stem) has the form SPEC_NAME says."""
    if not SPEC_NAME.fullmatch(name):
        raise SpecError(
            f"{name}.toml: a spec's file name must be lower-case words joined by '-' and then its version, "
            f"like chef-world-v1.toml; rename the file"
        )


def read_toml(path: Path) -> dict:
    """The spec file's table; unreadable, non-UTF-8, malformed or too deeply nested files are a
    SpecError naming it (tomllib parses nesting by recursion)."""
    try:
        with open(path, "rb") as fh:
            return tomllib.load(fh)
    except RecursionError:
        raise SpecError(f"{path.name}: malformed TOML: nested too deeply") from None
    except UnicodeDecodeError as err:
        raise SpecError(f"{path.name}: not UTF-8 text (byte {err.start} is 0x{err.object[err.start]:02x})") from None
    except tomllib.TOMLDecodeError as err:
        raise SpecError(f"{path.name}: malformed TOML: {err}") from None
    except OSError as err:
        raise SpecError(f"{path.name}: cannot read: {err.strerror or err}") from None


def _type_ok(default: Any, value: Any) -> bool:
    if isinstance(default, bool) or isinstance(value, bool):
        return isinstance(default, bool) and isinstance(value, bool)
    if isinstance(default, float):
        return isinstance(value, (int, float))
    if isinstance(default, list):
        return isinstance(value, list)
    return isinstance(value, type(default))


def _finite(value: Any) -> bool:
    """TOML has inf and nan; no setting of any task means either, so they never get past a spec."""
    if isinstance(value, float):
        return math.isfinite(value)
    if isinstance(value, list):
        return all(map(_finite, value))
    return True


# Lists (and tables inside them) nest at most this deep in a value (ChefWorld's recipes are two
# deep); copying or checking a deeper value would recurse without bound.
MAX_LIST_DEPTH = 4


def _depth(value: Any) -> int:
    """How deeply lists and tables nest in `value`, counted without recursion (0 for a scalar), and
    counted no further than one past MAX_LIST_DEPTH."""
    depth, level = 0, [value]
    while depth <= MAX_LIST_DEPTH:
        nested = [v for v in level if isinstance(v, (list, dict))]
        if not nested:
            break
        depth += 1
        level = [item for v in nested for item in (v.values() if isinstance(v, dict) else v)]
    return depth


def merge_config(defaults: dict, overrides: dict, where: str, prefix: str = "") -> dict:
    """Deep-merge `overrides` into a copy of `defaults`, rejecting unknown keys and wrong types."""
    merged = copy.deepcopy(defaults)
    for key, value in overrides.items():
        dotted = f"{prefix}{key}"
        if key not in defaults:
            raise SpecError(f"{where}: unknown key '{dotted}'")
        default = defaults[key]
        if isinstance(default, dict):
            if not isinstance(value, dict):
                raise SpecError(f"{where}: '{dotted}' must be a table")
            merged[key] = merge_config(default, value, where, prefix=f"{dotted}.")
        elif _depth(value) > MAX_LIST_DEPTH:
            raise SpecError(f"{where}: '{dotted}' is nested too deeply (lists at most {MAX_LIST_DEPTH} deep)")
        elif not _type_ok(default, value):
            raise SpecError(
                f"{where}: '{dotted}' must be of type {type(default).__name__}, got {value!r}"
            )
        elif not _finite(value):
            raise SpecError(f"{where}: '{dotted}' must be finite, got {value!r}")
        else:
            merged[key] = float(value) if isinstance(default, float) else copy.deepcopy(value)
    return merged


def require(condition: bool, where: str, key: str, message: str) -> None:
    """Raise SpecError naming `key` unless `condition` holds (for range checks in domains)."""
    if not condition:
        raise SpecError(f"{where}: '{key}' {message}")


# What every task's [episode] table holds beside its own keys: the seconds an outside agent may take
# for each act, and to be built and for each reset, where a plug-in may solve its game
# (agents/sandbox.py); and how often the fumbling human's hand carries out another action
# (agents/imperfect.py; a hand that fails physically is the scene's `human.fumble_rate`).
EPISODE_SHARED = {"step_timeout": 5.0, "setup_timeout": 60.0, "fumble_rate": 0.2}
MAX_AGENT_LIMIT = 3600.0


def check_episode_shared(episode: dict, where: str) -> None:
    for key in ("step_timeout", "setup_timeout"):
        value = episode[key]
        require(0 < value <= MAX_AGENT_LIMIT, where, f"episode.{key}",
                f"must be in (0, {MAX_AGENT_LIMIT:g}] s, got {value}")
    rate = episode["fumble_rate"]
    require(0 <= rate <= 1, where, "episode.fumble_rate", f"must lie in [0, 1], got {rate}")


def human_options(config: dict, human: str, beta: float | None) -> dict:
    """The options a task gives the human model `human`: β, and the fumbling human's rate."""
    options = {"beta": beta}
    if human == "fumbling":
        options["rate"] = config["episode"]["fumble_rate"]
    return options


def agent_limits(config: dict):
    """The sandbox limits a task's spec sets."""
    from cirl_mujoco.agents.sandbox import Limits

    episode = config["episode"]
    return Limits(setup=episode["setup_timeout"], step=episode["step_timeout"])
