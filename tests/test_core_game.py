"""CIRLGame validation: each malformed field is rejected with an error that names it."""

import numpy as np
import pytest

from cirl_mujoco.core import CIRLGame, GameSpecError


def _tiny(n_s=2, n_h=2, n_r=2, k=3):
    T = np.zeros((n_s, n_h, n_r, n_s))
    T[..., 0] = 1.0
    R = np.zeros((n_s, n_h, n_r, k))
    P0 = np.full((n_s, k), 1.0 / (n_s * k))
    return T, R, P0


def test_valid_game_exposes_sizes_and_prior():
    T, R, P0 = _tiny()
    game = CIRLGame(T, R, P0, discount=0.9, horizon=3)
    assert (game.num_states, game.num_human_actions, game.num_robot_actions, game.num_theta) == (2, 2, 2, 3)
    np.testing.assert_allclose(game.prior, [1 / 3] * 3)
    assert game.summary()["horizon"] == 3


@pytest.mark.parametrize(
    "mutate, field",
    [
        (lambda T, R, P0: (T[..., :1], R, P0), "transition"),
        (lambda T, R, P0: (T * 0.5, R, P0), "transition"),
        (lambda T, R, P0: (-T, R, P0), "transition"),
        (lambda T, R, P0: (T, R[:1], P0), "reward"),
        (lambda T, R, P0: (T, np.full_like(R, np.nan), P0), "reward"),
        (lambda T, R, P0: (T, R, P0[:, :2]), "initial"),
        (lambda T, R, P0: (T, R, P0 * 2), "initial"),
    ],
)
def test_malformed_tensors_name_the_field(mutate, field):
    T, R, P0 = mutate(*_tiny())
    with pytest.raises(GameSpecError, match=field):
        CIRLGame(T, R, P0, discount=1.0, horizon=1)


@pytest.mark.parametrize("gamma", [-0.1, 1.5])
def test_discount_outside_unit_interval(gamma):
    with pytest.raises(GameSpecError, match="discount"):
        CIRLGame(*_tiny(), discount=gamma, horizon=1)


@pytest.mark.parametrize("horizon", [0, -2, 1.5, True])
def test_bad_horizon(horizon):
    with pytest.raises(GameSpecError, match="horizon"):
        CIRLGame(*_tiny(), discount=1.0, horizon=horizon)


@pytest.mark.parametrize("values", [np.arange(4.0), np.float64(3.0), np.zeros((3, 1, 1))])
def test_theta_values_must_match_theta_axis(values):
    with pytest.raises(GameSpecError, match="theta_values"):
        CIRLGame(*_tiny(), discount=1.0, horizon=1, theta_values=values)


def test_tensors_are_read_only():
    game = CIRLGame(*_tiny(), discount=1.0, horizon=1)
    with pytest.raises(ValueError):
        game.reward[0, 0, 0, 0] = 1.0
