"""The coordination POMDP handed to pomdp-py: its exact value iteration agrees with ours."""

import numpy as np
import pytest

from cirl_mujoco.core import CIRLGame, solve
from cirl_mujoco.core.solvers.pomdp_py_bridge import policy_trees_log10, pomdp_py_value
from cirl_mujoco.domains.kitchen.game import chef_world
from cirl_mujoco.errors import UserError

pytest.importorskip("pomdp_py")


def _game(seed, n_s, n_h, n_r, k, horizon, gamma=0.9):
    rng = np.random.default_rng(seed)
    T = rng.random((n_s, n_h, n_r, n_s))
    T /= T.sum(axis=-1, keepdims=True)
    P0 = rng.random((n_s, k))
    return CIRLGame(T, rng.normal(size=(n_s, n_h, n_r, k)), P0 / P0.sum(), gamma, horizon)


@pytest.mark.parametrize(
    "game",
    [_game(0, 2, 2, 2, 2, 1), _game(1, 2, 2, 1, 2, 2), _game(2, 1, 2, 2, 2, 2), _game(3, 1, 2, 1, 2, 3, 1.0)],
    ids=["h1", "h2-one-robot-action", "h2-one-state", "h3-undiscounted"],
)
def test_pomdp_py_value_iteration_agrees(game):
    # pomdp-py keeps γ in single precision, hence 1e-6 rather than 1e-9
    assert pomdp_py_value(game) == pytest.approx(solve(game, "generalized").value, abs=1e-6)


def test_pomdp_py_agrees_on_chef_world_horizon_one():
    game = chef_world([[1, 0], [0, 1]], 1, first="robot").game
    assert pomdp_py_value(game) == pytest.approx(0.5, abs=1e-6)


def test_tree_count_and_refusal():
    game = _game(0, 2, 2, 2, 2, 2)
    actions, observations = 2 * 2**2, 2 * 2
    assert policy_trees_log10(game) == pytest.approx(np.log10(actions * actions**observations))
    with pytest.raises(UserError, match="compounds discounts"):
        pomdp_py_value(_game(0, 1, 2, 1, 2, 3))
