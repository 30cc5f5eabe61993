"""Robots and human models by name: the built-in ones, `module:attr` names, and installed plug-ins.

Names resolve per game family, because what an agent computes depends on the game: "finite" (a
finite CIRLGame: office supplies, ChefWorld; agents/finite.py) and "navigation" (goal reaching's
NavigationView; agents/navigation.py). A task asks for its own family (`task.family`). A name
resolves, in this order, to
- a built-in agent of that family (FACTORIES below); a built-in of another family only is a one-line
  UserError saying where it applies (the leaderboard turns it into "n/a");
- an agent a pip-installed package registers under the entry-point group `cirl_mujoco.robots` or
  `cirl_mujoco.humans` (the entry point's name is the agent's name), for every family;
- `module:attr`, an importable factory: a class or function called with the options, returning an
  object with `reset(info)` and `act(observation)` (agents/protocol.py), for every family.
Options (e.g. Boltzmann β, the instructive human's η) are keyword arguments of the factory; a
factory that does not take one is told so in one line.
"""

from __future__ import annotations

import importlib
import inspect
from importlib import metadata

from cirl_mujoco.agents import finite
from cirl_mujoco.errors import OtherFamilyError, UnknownNameError, UserError

ROBOT_GROUP, HUMAN_GROUP = "cirl_mujoco.robots", "cirl_mujoco.humans"
FAMILIES = {
    "finite": "finite CIRL games (office supplies, ChefWorld)",
    "navigation": "the navigation game (goal reaching)",
}

FACTORIES = {
    "robot": {
        "finite": {
            "random": finite.RandomRobot,
            "oracle": finite.OracleRobot,
            "irl": finite.irl_robot,
            "aware": finite.aware_robot,
            "cirl-exact": lambda: finite.PolicyRobot("generalized"),
            "point-based": lambda: finite.PolicyRobot("point-based"),
        },
        "navigation": {  # "module:attr", imported on first use (torch, which `import cirl_mujoco` spares)
            "random": finite.RandomRobot,  # uniform over info.game's robot actions: any game's
            "oracle": "cirl_mujoco.agents.navigation:OracleRobot",
            "irl": "cirl_mujoco.agents.navigation:IRLRobot",
        },
    },
    "human model": {
        "finite": {
            "expert": finite.expert_human,
            "best-response": finite.best_response_human,
            "rational": lambda: finite.PolicyHuman("rational"),
            "boltzmann": lambda beta=5.0: finite.PolicyHuman("boltzmann", beta),
        },
        "navigation": {
            "expert": "cirl_mujoco.agents.navigation:expert_human",
            "instructive": "cirl_mujoco.agents.navigation:instructive_human",
        },
    },
}


def _names(kind: str) -> tuple[str, ...]:
    return tuple(dict.fromkeys(name for table in FACTORIES[kind].values() for name in table))


ROBOTS, HUMANS = _names("robot"), _names("human model")  # every built-in name, in listing order
DESCRIPTIONS = {
    "random": "uniform over R's actions (the lower reference)",
    "oracle": "knows θ: the full-information team optimum (the upper reference, privileged)",
    "irl": "classic IRL: assumes an expert human (finite: acts on its posterior; navigation: MaxEnt IRL)",
    "aware": "best response to the human's best response br(br(π_E)) (apprenticeship games)",
    "cirl-exact": "the generalized Bellman update's optimal CIRL policy",
    "point-based": "the point-based CIRL solver's policy",
    "expert": "demonstration by expert: the full-information optimum for θ",
    "best-response": "br(br(π_E)): best response to the irl robot (apprenticeship games)",
    "rational": "the CIRL coordination optimum's human policy",
    "boltzmann": "Boltzmann-rational human with rationality β (--beta)",
    "instructive": "instructive demonstration: reward minus η·‖φ_θ − φ(τ)‖² (--eta; default cross-validated)",
}


def _entry_points(group: str) -> dict:
    return {ep.name: ep for ep in metadata.entry_points(group=group)}


def _resolve(name: str, family: str, kind: str, group: str):
    if family not in FAMILIES:
        raise ValueError(f"unknown game family {family!r} (known: {', '.join(FAMILIES)})")
    builtins = FACTORIES[kind]
    if name in builtins[family]:
        factory = builtins[family][name]
        return _imported(factory, kind) if isinstance(factory, str) else factory
    elsewhere = [FAMILIES[f] for f, table in builtins.items() if name in table]
    if elsewhere:
        raise OtherFamilyError(
            f"{kind} '{name}' does not apply to {FAMILIES[family]}; it plays {' and '.join(elsewhere)}")
    installed = _entry_points(group)
    if name in installed:
        return installed[name].load()
    if ":" in name:
        return _imported(name, kind)
    known = sorted(builtins[family]) + sorted(installed)
    raise UnknownNameError(f"unknown {kind} '{name}' (known: {', '.join(known)}; or module:attr)")


def _imported(name: str, kind: str):
    """The attribute `attr` of module `module` for a name "module:attr"."""
    module_name, _, attr = name.partition(":")
    try:
        module = importlib.import_module(module_name)
    except ImportError as err:
        raise UnknownNameError(f"cannot import {kind} '{name}': {err}") from None
    try:
        return getattr(module, attr)
    except AttributeError:
        raise UnknownNameError(f"{kind} '{name}': module {module_name} has no attribute {attr}") from None


def _build(factory, name: str, kind: str, options: dict):
    given = {k: v for k, v in options.items() if v is not None}
    if given:
        try:
            params = inspect.signature(factory).parameters
        except (TypeError, ValueError):
            params = {}
        takes_any = any(p.kind is inspect.Parameter.VAR_KEYWORD for p in params.values())
        extra = sorted(k for k in given if k not in params and not takes_any)
        if extra:
            raise UserError(f"{kind} '{name}' takes no option {', '.join('--' + k for k in extra)}")
    agent = factory(**given)
    for method in ("reset", "act"):
        if not callable(getattr(agent, method, None)):
            raise UserError(f"{kind} '{name}' has no {method}() method (see cirl_mujoco.agents.protocol)")
    return agent


def make_robot(name: str, *, family: str, **options):
    """A fresh robot object for `name` in games of `family` (see the module docstring)."""
    return _build(_resolve(name, family, "robot", ROBOT_GROUP), name, "robot", options)


def make_human(name: str, *, family: str, **options):
    """A fresh human-model object for `name` in games of `family`."""
    return _build(_resolve(name, family, "human model", HUMAN_GROUP), name, "human model", options)


def is_privileged(robot) -> bool:
    """Whether the robot is given θ (an upper reference such as the oracle, never an entrant)."""
    return bool(getattr(robot, "privileged", False))


def listing() -> dict[str, list[dict]]:
    """Every robot and human model `list` shows: built-ins with a description and the game families
    they play, then plug-ins (which play every family)."""
    rows = {}
    for key, kind, group in (("robots", "robot", ROBOT_GROUP), ("humans", "human model", HUMAN_GROUP)):
        tables = FACTORIES[kind]
        rows[key] = [
            {"name": n, "description": DESCRIPTIONS[n], "source": "built-in",
             "families": [f for f, table in tables.items() if n in table]}
            for n in _names(kind)
        ]
        rows[key] += [
            {"name": n, "description": ep.value, "source": ep.dist.name if ep.dist else "entry point",
             "families": list(FAMILIES)}
            for n, ep in sorted(_entry_points(group).items())
        ]
    return rows
