"""Robots and human models by name: the built-in ones, `module:attr` names, and installed plug-ins.

A name resolves, in this order, to
- a built-in agent (ROBOTS / HUMANS below);
- an agent a pip-installed package registers under the entry-point group `cirl_mujoco.robots` or
  `cirl_mujoco.humans` (the entry point's name is the agent's name);
- `module:attr`, an importable factory: a class or function called with the options, returning an
  object with `reset(info)` and `act(observation)` (agents/protocol.py).
Options (e.g. Boltzmann β) are keyword arguments of the factory; a factory that does not take one
is told so in one line.
"""

from __future__ import annotations

import importlib
import inspect
from importlib import metadata

from cirl_mujoco.agents import finite
from cirl_mujoco.errors import UnknownNameError, UserError

ROBOT_GROUP, HUMAN_GROUP = "cirl_mujoco.robots", "cirl_mujoco.humans"

ROBOTS = {
    "random": finite.RandomRobot,
    "oracle": finite.OracleRobot,
    "irl": finite.irl_robot,
    "aware": finite.aware_robot,
    "cirl-exact": lambda: finite.PolicyRobot("generalized"),
    "point-based": lambda: finite.PolicyRobot("point-based"),
}
HUMANS = {
    "expert": finite.expert_human,
    "best-response": finite.best_response_human,
    "rational": lambda: finite.PolicyHuman("rational"),
    "boltzmann": lambda beta=5.0: finite.PolicyHuman("boltzmann", beta),
}
DESCRIPTIONS = {
    "random": "uniform over R's actions (the lower reference)",
    "oracle": "knows θ: the full-information team optimum (the upper reference, privileged)",
    "irl": "classic IRL: assumes an expert human, acts on its posterior",
    "aware": "best response to the human's best response br(br(π_E)) (apprenticeship games)",
    "cirl-exact": "the generalized Bellman update's optimal CIRL policy",
    "point-based": "the point-based CIRL solver's policy",
    "expert": "demonstration by expert: the full-information optimum for θ",
    "best-response": "br(br(π_E)): best response to the irl robot (apprenticeship games)",
    "rational": "the CIRL coordination optimum's human policy",
    "boltzmann": "Boltzmann-rational human with rationality β (--beta)",
}


def _entry_points(group: str) -> dict:
    return {ep.name: ep for ep in metadata.entry_points(group=group)}


def _resolve(name: str, builtins: dict, group: str, kind: str):
    if name in builtins:
        return builtins[name]
    installed = _entry_points(group)
    if name in installed:
        return installed[name].load()
    module_name, sep, attr = name.partition(":")
    if sep:
        try:
            module = importlib.import_module(module_name)
        except ImportError as err:
            raise UnknownNameError(f"cannot import {kind} '{name}': {err}") from None
        try:
            return getattr(module, attr)
        except AttributeError:
            raise UnknownNameError(f"{kind} '{name}': module {module_name} has no attribute {attr}") from None
    known = sorted(builtins) + sorted(installed)
    raise UnknownNameError(f"unknown {kind} '{name}' (known: {', '.join(known)}; or module:attr)")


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


def make_robot(name: str, **options):
    """A fresh robot object for `name` (see the module docstring)."""
    return _build(_resolve(name, ROBOTS, ROBOT_GROUP, "robot"), name, "robot", options)


def make_human(name: str, **options):
    """A fresh human-model object for `name`."""
    return _build(_resolve(name, HUMANS, HUMAN_GROUP, "human model"), name, "human model", options)


def is_privileged(robot) -> bool:
    """Whether the robot is given θ (an upper reference such as the oracle, never an entrant)."""
    return bool(getattr(robot, "privileged", False))


def listing() -> dict[str, list[dict]]:
    """Every robot and human model `list` shows: built-ins with a description, then plug-ins."""
    rows = {}
    for kind, builtins, group in (("robots", ROBOTS, ROBOT_GROUP), ("humans", HUMANS, HUMAN_GROUP)):
        rows[kind] = [{"name": n, "description": DESCRIPTIONS[n], "source": "built-in"} for n in builtins]
        rows[kind] += [
            {"name": n, "description": ep.value, "source": ep.dist.name if ep.dist else "entry point"}
            for n, ep in sorted(_entry_points(group).items())
        ]
    return rows
