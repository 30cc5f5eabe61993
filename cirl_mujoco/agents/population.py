"""The human population: the partners a robot is scored with, held out from every robot.

A robot that is good with one formula for H (the expert, the rational teacher) may be useless with
a person, who teaches or does not, is noisy in one way or another, or fumbles. The population
makes the headline score one over humans that differ in kind, not in one parameter. Each episode
of `--human population` plays one member, drawn from the episode's own stream (splits.agent_seed
"population"), so the references meet the same member on the same seed and no robot can tell in
advance whom it plays. Members, and why each is in:

  rational     teaches: the CIRL coordination optimum's π_H (finite games; on goal reaching its
               place is taken by `instructive`, the paper's teaching demonstrator). A robot that reads teaching earns
               more than one that takes H for an expert.
  expert       does not teach: the full-information optimum for θ, ignoring what R learns.
  softmax-1    Boltzmann-noisy expert, β = 1: close to uniform. A robot that trusts every move fails.
  softmax-10   β = 10: noisy but informative.
  softmax-100  β = 100: nearly the expert. The three span two orders of magnitude.
  noisy        ε-noisy expert, ε = 0.2: right or uniformly wrong, a different noise from softmax's.
  myopic       best for the current step only: informative about θ, in a way no planner assumes.
  fumbling     chooses as the expert, but its hand proxy carries out a random other action at the
               spec's `episode.fumble_rate`: the wrong action, executed (and read back in physics)
               as well as any; a hand that fails to carry out its action is `scene.human.fumble_rate`.
The population is defined per game family (finite CIRL, navigation); `cirl-mujoco list` shows it.
Human models fitted from play join it by name: `population+fitted:OUT[+fitted:OUT2...]` is the
population with each fit (agents/fitted.py; finite games) as one more member, drawn like the others.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from cirl_mujoco.errors import UserError

NAME = "population"


@dataclass(frozen=True)
class Member:
    """A population member: its name, the registry's human model and the β it plays with."""

    name: str
    human: str
    beta: float | None
    why: str


_SHARED = (
    Member("expert", "expert", None, "does not teach: the full-information optimum, ignoring what R learns"),
    Member("softmax-1", "softmax", 1.0, "Boltzmann-noisy expert, β = 1 (nearly uniform)"),
    Member("softmax-10", "softmax", 10.0, "Boltzmann-noisy expert, β = 10"),
    Member("softmax-100", "softmax", 100.0, "Boltzmann-noisy expert, β = 100 (nearly the expert)"),
    Member("noisy", "noisy", None, "ε-noisy expert: a uniformly random action with probability 0.2"),
    Member("myopic", "myopic", None, "best for the current step only"),
    Member("fumbling", "fumbling", None,
           "chooses as the expert; its hand proxy carries out another action at episode.fumble_rate"),
)
MEMBERS = {
    "finite": (Member("rational", "rational", None, "teaches: the CIRL coordination optimum's π_H"), *_SHARED),
    "navigation": (Member("instructive", "instructive", None,
                          "teaches: the instructive demonstration (η cross-validated)"), *_SHARED),
}


def joined(name: str) -> tuple[str, ...] | None:
    """The fitted models a population name adds: () for "population", ("fitted:A", "fitted:B") for
    "population+fitted:A+fitted:B", None for a name that is no population. Anything but a fitted
    model after the "+" is a UserError."""
    from cirl_mujoco.agents.fitted import is_fitted

    if name == NAME:
        return ()
    if not name.startswith(NAME + "+"):
        return None
    extra = tuple(name[len(NAME) + 1:].split("+"))
    wrong = [e for e in extra if not is_fitted(e) or e == "fitted:"]
    if wrong:
        raise UserError(f"'{name}': only fitted human models (fitted:OUT) join the population, not "
                        f"{', '.join(repr(w) for w in wrong)}")
    return extra


def members(family: str, name: str = NAME) -> tuple[Member, ...]:
    """The members of population `name` (see `joined`) in `family`."""
    extra = joined(name) or ()
    return MEMBERS[family] + tuple(Member(e, e, None, "fitted from play (fit-human)") for e in extra)


def member(family: str, name: str) -> Member | None:
    """The member called `name` in `family`'s population, or None."""
    return next((m for m in MEMBERS[family] if m.name == name), None)


def resolve(family: str, name: str, beta: float | None, seed: int) -> tuple[str, float | None, str | None]:
    """(registry human model, β, member name or None) of a unit's human: a population name draws
    the member from `seed` (the episode's population stream), a member's name is that member, and
    any other name is the registry's human model with `beta`."""
    chosen = draw(family, seed, name) if joined(name) is not None else member(family, name)
    return (name, beta, None) if chosen is None else (chosen.human, chosen.beta, chosen.name)


def draw(family: str, seed: int, name: str = NAME) -> Member:
    """The member an episode plays, from its population stream's seed (uniform over members)."""
    pool = members(family, name)
    rng = np.random.default_rng(np.random.SeedSequence(int(seed)))
    return pool[int(rng.integers(len(pool)))]
