"""ChefWorld (Malik et al. 2018, PAPERS.md §3) as a finite `CIRLGame`; pure numpy, no physics.

A pot holds counts of `n` ingredients. θ indexes the human's recipe, a target count per ingredient.
Turns alternate (the human's first unless `first="robot"`); on its turn an agent adds one unit of one
ingredient or waits. The shared reward is 1 on the step the pot first holds exactly H's recipe.

Two modelling choices:
- `CIRLGame` gives both players an action every step, so the player who is not on turn still picks
  one, and the other sees it. Were its non-waiting actions harmless no-ops, the human could signal θ
  through them for free (cheap talk), which would trivialise the game. So acting out of turn ruins
  the dish: a rational player never does it, and only the mover's action shapes the pot.
- A pot that no recipe can still become (too much of something for every recipe) is merged into the
  same "ruined" sink: no θ can earn anything from it, so the merge changes no value, and it keeps the
  state space to the pots on the way to some recipe.
State s = 2·(pot index) + (0 on the human's turn, 1 on the robot's); the last state is the sink.
Action 0 is "wait" and action 1 + i adds ingredient i, for both players.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass

import numpy as np

from cirl_mujoco.core.game import CIRLGame
from cirl_mujoco.errors import SpecError

WAIT = 0
TURNS = ("human", "robot")
DISCOUNT = 0.95
MIN_INGREDIENTS, MAX_INGREDIENTS = 2, 7
MAX_TRANSITION_ENTRIES = 50_000_000  # float64 entries of the dense T[s, a_H, a_R, s'], at most


@dataclass(frozen=True, eq=False)
class ChefWorld:
    """The game plus the map between its state indices and pot contents / turns."""

    recipes: np.ndarray  # [K, n] target counts, one row per θ
    pots: tuple[tuple[int, ...], ...]  # the pots some recipe can still become, by index
    game: CIRLGame

    @property
    def ingredients(self) -> int:
        return self.recipes.shape[1]

    @property
    def ruined(self) -> int:
        return 2 * len(self.pots)

    def state(self, pot, turn: str) -> int:
        """The state index of `pot` (counts per ingredient) with `turn` to move; ruined if no recipe fits."""
        pot = tuple(int(c) for c in pot)
        if len(pot) != self.ingredients:
            raise SpecError(f"pot: expected {self.ingredients} counts, got {len(pot)}")
        if turn not in TURNS:
            raise SpecError(f"turn: must be one of {', '.join(TURNS)}, got '{turn}'")
        if pot not in self.pots:
            return self.ruined
        return 2 * self.pots.index(pot) + TURNS.index(turn)

    def pot(self, s: int) -> tuple[int, ...] | None:
        """Counts in the pot at state s; None for the ruined sink."""
        return None if s == self.ruined else self.pots[s // 2]

    def turn(self, s: int) -> str | None:
        """Whose move it is at state s; None for the ruined sink."""
        return None if s == self.ruined else TURNS[s % 2]


def chef_world(recipes, horizon: int, discount: float = DISCOUNT, first: str = "human") -> ChefWorld:
    """The ChefWorld game for `recipes` (one row of target counts per θ), uniform prior over them."""
    recipes = check_recipes(recipes)
    if first not in TURNS:
        raise SpecError(f"first: must be one of {', '.join(TURNS)}, got '{first}'")
    k, n = recipes.shape
    pots = _alive_pots(recipes)
    n_s, n_a = 2 * len(pots) + 1, n + 1
    if n_s * n_s * n_a * n_a > MAX_TRANSITION_ENTRIES:
        raise SpecError(f"recipes give {n_s} states; the transition tensor would be too large")
    index = {p: i for i, p in enumerate(pots)}
    ruined = n_s - 1
    T = np.zeros((n_s, n_a, n_a, n_s))
    R = np.zeros((n_s, n_a, n_a, k))
    T[ruined, :, :, ruined] = 1.0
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
    return ChefWorld(recipes=recipes, pots=tuple(pots), game=game)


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
