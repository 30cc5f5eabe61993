"""Robots and human models by name: the built-in ones, `module:attr` names, and installed plug-ins.

Names resolve per game family, because what an agent computes depends on the game: "finite" (a
finite CIRLGame: office supplies, ChefWorld; agents/finite.py) and "navigation" (goal reaching's
NavigationView; agents/navigation.py). A task asks for its own family (`task.family`). A name
resolves, in this order, to
- a built-in agent of that family (FACTORIES below); a built-in of another family only is a one-line
  UserError saying where it applies (the leaderboard turns it into "n/a");
- an agent a pip-installed package registers under the entry-point group `cirl_mujoco.robots` or
  `cirl_mujoco.humans` (the entry point's name is the agent's name), for every family;
- `ppo:DIR`, a policy that `cirl-mujoco train` wrote to DIR (agents/learned.py), for every family;
- `module:attr`, an importable factory: a class or function called with the options, returning an
  object with `reset(info)` and `act(observation)` (agents/protocol.py), for every family;
- `fitted:OUT`, a human model fit-human fitted from play (agents/fitted.py), for finite games: data,
  not code, so it plays in this process.
Options (e.g. Boltzmann β, the instructive human's η) are keyword arguments of the factory; a
factory that does not take one is told so in one line. An outside agent is built and played in a
process of its own (agents/sandbox.py), its factory also given the `--robot-arg`/`--human-arg`
KEY=VALUE pairs; only the registry's PRIVILEGED robots (the built-in oracle) are ever given θ.
"""

from __future__ import annotations

import functools
import importlib
from importlib import metadata

from cirl_mujoco.agents import finite, fitted, imperfect, learned
from cirl_mujoco.agents.sandbox import Limits
from cirl_mujoco.agents.sandbox_child import GROUPS, options_not_taken
from cirl_mujoco.errors import OtherFamilyError, UnknownNameError, UserError

ROBOT_GROUP, HUMAN_GROUP = GROUPS["robot"], GROUPS["human model"]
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
            "bayes": finite.bayes_robot,
            "prior": finite.prior_robot,
            "cirl-exact": lambda: finite.PolicyRobot("generalized"),
            "point-based": lambda: finite.PolicyRobot("point-based"),
        },
        "navigation": {  # "module:attr", imported on first use (torch, which `import cirl_mujoco` spares)
            "random": finite.RandomRobot,  # uniform over info.game's robot actions: any game's
            "oracle": "cirl_mujoco.agents.navigation:OracleRobot",
            "irl": "cirl_mujoco.agents.navigation:IRLRobot",
            "bayes": "cirl_mujoco.agents.navigation:BayesRobot",
            "prior": "cirl_mujoco.agents.navigation:PriorRobot",
        },
    },
    "human model": {
        "finite": {
            "expert": finite.expert_human,
            "best-response": finite.best_response_human,
            "rational": lambda: finite.PolicyHuman("rational"),
            "boltzmann": lambda beta=5.0: finite.PolicyHuman("boltzmann", beta),
            "softmax": imperfect.softmax_human,
            "noisy": imperfect.noisy_human,
            "myopic": imperfect.MyopicHuman,
            "fumbling": imperfect.fumbling_human,
        },
        "navigation": {
            "expert": "cirl_mujoco.agents.navigation:expert_human",
            "instructive": "cirl_mujoco.agents.navigation:instructive_human",
            "softmax": imperfect.softmax_demonstrator,
            "noisy": "cirl_mujoco.agents.imperfect:noisy_demonstrator",
            "myopic": imperfect.MyopicDemonstrator,
            "fumbling": "cirl_mujoco.agents.imperfect:fumbling_demonstrator",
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
    "bayes": "assumes a Boltzmann-rational H (finite: softmax over Q*, β 5; navigation: the θ-grid posterior)",
    "prior": "infers nothing: acts on the prior over θ (the no-inference baseline every robot should beat)",
    "aware": "best response to the human's best response br(br(π_E)) (apprenticeship games)",
    "cirl-exact": "the generalized Bellman update's optimal CIRL policy",
    "point-based": "the point-based CIRL solver's policy",
    "expert": "demonstration by expert: the full-information optimum for θ",
    "best-response": "br(br(π_E)): best response to the irl robot (apprenticeship games)",
    "rational": "the CIRL coordination optimum's human policy",
    "boltzmann": "Boltzmann-rational human with rationality β (--beta)",
    "instructive": "instructive demonstration: reward minus η·‖φ_θ − φ(τ)‖² (--eta; default cross-validated)",
    "softmax": "Boltzmann-noisy expert: softmax over the full-information action values, β (--beta)",
    "noisy": "ε-noisy expert: a uniformly random action with probability 0.2",
    "myopic": "best for the current step only (goal reaching: the neighbouring cell of largest reward)",
    "fumbling": "chooses as the expert; its hand proxy carries out another action at episode.fumble_rate",
}


PRIVILEGED = frozenset({"oracle"})  # the only robots given θ: the registry decides, never the agent


def _entry_points(group: str) -> dict:
    return {ep.name: ep for ep in metadata.entry_points(group=group)}


BLIND_PREFIX = "blind:"


def _blind_plan(name: str) -> tuple[int, ...]:
    try:
        return tuple(int(a) for a in name[len(BLIND_PREFIX):].split(","))
    except ValueError:
        raise UserError(f"robot '{name}': a fixed plan is blind:A0,A1,... with integer actions") from None


def is_outside(name: str, kind: str) -> bool:
    """Whether `name` is an outside agent (an entry point or module:attr), played in a sandbox: a
    built-in of any game family is not, nor a fitted human model (data: agents/fitted.py)."""
    return (not any(name in table for table in FACTORIES[kind].values()) and not fitted.is_fitted(name)
            and not (kind == "robot" and name.startswith(BLIND_PREFIX)))


def is_outside_name(name: str, kind: str) -> bool:
    """Whether `name` names an outside agent of `kind`: an installed plug-in's, or a well-formed
    module:attr (which may still fail when it is built)."""
    group = ROBOT_GROUP if kind == "robot" else HUMAN_GROUP
    return name in _entry_points(group) or (":" in name and name_problem(name) is None)


def name_problem(name: str) -> str | None:
    """Why `name` cannot name any agent (empty, padded with spaces, or a ':' that is not
    module:attr), or None. Whether it names one of a game family's agents is `_resolve`'s to say."""
    if not name.strip():
        return "an agent's name cannot be empty"
    if name != name.strip():
        return f"{name!r}: an agent's name has no leading or trailing spaces"
    if name.startswith((learned.PREFIX, fitted.PREFIX, "population+", BLIND_PREFIX)):
        return None  # ppo:DIR, fitted:OUT, population+fitted:OUT: their own resolution checks the rest
    module_name, sep, attr = name.partition(":")
    if sep and not (module_name and attr and all(p.isidentifier() for p in (*module_name.split("."), attr))):
        return f"'{name}' is not module:attr (a dotted module path, ':', an attribute: Python identifiers)"
    return None


def _resolve(name: str, family: str, kind: str, group: str):
    """The factory of a built-in agent, or None for an outside one (resolved in its sandbox)."""
    if family not in FAMILIES:
        raise ValueError(f"unknown game family {family!r} (known: {', '.join(FAMILIES)})")
    builtins = FACTORIES[kind]
    if name in builtins[family]:
        factory = builtins[family][name]
        return _imported(factory, kind) if isinstance(factory, str) else factory
    if kind == "robot" and name.startswith(BLIND_PREFIX):  # a fixed plan, the floor's reference
        plan = _blind_plan(name)
        if family != "finite":
            raise OtherFamilyError(f"robot '{name}' does not apply to {FAMILIES[family]}; fixed plans play "
                                   f"{FAMILIES['finite']}")
        return functools.partial(finite.FixedPlanRobot, plan)
    if kind == "human model" and fitted.is_fitted(name):
        if family != "finite":
            raise OtherFamilyError(f"{kind} '{name}' does not apply to {FAMILIES[family]}; fitted human models "
                                   f"play {FAMILIES['finite']}")
        return functools.partial(fitted.fitted_human, name)
    elsewhere = [FAMILIES[f] for f, table in builtins.items() if name in table]
    if elsewhere:
        raise OtherFamilyError(
            f"{kind} '{name}' does not apply to {FAMILIES[family]}; it plays {' and '.join(elsewhere)}")
    if name in _entry_points(group):
        return None
    folder = learned.checkpoint_of(name) if kind == "robot" else None
    if folder is not None:  # ppo:DIR: played in a sandbox, as any outside agent (agents/learned.py)
        try:
            learned.check_checkpoint(folder)
        except ValueError as err:
            raise UserError(f"robot '{name}': {err}") from None
        return None
    problem = name_problem(name)
    if problem is None and ":" in name and not learned.checkpoint_of(name):
        return None
    known = sorted(builtins[family]) + sorted(_entry_points(group))
    why = f"{kind}: {problem}" if problem else f"unknown {kind} '{name}'"
    raise UnknownNameError(f"{why} (known: {', '.join(known)}; or module:attr)")


def _imported(name: str, kind: str):
    """The attribute `attr` of module `module` for a built-in's "module:attr"."""
    module_name, _, attr = name.partition(":")
    return getattr(importlib.import_module(module_name), attr)


def _build(factory, name: str, kind: str, options: dict, args: dict | None, limits: Limits | None,
           user: str | None):
    given = {k: v for k, v in options.items() if v is not None}
    if factory is None:
        from cirl_mujoco.agents.sandbox import SandboxedAgent

        return SandboxedAgent(name, kind, {**given, **(args or {})}, limits or Limits(), user)
    if args:
        flag = "--robot-arg" if kind == "robot" else "--human-arg"
        raise UserError(f"{kind} '{name}' is built in and takes no {flag} (its options are flags such as --beta)")
    extra = options_not_taken(factory, given)
    if extra:
        raise UserError(f"{kind} '{name}' takes no option {', '.join('--' + k for k in extra)}")
    return factory(**given)


def make_robot(name: str, *, family: str, args: dict | None = None, limits: Limits | None = None,
               user: str | None = None, **options):
    """A fresh robot object for `name` in games of `family` (see the module docstring): a built-in
    in this process, an outside robot in a sandbox of its own (agents/sandbox.py) built with the
    factory's keyword `args` (--robot-arg), played within `limits`, as the OS user `user` if given
    (--agent-user)."""
    return _build(_resolve(name, family, "robot", ROBOT_GROUP), name, "robot", options, args, limits, user)


def make_human(name: str, *, family: str, args: dict | None = None, limits: Limits | None = None,
               user: str | None = None, **options):
    """A fresh human-model object for `name` in games of `family` (as make_robot)."""
    return _build(_resolve(name, family, "human model", HUMAN_GROUP), name, "human model", options, args, limits,
                  user)


def is_privileged(name: str) -> bool:
    """Whether the robot named `name` is given θ: only the registry's PRIVILEGED (the oracle, an
    upper reference and never an entrant). What an agent says of itself counts for nothing."""
    return name in PRIVILEGED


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
    from cirl_mujoco.agents import population

    rows["population"] = {
        family: [{"name": m.name, "human": m.human, "beta": m.beta, "why": m.why} for m in population.members(family)]
        for family in FAMILIES
    }
    return rows
