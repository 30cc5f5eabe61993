"""Beliefs over Θ: Bayes' rule in log space, impossible observations, and (hypothesis) properties."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from cirl_mujoco.core import Belief, ImpossibleObservationError


def test_update_is_bayes_rule():
    prior = Belief.from_probs([0.2, 0.3, 0.5])
    post = prior.update_with_probs([0.5, 0.0, 1.0])
    expected = np.array([0.1, 0.0, 0.5]) / 0.6
    np.testing.assert_allclose(post.probs, expected)
    assert post.log_probs[1] == -np.inf


def test_mean_in_theta_coordinates():
    b = Belief.from_probs([0.25, 0.75])
    assert b.mean(np.array([0.0, 1.0])) == pytest.approx(0.75)
    np.testing.assert_allclose(b.mean(np.array([[0.0, 2.0], [1.0, 0.0]])), [0.75, 0.5])


def test_observation_ruled_out_by_every_theta_is_an_error_not_nan():
    b = Belief.from_probs([0.0, 1.0, 0.0])
    with pytest.raises(ImpossibleObservationError, match="every θ"):
        b.update_with_probs([1.0, 0.0, 1.0])


def test_tiny_likelihoods_do_not_underflow_in_log_space():
    b = Belief.uniform(2)
    for _ in range(100):
        b = b.update(np.array([-800.0, -801.0]))
    np.testing.assert_allclose(b.probs, [1, np.exp(-100)] / (1 + np.exp(-100)))


def test_nan_likelihood_rejected():
    with pytest.raises(ValueError, match="NaN"):
        Belief.uniform(2).update(np.array([0.0, np.nan]))


@settings(max_examples=200, deadline=None)
@given(st.data())
def test_random_update_sequences_stay_normalised_and_finite(data):
    k = data.draw(st.integers(2, 10))
    prior = data.draw(arrays(np.float64, k, elements=st.floats(0.0, 1.0)).filter(lambda p: p.sum() > 1e-6))
    belief = Belief.from_probs(prior)
    for _ in range(data.draw(st.integers(1, 8))):
        lik = data.draw(arrays(np.float64, k, elements=st.floats(0.0, 1.0, allow_subnormal=False)))
        if not np.any((lik > 0) & (belief.log_probs > -np.inf)):
            with pytest.raises(ImpossibleObservationError):
                belief.update_with_probs(lik)
            continue
        belief = belief.update_with_probs(lik)
        assert np.all(np.isfinite(belief.probs))
        assert belief.probs.sum() == pytest.approx(1.0, abs=1e-12)
        assert np.all(belief.probs[lik == 0] == 0)
