"""Tests for rlcourse.envs.random_walk (Sutton & Barto Example 6.2, §7.1, §12.1)."""

from __future__ import annotations

import warnings

import gymnasium
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import rlcourse.envs  # noqa: F401  (registers the rlcourse/ ids)
from rlcourse.envs.random_walk import RandomWalk

pytestmark = pytest.mark.filterwarnings("error")


def transition_matrix(env: RandomWalk) -> tuple[np.ndarray, np.ndarray]:
    """Markov-chain view of P under the uniformly random action: (S, S) and expected reward."""
    S, A = env.observation_space.n, env.action_space.n
    M, r = np.zeros((S, S)), np.zeros(S)
    for s in range(S):
        for a in range(A):
            for p, s2, reward, _ in env.P[s][a]:
                M[s, s2] += p / A
                r[s] += p * reward / A
    return M, r


@pytest.mark.parametrize(
    "kwargs", [{}, {"n_states": 19}, {"controllable": True, "render_mode": "ansi"}]
)
def test_check_env_without_warnings(kwargs: dict) -> None:
    env = gymnasium.make("rlcourse/RandomWalk-v0", **kwargs)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        check_env(env.unwrapped)


@pytest.mark.parametrize(
    "kwargs", [{}, {"n_states": 19}, {"controllable": True, "render_mode": "ansi"}]
)
def test_check_env_bare_instance(kwargs: dict) -> None:
    # A bare instance has no spec, so the checker would warn that it cannot re-make it in
    # other render modes; the registered id above covers those.
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        check_env(RandomWalk(**kwargs), skip_render_check=True)


def test_spaces_and_start() -> None:
    env = RandomWalk()
    assert env.observation_space.n == 7 and env.action_space.n == 1
    obs, info = env.reset(seed=0)
    assert obs == 3 and info["prob"] == 1.0  # Example 6.2 starts in C
    assert RandomWalk(19).reset(seed=0)[0] == 10
    assert RandomWalk(5, controllable=True).action_space.n == 2


@pytest.mark.parametrize("n", [0, 4, -3])
def test_rejects_even_or_nonpositive_sizes(n: int) -> None:
    with pytest.raises(ValueError, match="odd"):
        RandomWalk(n)


def test_example_6_2_true_values() -> None:
    # Example 6.2: v(A..E) = 1/6, 2/6, ..., 5/6; the ends are terminal (value 0).
    np.testing.assert_allclose(
        RandomWalk().true_values(), [0, 1 / 6, 2 / 6, 3 / 6, 4 / 6, 5 / 6, 0]
    )


def test_19_state_true_values() -> None:
    # §7.1: with -1 on the left and +1 on the right, v(i) = -18/20, -16/20, ..., 18/20.
    env = RandomWalk(19)
    assert env.left_reward == -1.0
    expected = np.concatenate([[0.0], np.arange(-18, 19, 2) / 20, [0.0]])
    np.testing.assert_allclose(env.true_values(), expected, atol=1e-15)


@pytest.mark.parametrize("gamma", [1.0, 0.9])
@pytest.mark.parametrize("kwargs", [{}, {"n_states": 19}, {"n_states": 7, "controllable": True}])
def test_true_values_satisfy_bellman_equation(gamma: float, kwargs: dict) -> None:
    # v = r + γ P v on the non-terminal states (S&B eq. 3.14), computed from the P table.
    env = RandomWalk(**kwargs)
    M, r = transition_matrix(env)
    v = env.true_values(gamma)
    inner = slice(1, -1)
    np.testing.assert_allclose(v[inner], (r + gamma * M @ v)[inner], atol=1e-12)


def test_p_table_structure() -> None:
    env = RandomWalk()
    for end in (0, 6):
        assert env.P[end][0] == [(1.0, end, 0.0, True)]
    assert env.P[1][0] == [(0.5, 0, 0.0, True), (0.5, 2, 0.0, False)]
    assert env.P[5][0] == [(0.5, 4, 0.0, False), (0.5, 6, 1.0, True)]
    controllable = RandomWalk(5, controllable=True)
    assert controllable.P[5][1] == [(1.0, 6, 1.0, True)]
    assert controllable.P[2][0] == [(1.0, 1, 0.0, False)]


def test_episodes_average_the_true_value_of_the_centre() -> None:
    # Monte Carlo check of v(C) = 1/2 by stepping the environment itself.
    env = RandomWalk()
    env.reset(seed=1)
    returns = []
    for _ in range(2000):
        env.reset()
        total, done = 0.0, False
        while not done:
            _, r, done, truncated, _ = env.step(0)
            assert not truncated
            total += r
        returns.append(total)
    assert np.mean(returns) == pytest.approx(0.5, abs=0.04)


def test_custom_rewards_and_render() -> None:
    env = RandomWalk(3, left_reward=-2.0, right_reward=2.0, render_mode="ansi")
    np.testing.assert_allclose(env.true_values(), [0.0, -1.0, 0.0, 1.0, 0.0])
    env.reset(seed=0)
    assert env.render() == "T . @ . T\n"
    with pytest.raises(ValueError):
        env.step(1)
