"""Episodic REPS (curriculum_envs.teachers.reps): golden values, degenerate inputs, properties."""

from __future__ import annotations

import math
import warnings

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from curriculum_envs.teachers.reps import (
    reps_dual,
    reps_update,
    reps_weights,
    weighted_gaussian_fit,
    weights_kl,
)

EPSILON, ETA_MIN = 0.75, 0.05


@pytest.fixture(autouse=True)
def _warnings_are_errors():
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        yield


# --------------------------------------------------------------------------- weights
@pytest.mark.parametrize("rewards", [[0.0] * 8, [5.0] * 8, [-3.5] * 3, [1e300] * 4])
def test_equal_rewards_give_uniform_weights_and_eta_min(rewards):
    weights, eta = reps_weights(rewards, EPSILON, ETA_MIN)
    np.testing.assert_array_equal(weights, np.full(len(rewards), 1.0 / len(rewards)))
    assert eta == ETA_MIN


def test_single_sample_has_weight_one():
    weights, eta = reps_weights([0.3], EPSILON, ETA_MIN)
    assert weights.tolist() == [1.0]
    assert eta == ETA_MIN


def test_golden_two_samples_interior_eta():
    # p = (1/4, 3/4) means exp(1/η) = 3, i.e. η = 1/ln 3; its KL from uniform is ln 2 − H(p).
    entropy = -(0.25 * math.log(0.25) + 0.75 * math.log(0.75))
    epsilon = math.log(2.0) - entropy
    weights, eta = reps_weights([0.0, 1.0], epsilon, ETA_MIN)
    np.testing.assert_allclose(weights, [0.25, 0.75], atol=1e-7)
    assert eta == pytest.approx(1.0 / math.log(3.0), rel=1e-6)


def test_golden_eta_at_its_bound():
    # With N = 2 the KL can never exceed ln 2 < ε = 0.75: the dual is minimized at η_min = 1.
    weights, eta = reps_weights([0.0, 1.0], EPSILON, eta_min=1.0)
    assert eta == pytest.approx(1.0)
    np.testing.assert_allclose(weights, [1 / (1 + math.e), math.e / (1 + math.e)])


def test_weights_favour_the_best_sample_and_follow_the_ranking():
    rewards = np.array([0.1, 0.9, -0.4, 0.5, 0.0, 0.3, 0.7, 0.2])
    weights, _ = reps_weights(rewards, EPSILON, ETA_MIN)
    assert int(np.argmax(weights)) == 1
    np.testing.assert_array_equal(np.argsort(weights), np.argsort(rewards))


def test_kl_bound_is_met_when_eta_is_interior():
    rng = np.random.default_rng(3)
    for _ in range(5):
        rewards = rng.normal(size=16)
        weights, eta = reps_weights(rewards, EPSILON, ETA_MIN)
        assert eta > ETA_MIN
        assert weights_kl(weights) == pytest.approx(EPSILON, abs=1e-6)


def test_weights_are_invariant_to_shifting_and_scaling_rewards():
    rewards = np.array([0.0, 0.2, 1.0, 0.4, 0.7])
    weights, eta = reps_weights(rewards, EPSILON, 1e-6)
    shifted, eta_shifted = reps_weights(1000.0 * rewards - 7.0, EPSILON, 1e-6)
    np.testing.assert_allclose(weights, shifted, rtol=1e-6)
    assert eta_shifted == pytest.approx(1000.0 * eta, rel=1e-6)


def test_dual_gradient_matches_finite_differences():
    rewards = np.array([0.0, 0.3, -0.2, 1.0])
    for eta in (0.1, 0.5, 2.0):
        _, gradient = reps_dual(eta, rewards, EPSILON)
        h = 1e-6
        numeric = (reps_dual(eta + h, rewards, EPSILON)[0] - reps_dual(eta - h, rewards, EPSILON)[0]) / (2 * h)
        assert gradient == pytest.approx(numeric, rel=1e-5, abs=1e-8)


@pytest.mark.parametrize(
    "args",
    [
        ([], EPSILON, ETA_MIN),
        ([0.0, np.nan], EPSILON, ETA_MIN),
        ([0.0, 1.0], 0.0, ETA_MIN),
        ([0.0, 1.0], EPSILON, -1.0),
    ],
)
def test_bad_inputs_are_refused(args):
    with pytest.raises(ValueError):
        reps_weights(*args)


finite_rewards = st.lists(st.floats(allow_nan=False, allow_infinity=False), min_size=1, max_size=20)


@settings(max_examples=60, deadline=None)
@given(rewards=finite_rewards, epsilon=st.floats(0.01, 3.0), eta_min=st.floats(1e-4, 10.0))
def test_weights_are_a_distribution_within_the_kl_bound(rewards, epsilon, eta_min):
    weights, eta = reps_weights(rewards, epsilon, eta_min)
    assert weights.shape == (len(rewards),)
    assert np.isfinite(weights).all() and (weights >= 0).all()
    assert weights.sum() == pytest.approx(1.0)
    assert eta >= eta_min * (1 - 1e-12) and math.isfinite(eta)
    assert weights_kl(weights) <= epsilon + 1e-5


def test_kl_of_uniform_and_of_a_point_mass():
    assert weights_kl([0.25] * 4) == pytest.approx(0.0)
    assert weights_kl([0.0, 0.0, 1.0, 0.0]) == pytest.approx(math.log(4.0))


# ---------------------------------------------------------------- weighted Gaussian
def test_weighted_fit_equal_weights_is_the_unbiased_sample_covariance():
    mean, cov = weighted_gaussian_fit(np.array([[0.0], [2.0]]), [1.0, 1.0], ridge=0.0)
    assert mean.tolist() == [1.0]
    assert cov.tolist() == [[2.0]]


def test_weighted_fit_hand_example_2d():
    # Σd = 4, μ = (0.5, 0.5); scatter = [[3, -1], [-1, 3]]; Z = 4 − 6/4 = 2.5.
    samples = np.array([[0.0, 0.0], [2.0, 0.0], [0.0, 2.0]])
    mean, cov = weighted_gaussian_fit(samples, [2.0, 1.0, 1.0], ridge=0.0)
    np.testing.assert_allclose(mean, [0.5, 0.5])
    np.testing.assert_allclose(cov, [[1.2, -0.4], [-0.4, 1.2]])
    # the scale of the weights does not matter
    mean2, cov2 = weighted_gaussian_fit(samples, [0.5, 0.25, 0.25], ridge=0.0)
    np.testing.assert_allclose(mean2, mean)
    np.testing.assert_allclose(cov2, cov)


@pytest.mark.parametrize("weights", [[1.0, 0.0, 0.0], [1.0, 1e-300, 0.0]])
def test_degenerate_weights_collapse_onto_the_sample_plus_ridge(weights):
    samples = np.array([[1.0, 2.0], [3.0, 4.0], [5.0, 6.0]])
    mean, cov = weighted_gaussian_fit(samples, weights, ridge=1e-3)
    np.testing.assert_allclose(mean, [1.0, 2.0])
    np.testing.assert_allclose(cov, 1e-3 * np.eye(2), atol=1e-12)
    np.linalg.cholesky(cov)


def test_single_sample_fit_is_positive_definite():
    mean, cov = weighted_gaussian_fit(np.array([[0.5, 1.5]]), [1.0])
    assert mean.tolist() == [0.5, 1.5]
    np.linalg.cholesky(cov)


def test_fit_refuses_bad_shapes_and_weights():
    with pytest.raises(ValueError):
        weighted_gaussian_fit(np.array([0.0, 1.0]), [1.0, 1.0])
    with pytest.raises(ValueError):
        weighted_gaussian_fit(np.array([[0.0], [1.0]]), [0.0, 0.0])
    with pytest.raises(ValueError):
        weighted_gaussian_fit(np.array([[0.0], [1.0]]), [1.0])


# ------------------------------------------------------------------------ update
def test_reps_update_moves_towards_the_best_samples():
    rng = np.random.default_rng(0)
    samples = rng.normal(size=(16, 2))
    rewards = -np.linalg.norm(samples - np.array([1.0, -1.0]), axis=1)
    mean, cov, eta = reps_update(samples, rewards, EPSILON, ETA_MIN)
    assert np.linalg.norm(mean - [1.0, -1.0]) < np.linalg.norm(samples.mean(axis=0) - [1.0, -1.0])
    assert cov.shape == (2, 2) and np.allclose(cov, cov.T)
    np.linalg.cholesky(cov)
    assert eta > 0


def test_reps_update_with_equal_rewards_is_the_plain_sample_fit():
    samples = np.array([[0.0], [1.0], [2.0], [3.0]])
    mean, cov, eta = reps_update(samples, [0.0] * 4, EPSILON, ETA_MIN, ridge=0.0)
    assert mean.tolist() == [1.5]
    assert cov[0, 0] == pytest.approx(np.var([0, 1, 2, 3], ddof=1))
    assert eta == ETA_MIN
