"""Tests for rlcourse.policies: greedy, ε-greedy and softmax selection, schedules."""

from __future__ import annotations

import numpy as np
import pytest

from rlcourse.policies import (
    epsilon_greedy,
    epsilon_greedy_probs,
    exponential_schedule,
    greedy_action,
    greedy_mask,
    linear_schedule,
    softmax_action,
    softmax_probs,
)

pytestmark = pytest.mark.filterwarnings("error")


def frequencies(draws: np.ndarray, n_actions: int) -> np.ndarray:
    return np.bincount(np.ravel(draws), minlength=n_actions) / np.size(draws)


def test_greedy_action_unique_maximum() -> None:
    assert greedy_action(np.array([0.0, 2.0, 1.0]), 0) == 1
    assert isinstance(greedy_action([3.0, 1.0], 0), int)


def test_greedy_action_breaks_ties_uniformly() -> None:
    # S&B §2.2: ties broken randomly; np.argmax would always return action 1 here.
    rng = np.random.default_rng(0)
    q = np.array([0.0, 1.0, 1.0, -1.0, 1.0])
    draws = np.array([greedy_action(q, rng) for _ in range(6000)])
    assert set(np.unique(draws)) == {1, 2, 4}
    np.testing.assert_allclose(frequencies(draws, 5)[[1, 2, 4]], 1 / 3, atol=0.03)


def test_greedy_action_batched() -> None:
    rng = np.random.default_rng(1)
    q = np.zeros((4000, 3))
    q[:, 2] = -1.0
    actions = greedy_action(q, rng)
    assert actions.shape == (4000,)
    np.testing.assert_allclose(frequencies(actions, 3), [0.5, 0.5, 0.0], atol=0.03)
    q3 = np.arange(24.0).reshape(2, 3, 4)
    np.testing.assert_array_equal(greedy_action(q3, rng), np.full((2, 3), 3))


def test_greedy_mask() -> None:
    np.testing.assert_array_equal(greedy_mask([1.0, 3.0, 3.0]), [False, True, True])


def test_epsilon_greedy_probs_ties_share_greedy_mass() -> None:
    # π(a) = ε/|A| + (1-ε)/|A*| for the greedy actions A*.
    probs = epsilon_greedy_probs(np.array([1.0, 3.0, 3.0, 0.0]), 0.2)
    np.testing.assert_allclose(probs, [0.05, 0.45, 0.45, 0.05])
    np.testing.assert_allclose(epsilon_greedy_probs([1.0, 2.0], 0.0), [0.0, 1.0])
    np.testing.assert_allclose(epsilon_greedy_probs([1.0, 2.0, 5.0], 1.0), [1 / 3] * 3)


def test_epsilon_greedy_probs_batched() -> None:
    q = np.random.default_rng(2).normal(size=(5, 7, 4))
    q[0, 0] = 1.0
    probs = epsilon_greedy_probs(q, 0.1)
    assert probs.shape == q.shape
    np.testing.assert_allclose(probs.sum(axis=-1), 1.0)
    np.testing.assert_allclose(probs[0, 0], 0.25)
    best = q.argmax(axis=-1)
    np.testing.assert_allclose(np.take_along_axis(probs, best[..., None], -1)[1:], 0.925)


@pytest.mark.parametrize("epsilon", [-0.1, 1.5])
def test_epsilon_out_of_range(epsilon: float) -> None:
    with pytest.raises(ValueError, match="epsilon"):
        epsilon_greedy_probs([0.0, 1.0], epsilon)
    with pytest.raises(ValueError, match="epsilon"):
        epsilon_greedy([0.0, 1.0], epsilon, 0)


def test_epsilon_greedy_matches_its_probabilities() -> None:
    rng = np.random.default_rng(3)
    q = np.array([0.0, 2.0, 2.0, 1.0])
    draws = np.array([epsilon_greedy(q, 0.3, rng) for _ in range(20000)])
    np.testing.assert_allclose(frequencies(draws, 4), epsilon_greedy_probs(q, 0.3), atol=0.015)
    batched = epsilon_greedy(np.tile(q, (20000, 1)), 0.3, rng)
    np.testing.assert_allclose(frequencies(batched, 4), epsilon_greedy_probs(q, 0.3), atol=0.015)


def test_same_seed_same_actions() -> None:
    q = np.zeros((50, 6))
    np.testing.assert_array_equal(epsilon_greedy(q, 0.5, 7), epsilon_greedy(q, 0.5, 7))
    np.testing.assert_array_equal(softmax_action(q, 1.0, 7), softmax_action(q, 1.0, 7))


def test_softmax_probs_values_and_stability() -> None:
    np.testing.assert_allclose(softmax_probs([0.0, np.log(3.0)]), [0.25, 0.75])
    # Subtracting the max keeps exp() finite for huge values and tiny temperatures.
    np.testing.assert_allclose(softmax_probs([1000.0, 1000.0 + np.log(3.0)]), [0.25, 0.75])
    np.testing.assert_allclose(softmax_probs([1.0, 2.0, 2.0], 1e-6), [0.0, 0.5, 0.5])
    np.testing.assert_allclose(softmax_probs([1.0, 2.0, 3.0], 1e6), [1 / 3] * 3, atol=1e-5)
    np.testing.assert_allclose(softmax_probs([0.0, 1.0], 0.5), softmax_probs([0.0, 2.0]))
    batched = softmax_probs(np.random.default_rng(4).normal(size=(3, 5, 2)), 0.3)
    np.testing.assert_allclose(batched.sum(axis=-1), 1.0)


@pytest.mark.parametrize("temperature", [0.0, -1.0])
def test_softmax_rejects_nonpositive_temperature(temperature: float) -> None:
    with pytest.raises(ValueError, match="temperature"):
        softmax_probs([0.0, 1.0], temperature)


def test_softmax_action_frequencies() -> None:
    rng = np.random.default_rng(5)
    q = np.array([0.0, 1.0, 2.0])
    single = np.array([softmax_action(q, 1.0, rng) for _ in range(10000)])
    np.testing.assert_allclose(frequencies(single, 3), softmax_probs(q), atol=0.015)
    batched = softmax_action(np.tile(q, (20000, 1)), 1.0, rng)
    assert batched.shape == (20000,)
    np.testing.assert_allclose(frequencies(batched, 3), softmax_probs(q), atol=0.012)


def test_linear_schedule() -> None:
    schedule = linear_schedule(1.0, 0.1, 100)
    assert schedule(0) == pytest.approx(1.0)
    assert schedule(50) == pytest.approx(0.55)
    assert schedule(100) == pytest.approx(0.1)
    assert schedule(10_000) == pytest.approx(0.1)
    np.testing.assert_allclose(schedule(np.array([0, 25, 200])), [1.0, 0.775, 0.1])
    with pytest.raises(ValueError):
        linear_schedule(1.0, 0.0, 0)


def test_exponential_schedule() -> None:
    schedule = exponential_schedule(1.0, 0.05, 0.9)
    assert schedule(0) == pytest.approx(1.0)
    assert schedule(2) == pytest.approx(0.05 + 0.95 * 0.81)
    assert schedule(10_000) == pytest.approx(0.05)
    np.testing.assert_allclose(schedule(np.array([0, 1])), [1.0, 0.05 + 0.95 * 0.9])
    with pytest.raises(ValueError):
        exponential_schedule(1.0, 0.0, 1.5)
