"""rlcourse.shaping: potential-based shaping keeps the optimal policy (Ng, Harada & Russell
1999, Theorem 1: Q*_Φ = Q* − Φ), exactly; bonuses that are not potential-based do not."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

from rlcourse.mdp import TabularMDP
from rlcourse.planning import q_from_v, value_iteration
from rlcourse.shaping import (
    CountBonus,
    CuriosityBonus,
    PotentialShaping,
    forward_model_update,
    shape,
    shaping_reward,
)


@pytest.fixture(scope="module")
def frozen_lake() -> TabularMDP:
    return TabularMDP.from_env(gym.make("FrozenLake-v1"), gamma=0.95)


def _q_star(mdp: TabularMDP) -> np.ndarray:
    V, _ = value_iteration(mdp, tol=1e-12)
    return q_from_v(mdp, V)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_shaped_q_star_is_q_star_minus_phi(frozen_lake, seed) -> None:
    phi = np.random.default_rng(seed).normal(scale=5.0, size=frozen_lake.n_states)
    shaped = shape(frozen_lake, phi)
    assert shaped.gamma == frozen_lake.gamma
    np.testing.assert_array_equal(shaped.P, frozen_lake.P)
    q, q_shaped = _q_star(frozen_lake), _q_star(shaped)
    live = ~frozen_lake.terminal
    np.testing.assert_allclose(q_shaped[live], (q - phi[:, None])[live], atol=1e-8)
    # Same optimal actions (up to ties) in every non-terminal state, ...
    best = np.isclose(q, q.max(axis=1, keepdims=True), atol=1e-9)
    best_shaped = np.isclose(q_shaped, q_shaped.max(axis=1, keepdims=True), atol=1e-9)
    np.testing.assert_array_equal(best_shaped[live], best[live])
    # ... which says something: in some states one action alone is best ...
    assert (best[live].sum(axis=1) == 1).any()
    # ... and the shaped task's greedy policy is optimal in the original task.
    greedy = q_shaped.argmax(axis=1)
    states = np.flatnonzero(live)
    np.testing.assert_allclose(q[states, greedy[states]], q.max(axis=1)[states], atol=1e-9)


def test_deterministic_storage_is_kept() -> None:
    # A 1-D corridor 0..4, actions left/right, +1 on reaching the terminal state 4.
    nxt = np.array([[max(s - 1, 0), min(s + 1, 4)] for s in range(5)])
    R = np.zeros((5, 2))
    R[3, 1] = 1.0
    terminal = np.array([False, False, False, False, True])
    mdp = TabularMDP.from_deterministic(nxt, R, 0.9, terminal)
    shaped = shape(mdp, np.arange(5.0))
    assert shaped.next_state is not None
    # F(3, right, 4) = 0.9·Φ(terminal)=0 − Φ(3) = −3: the terminal potential is zeroed.
    assert shaped.R[3, 1] == pytest.approx(1.0 - 3.0)
    assert shaped.R[1, 1] == pytest.approx(0.9 * 2 - 1)


def test_not_zeroing_the_terminal_potential_changes_the_optimal_policy() -> None:
    # Two ways out of state 0 into the terminal state 2: exit now for +1 (action 0), or step
    # to state 1 and exit there for +1 (action 1). With γ = 0.9, exiting now is optimal.
    nxt = np.array([[2, 1], [2, 2], [2, 2]])
    R = np.array([[1.0, 0.0], [1.0, 1.0], [0.0, 0.0]])
    terminal = np.array([False, False, True])
    mdp = TabularMDP.from_deterministic(nxt, R, 0.9, terminal)
    phi = np.array([0.0, 0.0, -10.0])
    assert np.argmax(_q_star(mdp)[0]) == 0
    assert np.argmax(_q_star(shape(mdp, phi))[0]) == 0  # Φ(terminal) zeroed: invariant
    # The mistake: pay γΦ(terminal) on arrival. Exiting now then earns 1 + 0.9·(−10) = −8,
    # dawdling 0.9·(1 − 9) = −7.2: the shaped task now prefers the longer path.
    wrong = TabularMDP.from_deterministic(nxt, R + 0.9 * phi[nxt] - phi[:, None], 0.9, terminal)
    q_wrong = _q_star(wrong)
    assert q_wrong[0] == pytest.approx([-8.0, -7.2])


def test_shaping_reward_handles_termination_and_truncation() -> None:
    assert float(shaping_reward(2.0, 3.0, 0.5, False)) == pytest.approx(-0.5)
    assert float(shaping_reward(2.0, 3.0, 0.5, True)) == pytest.approx(-2.0)
    np.testing.assert_allclose(
        shaping_reward([1.0, 1.0], [4.0, 4.0], 0.5, [False, True]), [1.0, -1.0]
    )


def test_wrapper_adds_f_and_sums_to_minus_phi_of_the_start() -> None:
    env = gym.make("FrozenLake-v1", is_slippery=False)
    phi = np.linspace(1.0, 2.0, 16)
    wrapped = PotentialShaping(env, phi, gamma=1.0)
    obs, _ = wrapped.reset(seed=0)
    total_bonus, done = 0.0, False
    for a in [2, 2, 1, 1, 1, 2]:  # right, right, down, down, down, right: reaches the goal
        obs, r, terminated, truncated, info = wrapped.step(a)
        total_bonus += info["shaping"]
        done = terminated or truncated
    assert done and obs == 15 and r == pytest.approx(1.0 + info["shaping"])
    # With γ = 1 the bonuses telescope to Φ(terminal) − Φ(s0) = 0 − Φ(0).
    assert total_bonus == pytest.approx(-phi[0])


def test_count_bonus_fades_and_curiosity_stays_on_noise() -> None:
    env = CountBonus(gym.make("FrozenLake-v1", is_slippery=False), beta=1.0)
    env.reset(seed=0)
    bonuses = [env.step(0)[4]["bonus"] for _ in range(4)]  # stays in state 0 (left wall)
    np.testing.assert_allclose(bonuses, 1 / np.sqrt([1, 2, 3, 4]))

    predictable = CuriosityBonus(gym.make("FrozenLake-v1", is_slippery=False), lr=0.5)
    predictable.reset(seed=0)
    errors = [predictable.step(0)[4]["bonus"] for _ in range(20)]
    assert errors[-1] < 1e-6 < errors[0]
    noisy = CuriosityBonus(gym.make("FrozenLake-v1", is_slippery=True), lr=0.1)
    noisy.reset(seed=0)
    tail = []
    for t in range(400):
        _, _, term, trunc, info = noisy.step(0)
        if t > 200:
            tail.append(info["bonus"])
        if term or trunc:
            noisy.reset()
    assert np.mean(tail) > 0.1, "a random outcome keeps the prediction error up"


def test_td_control_learns_the_shaped_values_through_the_wrapper() -> None:
    # A 1×5 corridor, +1 for entering the right end (terminal). Q-learning on the wrapped
    # environment must learn Q*_Φ = Q* − Φ: the learner sees the shaped reward (no fast path
    # around the wrapper), and the invariance holds for the values it learns.
    from rlcourse.control import q_learning
    from rlcourse.envs.gridworld import GridWorld
    from rlcourse.planning import q_from_v, value_iteration

    def corridor() -> GridWorld:
        return GridWorld(
            1,
            5,
            jumps={},
            terminal={(0, 4): 1.0},
            step_reward=0.0,
            off_grid_reward=0.0,
            start=(0, 0),
        )

    phi = np.array([3.0, -1.0, 2.0, 0.5, 7.0])  # arbitrary; the terminal entry is ignored
    mdp = TabularMDP.from_env(corridor(), gamma=0.9)
    V, _ = value_iteration(mdp, tol=1e-12)
    target = q_from_v(mdp, V) - np.where(mdp.terminal, 0.0, phi)[:, None]
    wrapped = PotentialShaping(corridor(), phi, gamma=0.9)
    Q, _ = q_learning(wrapped, 400, alpha=0.5, gamma=0.9, epsilon=0.5, seed=0)
    Q_plain, _ = q_learning(corridor(), 400, alpha=0.5, gamma=0.9, epsilon=0.5, seed=0)
    np.testing.assert_allclose(Q[:4], target[:4], atol=0.02)
    assert not np.allclose(Q[:4], Q_plain[:4], atol=0.1), "the learner ignored the wrapper"
    assert (Q[:4].argmax(axis=1) == Q_plain[:4].argmax(axis=1)).all()


def test_a_forward_models_error_on_noise_stays_above_a_new_transitions() -> None:
    # Chapter 11's noisy TV: a model stepping α towards each sample of K equally likely
    # outcomes averages (1 − 1/K)·2/(2 − α) (the outcome's variance plus the model's own),
    # above the error 1 − 1/S of a transition seen for the first time.
    K, S, lr = 8, 128, 0.5
    first, _ = forward_model_update(np.full(S, 1 / S), 3, lr)
    assert float(first) == pytest.approx(1 - 1 / S)
    rng = np.random.default_rng(0)
    prediction, errors = np.full(S, 1 / S), []
    for outcome in rng.integers(K, size=20_000):
        error, prediction = forward_model_update(prediction, outcome, lr)
        errors.append(float(error))
    assert np.mean(errors[100:]) == pytest.approx((1 - 1 / K) * 2 / (2 - lr), rel=0.02)
    assert np.mean(errors[100:]) > float(first)
    # A batch of pairs at once gives each its own error and update.
    batch, updated = forward_model_update(np.full((2, S), 1 / S), np.array([0, 5]), lr)
    np.testing.assert_allclose(batch, 1 - 1 / S)
    assert updated[0, 0] == updated[1, 5] == pytest.approx(1 / S + lr * (1 - 1 / S))
