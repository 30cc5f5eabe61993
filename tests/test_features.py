"""RBF features: the formula, the torch twin, and the cell layout the navigation game relies on."""

import numpy as np
import pytest
import torch
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from cirl_mujoco.core.features import cell_centres, rbf_features, rbf_features_torch


def test_value_at_centre_and_one_sigma_away():
    centres = np.array([[2.0, 3.0], [0.0, 0.0]])
    phi = rbf_features(np.array([[2.0, 3.0], [2.0, 4.5]]), centres, sigma=1.5)
    assert phi[0, 0] == 1.0
    assert phi[1, 0] == pytest.approx(np.exp(-1.0))
    assert phi[0, 1] == pytest.approx(np.exp(-np.hypot(2.0, 3.0) / 1.5))


def test_distance_is_euclidean_not_manhattan():
    phi = rbf_features(np.array([[1.0, 1.0]]), np.array([[0.0, 0.0]]), sigma=1.0)
    assert phi[0, 0] == pytest.approx(np.exp(-np.sqrt(2.0)))


@pytest.mark.parametrize("sigma", [0.0, -1.0, float("nan")])
def test_non_positive_sigma_is_rejected(sigma):
    with pytest.raises(ValueError, match="σ"):
        rbf_features(np.zeros((1, 2)), np.zeros((1, 2)), sigma)
    with pytest.raises(ValueError, match="σ"):
        rbf_features_torch(torch.zeros(1, 2), torch.zeros(1, 2), sigma)


coords = arrays(np.float64, st.tuples(st.integers(1, 6), st.just(2)), elements=st.floats(-20, 20))


@settings(max_examples=40, deadline=None)
@given(positions=coords, centres=coords, sigma=st.floats(0.1, 5.0))
def test_torch_twin_matches_numpy_and_stays_in_unit_interval(positions, centres, sigma):
    expected = rbf_features(positions, centres, sigma)
    got = rbf_features_torch(torch.as_tensor(positions), torch.as_tensor(centres), sigma).numpy()
    np.testing.assert_allclose(got, expected, rtol=1e-12, atol=0)
    assert np.all((expected > 0) | (expected == 0)) and np.all(expected <= 1.0)


def test_torch_twin_is_batched_over_centre_sets():
    positions = torch.as_tensor(cell_centres(4, 3))
    centres = torch.tensor([[[0.0, 0.0]], [[3.0, 2.0]]], dtype=torch.float64)
    phi = rbf_features_torch(positions, centres, 1.0)
    assert phi.shape == (2, 12, 1)
    assert phi[0, 0, 0] == 1.0 and phi[1, 11, 0] == 1.0


def test_cell_centres_are_row_major_with_x_the_column():
    xy = cell_centres(4, 3)
    assert xy.shape == (12, 2)
    assert xy[1].tolist() == [1.0, 0.0]
    assert xy[4].tolist() == [0.0, 1.0]
    assert xy[11].tolist() == [3.0, 2.0]
