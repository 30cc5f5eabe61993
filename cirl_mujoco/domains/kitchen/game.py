"""ChefWorld (Malik et al. 2018, docs/theory.md §4) as a finite `CIRLGame`; pure numpy, no physics.

A pot holds counts of `n` ingredients. θ indexes the human's recipe, a target count per ingredient.
An agent that moves adds one unit of one ingredient or waits. Either turns alternate (the human's
first unless `first="robot"`), or, with `first="both"`, both agents move at every step, as in Malik
et al.'s experiments: the pot gains what each of them added. The shared reward is 1 on the step the
pot first holds exactly H's recipe.

Modelling choices for alternating turns:
- `CIRLGame` gives both players an action every step, so the player who is not on turn still picks
  one, and the other sees it. Were its non-waiting actions harmless no-ops, the human could signal θ
  through them for free (cheap talk), which would trivialise the game. So acting out of turn ruins
  the dish: a rational player never does it, and only the mover's action shapes the pot.
- A pot that no recipe can still become (too much of something for every recipe) is merged into the
  same "ruined" sink: no θ can earn anything from it, so the merge changes no value, and it keeps the
  state space to the pots on the way to some recipe.
State s = 2·(pot index) + (0 on the human's turn, 1 on the robot's); the last state is the sink.
With both moving there is no turn and no move out of turn: s is the pot index, the sink comes last,
and a pot no recipe can still become is the sink as before. Malik et al. cap each count at 6; the
sink makes that cap moot (a live pot never holds more of an ingredient than some recipe asks for),
so |S| is the number of pots below some recipe, plus one.
Action 0 is "wait" and action 1 + i adds ingredient i, for both players.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass

import numpy as np

from cirl_mujoco.core.game import CIRLGame
from cirl_mujoco.errors import SpecError

WAIT = 0
TURNS = ("human", "robot")  # who is on turn at a state, when turns alternate
FIRST = (*TURNS, "both")  # who moves first; "both": the two move together at every step
DISCOUNT = 0.95
MIN_INGREDIENTS, MAX_INGREDIENTS = 2, 7
MAX_TRANSITION_ENTRIES = 50_000_000  # float64 entries of the dense T[s, a_H, a_R, s'], at most


@dataclass(frozen=True, eq=False)
class ChefWorld:
    """The game plus the map between its state indices and pot contents / turns."""

    recipes: np.ndarray  # [K, n] target counts, one row per θ
    pots: tuple[tuple[int, ...], ...]  # the pots some recipe can still become, by index
    game: CIRLGame
    first: str = "human"  # one of FIRST

    @property
    def ingredients(self) -> int:
        return self.recipes.shape[1]

    @property
    def _per_pot(self) -> int:
        """States per pot: one per turn, or one when both move."""
        return 1 if self.first == "both" else 2

    @property
    def ruined(self) -> int:
        return self._per_pot * len(self.pots)

    def state(self, pot, turn: str) -> int:
        """The state index of `pot` (counts per ingredient) with `turn` to move ("both" when both move
        at every step); ruined if no recipe fits."""
        pot = tuple(int(c) for c in pot)
        if len(pot) != self.ingredients:
            raise SpecError(f"pot: expected {self.ingredients} counts, got {len(pot)}")
        turns = ("both",) if self.first == "both" else TURNS
        if turn not in turns:
            raise SpecError(f"turn: must be one of {', '.join(turns)}, got '{turn}'")
        if pot not in self.pots:
            return self.ruined
        return self._per_pot * self.pots.index(pot) + turns.index(turn)

    def pot(self, s: int) -> tuple[int, ...] | None:
        """Counts in the pot at state s; None for the ruined sink."""
        return None if s == self.ruined else self.pots[s // self._per_pot]

    def turn(self, s: int) -> str | None:
        """Whose move it is at state s ("both" when both move at every step); None for the ruined sink."""
        if s == self.ruined:
            return None
        return "both" if self.first == "both" else TURNS[s % 2]


def chef_world(recipes, horizon: int, discount: float = DISCOUNT, first: str = "human") -> ChefWorld:
    """The ChefWorld game for `recipes` (one row of target counts per θ), uniform prior over them."""
    recipes = check_recipes(recipes)
    if first not in FIRST:
        raise SpecError(f"first: must be one of {', '.join(FIRST)}, got '{first}'")
    k, n = recipes.shape
    pots = _alive_pots(recipes)
    n_s, n_a = (1 if first == "both" else 2) * len(pots) + 1, n + 1
    if n_s * n_s * n_a * n_a > MAX_TRANSITION_ENTRIES:
        raise SpecError(f"recipes give {n_s} states; the transition tensor would be too large")
    if first == "both":
        T, R, P0, names = _simultaneous(recipes, pots)
    else:
        T, R, P0, names = _alternating(recipes, pots, first)
    actions = ["wait"] + [f"add{i}" for i in range(n)]
    game = CIRLGame(
        transition=T,
        reward=R,
        initial=P0,
        discount=discount,
        horizon=horizon,
        theta_values=np.arange(k, dtype=np.float64),
        state_names=names,
        human_action_names=actions,
        robot_action_names=actions,
    )
    return ChefWorld(recipes=recipes, pots=tuple(pots), game=game, first=first)


def _empty(recipes: np.ndarray, pots: list[tuple[int, ...]], per_pot: int):
    """T and R with only the sink (the last state) filled in, and the index of each pot."""
    k, n = recipes.shape
    n_s, n_a = per_pot * len(pots) + 1, n + 1
    T = np.zeros((n_s, n_a, n_a, n_s))
    T[-1, :, :, -1] = 1.0
    return T, np.zeros((n_s, n_a, n_a, k)), {p: i for i, p in enumerate(pots)}


def _alternating(recipes: np.ndarray, pots: list[tuple[int, ...]], first: str):
    """T, R, P0 and state names when turns alternate: acting out of turn ruins the dish."""
    k, n = recipes.shape
    T, R, index = _empty(recipes, pots, 2)
    n_s, n_a, ruined = T.shape[0], T.shape[1], T.shape[0] - 1
    for i, pot in enumerate(pots):
        for turn in range(2):
            s = 2 * i + turn
            for a_h, a_r in itertools.product(range(n_a), repeat=2):
                mover, other = (a_h, a_r) if turn == 0 else (a_r, a_h)
                if other != WAIT:
                    T[s, a_h, a_r, ruined] = 1.0
                    continue
                if mover == WAIT:
                    T[s, a_h, a_r, 2 * i + 1 - turn] = 1.0
                    continue
                after = list(pot)
                after[mover - 1] += 1
                j = index.get(tuple(after))
                if j is None:
                    T[s, a_h, a_r, ruined] = 1.0
                    continue
                T[s, a_h, a_r, 2 * j + 1 - turn] = 1.0
                R[s, a_h, a_r] = np.all(recipes == np.array(after), axis=1)
    P0 = np.zeros((n_s, k))
    P0[2 * index[(0,) * n] + TURNS.index(first)] = 1.0 / k
    names = [f"{'HR'[t]}:{','.join(map(str, p))}" for p in pots for t in range(2)] + ["ruined"]
    return T, R, P0, names


def _simultaneous(recipes: np.ndarray, pots: list[tuple[int, ...]]):
    """T, R, P0 and state names when both move at every step: the pot gains both agents' units."""
    k, n = recipes.shape
    T, R, index = _empty(recipes, pots, 1)
    n_s, n_a, ruined = T.shape[0], T.shape[1], T.shape[0] - 1
    for i, pot in enumerate(pots):
        for a_h, a_r in itertools.product(range(n_a), repeat=2):
            after = np.array(pot)
            for a in (a_h, a_r):
                if a != WAIT:
                    after[a - 1] += 1
            j = index.get(tuple(after.tolist()))
            T[i, a_h, a_r, ruined if j is None else j] = 1.0
            if j is not None and (a_h, a_r) != (WAIT, WAIT):
                R[i, a_h, a_r] = np.all(recipes == after, axis=1)
    P0 = np.zeros((n_s, k))
    P0[index[(0,) * n]] = 1.0 / k
    names = [f"B:{','.join(map(str, p))}" for p in pots] + ["ruined"]
    return T, R, P0, names


def check_recipes(recipes) -> np.ndarray:
    """Recipes as a [K, n] int array: 2–7 ingredients, counts ≥ 0, each non-empty, all distinct."""
    try:
        array = np.asarray(recipes)
    except ValueError:
        raise SpecError("recipes: every recipe must list one count per ingredient") from None
    if array.ndim != 2 or array.shape[0] < 1:
        raise SpecError("recipes: expected a non-empty list of equal-length count lists")
    if not np.issubdtype(array.dtype, np.integer):
        raise SpecError("recipes: counts must be integers")
    n = array.shape[1]
    if not MIN_INGREDIENTS <= n <= MAX_INGREDIENTS:
        raise SpecError(f"recipes: {n} ingredients, must be {MIN_INGREDIENTS} to {MAX_INGREDIENTS}")
    if array.min() < 0:
        raise SpecError("recipes: counts must be ≥ 0")
    if np.any(array.sum(axis=1) == 0):
        raise SpecError(f"recipes: recipe {int(np.argmin(array.sum(axis=1)))} is empty")
    if len({tuple(r) for r in array.tolist()}) != array.shape[0]:
        raise SpecError("recipes: two recipes are identical, so θ would not be identifiable")
    return array.astype(np.int64)


def random_recipes(ingredients: int, count: int, size: int, seed: int) -> np.ndarray:
    """`count` distinct recipes of `size` units each over `ingredients` kinds, drawn by `seed`."""
    pool = [c for c in itertools.product(range(size + 1), repeat=ingredients) if sum(c) == size]
    if count > len(pool):
        raise SpecError(f"only {len(pool)} distinct recipes of {size} units over {ingredients} ingredients")
    pick = np.random.default_rng(seed).choice(len(pool), size=count, replace=False)
    return np.array([pool[i] for i in sorted(pick)], dtype=np.int64)


def _alive_pots(recipes: np.ndarray) -> list[tuple[int, ...]]:
    """Every pot below some recipe (the union of the recipes' down-sets), sorted."""
    pots = set()
    for recipe in recipes:
        pots.update(itertools.product(*(range(c + 1) for c in recipe)))
    return sorted(pots)
