"""Returns and Monte-Carlo values: hand-computed cases and Sutton & Barto (2018) Figure 3.2."""

from __future__ import annotations

import gymnasium
import numpy as np
import pytest

from rlcourse.envs.gridworld import GridWorld
from rlcourse.mdp import TabularMDP
from rlcourse.planning import uniform_policy
from rlcourse.rollout import (
    Episode,
    discounted_return,
    mc_state_values,
    returns_to_go,
    run_episode,
)

# S&B Figure 3.2 (right): v_pi of the equiprobable random policy on Example 3.5, gamma = 0.9.
FIGURE_3_2 = np.array(
    [
        [3.3, 8.8, 4.4, 5.3, 1.5],
        [1.5, 3.0, 2.3, 1.9, 0.5],
        [0.1, 0.7, 0.7, 0.4, -0.4],
        [-1.0, -0.4, -0.4, -0.6, -1.2],
        [-1.9, -1.3, -1.2, -1.4, -2.0],
    ]
)


def test_discounted_return_hand_computed() -> None:
    # S&B eq. 3.8: G_0 = 1 + 0.5 * 2 + 0.25 * 4 = 3.
    assert discounted_return([1.0, 2.0, 4.0], 0.5) == 3.0
    assert discounted_return([1.0, 2.0, 4.0], 1.0) == 7.0
    assert discounted_return([5.0, 9.0], 0.0) == 5.0
    assert discounted_return([], 0.9) == 0.0
    # S&B Exercise 3.9: gamma = 0.5, R_1 = 2 then an endless stream of 7s: G_0 = 2 + 0.5 * 14.
    assert discounted_return([2.0] + [7.0] * 200, 0.5) == pytest.approx(9.0)


def test_returns_to_go_hand_computed() -> None:
    # S&B Exercise 3.8: gamma = 0.5, R = -1, 2, 6, 3, 2 -> G_5..G_0 = 0, 2, 4, 8, 6, 2.
    np.testing.assert_array_equal(returns_to_go([-1.0, 2.0, 6.0, 3.0, 2.0], 0.5), [2, 6, 8, 4, 2])
    G = returns_to_go([1.0, 0.0, 2.0], 0.9, bootstrap=10.0)
    np.testing.assert_allclose(G, [1 + 0.81 * 2 + 0.729 * 10, 0.9 * 2 + 0.81 * 10, 2 + 9.0])
    assert returns_to_go([], 0.9).shape == (0,)
    rng = np.random.default_rng(3)
    rewards = rng.normal(size=40)
    G = returns_to_go(rewards, 0.7)
    assert G[0] == pytest.approx(discounted_return(rewards, 0.7))
    assert G[11] == pytest.approx(discounted_return(rewards[11:], 0.7))


def test_run_episode_with_table_policy_and_seed() -> None:
    env = GridWorld.example_4_1()
    pi = uniform_policy(16, 4)
    episode = run_episode(env, pi, seed=11)
    assert isinstance(episode, Episode)
    T = len(episode)
    assert episode.observations.shape == (T + 1,) and episode.actions.shape == (T,)
    assert episode.terminated and not episode.truncated
    assert episode.observations[-1] in (0, 15)
    np.testing.assert_array_equal(episode.states, episode.observations[:-1])
    # Example 4.1: -1 per step, so the return is minus the length.
    assert episode.total_reward() == -T
    again = run_episode(env, pi, seed=11)
    np.testing.assert_array_equal(again.actions, episode.actions)
    np.testing.assert_array_equal(again.observations, episode.observations)
    # Each transition is one the table allows.
    for s, a, r, s2 in zip(
        episode.states, episode.actions, episode.rewards, episode.observations[1:], strict=True
    ):
        assert env.P[int(s)][int(a)][0][1:3] == (s2, r)


def test_run_episode_truncation() -> None:
    env = GridWorld.example_3_5()  # continuing: only a step limit ends it
    episode = run_episode(env, lambda s: 0, seed=0, max_steps=7)
    assert len(episode) == 7 and episode.truncated and not episode.terminated
    limited = gymnasium.make("rlcourse/GridWorld-v0")  # max_episode_steps = 100
    episode = run_episode(limited, lambda s: 1, seed=0)
    assert len(episode) == 100 and episode.truncated and not episode.terminated


def test_mc_state_values_reproduce_figure_3_2() -> None:
    mdp = TabularMDP.from_env(GridWorld.example_3_5(), gamma=0.9)
    pi = uniform_policy(25, 4)
    horizon = 150
    V, stderr = mc_state_values(mdp, pi, n_rollouts=1000, horizon=horizon, seed=2018)
    # Exact v_pi (Bellman equation, eq. 3.14), independent of planning.py.
    P_pi, r_pi = mdp.P.mean(axis=1), mdp.R.mean(axis=1)
    v_exact = np.linalg.solve(np.eye(25) - 0.9 * P_pi, r_pi)
    bias = 0.9**horizon * np.abs(mdp.R).max() / (1 - 0.9)  # truncation: 1.4e-5 here
    assert np.all(stderr > 0) and np.all(stderr < 0.2)
    # Seeded statistical check: every state within 4 standard errors (plus truncation bias).
    assert np.all(np.abs(V - v_exact) <= 4 * stderr + bias)
    # S&B Figure 3.2, to its one printed decimal on top of the same allowance.
    assert np.all(np.abs(V - FIGURE_3_2.ravel()) <= 4 * stderr + bias + 0.05)
    V2, _ = mc_state_values(mdp, pi, n_rollouts=1000, horizon=horizon, seed=2018)
    np.testing.assert_array_equal(V, V2)


def test_mc_state_values_episodic_and_terminal() -> None:
    mdp = TabularMDP.from_env(GridWorld.example_4_1(), gamma=1.0)
    V, stderr = mc_state_values(mdp, uniform_policy(16, 4), n_rollouts=400, horizon=2000, seed=1)
    assert V[0] == 0.0 and V[15] == 0.0 and stderr[0] == 0.0
    # S&B Figure 4.1, k = infinity: v_pi(1) = -14, v_pi(3) = -22. A random-walk episode lasting
    # 2000 steps has negligible probability here, so the truncation bias is ~0.
    assert abs(V[1] + 14) < 4 * stderr[1]
    assert abs(V[3] + 22) < 4 * stderr[3]
    with pytest.raises(ValueError, match="n_rollouts"):
        mc_state_values(mdp, uniform_policy(16, 4), n_rollouts=1, horizon=5)
