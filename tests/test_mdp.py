"""TabularMDP: validation, from_env on gymnasium's toy-text environments, sparse dynamics."""

from __future__ import annotations

import types

import gymnasium
import numpy as np
import pytest
from gymnasium import spaces

from rlcourse.envs.gridworld import GridWorld
from rlcourse.mdp import TabularMDP

TOY_TEXT = {
    # id, kwargs, expected terminal states
    "frozenlake-slippery": ("FrozenLake-v1", {"is_slippery": True}, [5, 7, 11, 12, 15]),
    "frozenlake": ("FrozenLake-v1", {"is_slippery": False}, [5, 7, 11, 12, 15]),
    "cliffwalking": ("CliffWalking-v1", {}, [47]),
    "taxi": ("Taxi-v4", {}, None),
}


def taxi_delivered_states(env) -> list[int]:
    """Passenger at its destination with the taxi on that spot: the drop-off's result."""
    base = env.unwrapped
    return sorted(base.encode(*base.locs[dest], dest, dest) for dest in range(len(base.locs)))


def fake_env(P: dict, n_states: int, n_actions: int, initial=None):
    env = types.SimpleNamespace(
        P=P,
        observation_space=spaces.Discrete(n_states),
        action_space=spaces.Discrete(n_actions),
    )
    if initial is not None:
        env.initial_state_distrib = np.asarray(initial, dtype=float)
    return env


@pytest.mark.parametrize("key", TOY_TEXT)
def test_from_env_toy_text(key: str) -> None:
    env_id, kwargs, expected_terminal = TOY_TEXT[key]
    env = gymnasium.make(env_id, **kwargs)
    mdp = TabularMDP.from_env(env, gamma=0.9)
    S, A = env.observation_space.n, env.action_space.n
    assert (mdp.n_states, mdp.n_actions) == (S, A)
    assert mdp.P.shape == (S, A, S) and mdp.R.shape == (S, A) and mdp.terminal.shape == (S,)
    np.testing.assert_allclose(mdp.P.sum(axis=2), 1.0, atol=1e-12)
    if expected_terminal is None:
        expected_terminal = taxi_delivered_states(env)
    assert np.flatnonzero(mdp.terminal).tolist() == expected_terminal
    # R is the probability-weighted reward of the listed outcomes.
    table = env.unwrapped.P
    for s in (0, S // 2, S - 2):
        for a in range(A):
            assert mdp.R[s, a] == pytest.approx(sum(p * r for p, _, r, _ in table[s][a]))


def test_frozenlake_slippery_probabilities() -> None:
    mdp = TabularMDP.from_env(gymnasium.make("FrozenLake-v1", is_slippery=True), gamma=1.0)
    # Slippery: the intended move and the two perpendicular ones, 1/3 each. From the start
    # corner (0) moving right (2): right -> 1, up -> stay 0, down -> 4.
    np.testing.assert_allclose(mdp.P[0, 2, [0, 1, 4]], [1 / 3, 1 / 3, 1 / 3])
    # The only reward is +1 for entering the goal (15) from 14 or 11.
    assert mdp.R[14, 2] == pytest.approx(1 / 3)
    assert mdp.R[0].sum() == 0.0


def test_cliffwalking_cliff_is_not_terminal() -> None:
    mdp = TabularMDP.from_env(gymnasium.make("CliffWalking-v1"), gamma=1.0)
    # S&B Example 6.6: stepping into the cliff gives -100 and sends the agent back to start.
    assert mdp.R[36, 1] == -100.0
    assert mdp.P[36, 1, 36] == 1.0
    assert not mdp.terminal[36:47].any()


def test_validation_messages() -> None:
    P = np.full((2, 1, 2), 0.5)
    with pytest.raises(ValueError, match="shape"):
        TabularMDP(P[0], np.zeros((2, 1)), 0.9)
    with pytest.raises(ValueError, match="sum to 1"):
        TabularMDP(np.full((2, 1, 2), 0.4), np.zeros((2, 1)), 0.9)
    with pytest.raises(ValueError, match="negative"):
        TabularMDP(np.array([[[1.5, -0.5]], [[0.5, 0.5]]]), np.zeros((2, 1)), 0.9)
    with pytest.raises(ValueError, match="R must have shape"):
        TabularMDP(P, np.zeros((2, 2)), 0.9)
    with pytest.raises(ValueError, match="gamma"):
        TabularMDP(P, np.zeros((2, 1)), 1.5)
    with pytest.raises(ValueError, match="terminal"):
        TabularMDP(P, np.zeros((2, 1)), 0.9, terminal=[0, 1])
    with pytest.raises(ValueError, match="next_state"):
        TabularMDP.from_deterministic(np.array([[0], [2]]), np.zeros((2, 1)), 0.9)
    mdp = TabularMDP(P, np.zeros((2, 1)), 0.9)
    assert mdp.n_states == 2 and mdp.n_actions == 1 and not mdp.terminal.any()


def test_from_env_rejects_inconsistent_terminal_flags() -> None:
    # State 2 is entered terminating from 0 and non-terminating from 1; both reachable.
    P = {
        0: {0: [(1.0, 2, 1.0, True)], 1: [(1.0, 1, 0.0, False)]},
        1: {0: [(1.0, 2, 0.0, False)], 1: [(1.0, 1, 0.0, False)]},
        2: {0: [(1.0, 2, 0.0, True)], 1: [(1.0, 2, 0.0, True)]},
    }
    with pytest.raises(ValueError, match=r"states \[2\]"):
        TabularMDP.from_env(fake_env(P, 3, 2), gamma=0.9)
    # If no episode can reach state 1 (start is 0 and 0 never moves there), 2 is terminal.
    P[0][1] = [(1.0, 0, 0.0, False)]
    mdp = TabularMDP.from_env(fake_env(P, 3, 2, initial=[1, 0, 0]), gamma=0.9)
    assert mdp.terminal.tolist() == [False, False, True]
    with pytest.raises(ValueError, match="no toy-text"):
        TabularMDP.from_env(types.SimpleNamespace(), gamma=0.9)
    with pytest.raises(ValueError, match="total probability"):
        TabularMDP.from_env(fake_env({0: {0: [(0.5, 0, 0.0, False)]}}, 1, 1), gamma=0.9)


def test_expected_next_value_treats_terminal_as_zero() -> None:
    env = GridWorld.example_4_1()
    dense = TabularMDP.from_env(env, gamma=1.0)
    assert not dense.is_deterministic
    sparse = TabularMDP.from_deterministic(
        np.argmax(dense.P, axis=2), dense.R, 1.0, terminal=dense.terminal
    )
    V = np.arange(16.0)
    expected = np.empty((16, 4))
    for s in range(16):
        for a in range(4):
            [(_, s2, _, _)] = env.P[s][a]
            expected[s, a] = 0.0 if s2 in (0, 15) else V[s2]
    np.testing.assert_array_equal(dense.expected_next_value(V), expected)
    np.testing.assert_array_equal(sparse.expected_next_value(V), expected)
    np.testing.assert_array_equal(sparse.P, dense.P)  # built lazily on first access
    with pytest.raises(ValueError, match="shape"):
        dense.expected_next_value(np.zeros(3))


def test_sample_dense_frequencies_and_shapes() -> None:
    mdp = TabularMDP.from_env(gymnasium.make("FrozenLake-v1", is_slippery=True), gamma=0.9)
    n = 30_000
    s2 = mdp.sample(np.zeros(n, dtype=int), np.full(n, 2), rng=np.random.default_rng(0))
    assert s2.shape == (n,)
    freq = np.bincount(s2, minlength=16) / n
    # Binomial standard error sqrt(p(1-p)/n) = 0.0027 at p = 1/3: allow 5 of them.
    np.testing.assert_allclose(freq[[0, 1, 4]], 1 / 3, atol=5 * np.sqrt(2 / 9 / n))
    assert freq.sum() == pytest.approx(freq[[0, 1, 4]].sum())
    assert isinstance(mdp.sample(0, 2, rng=1), int)
    same = [mdp.sample(np.zeros(50, dtype=int), 2, rng=5) for _ in range(2)]
    np.testing.assert_array_equal(*same)
    grid = np.arange(6).reshape(2, 3)
    assert mdp.sample(grid, 1, rng=0).shape == (2, 3)


def test_sample_deterministic() -> None:
    mdp = TabularMDP.from_deterministic(np.array([[1, 0], [1, 1]]), np.zeros((2, 2)), 0.5)
    np.testing.assert_array_equal(mdp.sample([0, 0, 1], [0, 1, 0]), [1, 0, 1])


def test_large_deterministic_env_is_stored_sparsely() -> None:
    env = GridWorld.open_room(60)
    mdp = TabularMDP.from_env(env, gamma=0.9)
    assert mdp.is_deterministic and mdp.n_states == 3600
    assert mdp.next_state[0, 1] == 1 and mdp.R[3598, 1] == 1.0
