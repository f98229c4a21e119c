"""rlcourse.policy_gradient: the weights, the REINFORCE estimate against exact gradients of
one-step problems, baselines (unbiased, less variance), and REINFORCE with a learned baseline
solving CartPole-v1."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

from rlcourse import nn
from rlcourse import policy_gradient as pg
from rlcourse.evaluation import evaluate

pytestmark = pytest.mark.filterwarnings("error")


class OneStep(gym.Env):
    """One action, one reward, done: J = E[r(A)] has an exact gradient."""

    def __init__(self, reward, action_space: gym.Space) -> None:
        self.reward = reward
        self.action_space = action_space
        self.observation_space = gym.spaces.Box(-1.0, 1.0, (1,), np.float32)

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        return np.zeros(1, np.float32), {}

    def step(self, action):
        return np.zeros(1, np.float32), float(self.reward(action)), True, False, {}


def _vector(n: int, reward, space) -> gym.vector.SyncVectorEnv:
    return gym.vector.SyncVectorEnv([lambda: OneStep(reward, space) for _ in range(n)])


def test_weights_follow_lees_versions() -> None:
    # Rewards 1, 2, 3 with gamma 0.5: G_t = R_{t+1} + 0.5 G_{t+1} (Sutton & Barto eq. 3.9).
    r = [np.array([1.0, 2.0, 3.0]), np.array([4.0])]
    np.testing.assert_allclose(pg.pg_weights(r, "immediate", 0.5), [1, 2, 3, 4])
    np.testing.assert_allclose(pg.pg_weights(r, "total", 0.5), [2.75, 2.75, 2.75, 4])
    np.testing.assert_allclose(pg.pg_weights(r, "reward_to_go", 0.5), [2.75, 3.5, 3, 4])
    np.testing.assert_allclose(pg.pg_weights(r, "reward_to_go", 1.0), [6, 5, 3, 4])
    # A truncated episode bootstraps from v(S_T): here 8 after the first episode.
    np.testing.assert_allclose(
        pg.pg_weights(r, "reward_to_go", 0.5, bootstrap=[8.0, 0.0]), [3.75, 5.5, 7, 4]
    )
    with pytest.raises(ValueError, match="weight"):
        pg.pg_weights(r, "forward")


def _mean_gradient(policy, batch, weights) -> list[np.ndarray]:
    policy.backward(batch.observations, batch.actions, weights)
    return [-g.copy() for g in policy.gradients()]  # the loss's gradient is -∇J


def test_softmax_reinforce_estimate_is_the_exact_gradient() -> None:
    # One step, rewards r_a: J = sum_a pi_a r_a and dJ/dz_a = pi_a (r_a - J) (Sutton & Barto
    # §13.2, the policy-gradient theorem for a one-step episode).
    r = np.array([1.0, 3.0, -2.0])
    rng = np.random.default_rng(0)
    policy = pg.SoftmaxPolicy(1, 3, hidden=(), rng=rng, dtype=np.float64)
    policy.net.layers[0].b[:] = [0.5, -0.3, 0.1]
    envs = _vector(2000, lambda a: r[a], gym.spaces.Discrete(3))
    batch = pg.collect_episodes(envs, policy, rng, seed=0)
    assert batch.observations.shape == (2000, 1) and (batch.lengths == 1).all()
    _, db = _mean_gradient(policy, batch, pg.pg_weights(batch.rewards, "total", 1.0))
    p = np.exp(policy.net.layers[0].b) / np.exp(policy.net.layers[0].b).sum()
    exact = p * (r - p @ r)
    # Standard error of each coordinate is below 0.04 at n = 2000; 4 of them as the margin.
    np.testing.assert_allclose(db, exact, atol=0.16)


def test_gaussian_reinforce_estimate_is_the_exact_gradient() -> None:
    # r(a) = -(a - 2)^2 with a ~ N(mu, sigma^2): J = -(mu - 2)^2 - sigma^2, so
    # dJ/dmu = -2 (mu - 2) and dJ/d log sigma = -2 sigma^2.
    rng = np.random.default_rng(1)
    policy = pg.GaussianPolicy(
        1, 1, hidden=(), rng=rng, log_std_init=np.log(0.5), dtype=np.float64
    )
    policy.net.layers[0].b[:] = 0.5
    envs = _vector(2000, lambda a: -((float(a[0]) - 2.0) ** 2), gym.spaces.Box(-10, 10, (1,)))
    batch = pg.collect_episodes(envs, policy, rng, seed=0)
    grads = _mean_gradient(policy, batch, pg.pg_weights(batch.rewards, "total", 1.0))
    np.testing.assert_allclose(grads[1], [3.0], atol=0.25)  # d/d bias of the mean
    np.testing.assert_allclose(grads[2], [-0.5], atol=0.25)  # d/d log_std
    dist = policy.distribution(batch.observations)
    assert np.allclose(dist.std, 0.5)


def test_baseline_keeps_the_mean_and_cuts_the_variance() -> None:
    # Lee's example: every reward is at least 10, so without a baseline every sampled action
    # is pushed up; subtracting the mean return leaves the expected gradient as it was.
    r = np.array([10.0, 11.0, 14.0])
    rng = np.random.default_rng(2)
    policy = pg.SoftmaxPolicy(1, 3, hidden=(), rng=rng, dtype=np.float64)
    envs = _vector(50, lambda a: r[a], gym.spaces.Discrete(3))
    plain, based = [], []
    base = pg.MovingAverageBaseline(beta=0.5)
    for _ in range(300):
        batch = pg.collect_episodes(envs, policy, rng)
        psi = pg.pg_weights(batch.rewards, "total", 1.0)
        plain.append(_mean_gradient(policy, batch, psi)[1])
        based.append(_mean_gradient(policy, batch, psi - base(batch.observations))[1])
        base.update(batch.observations, psi)
    plain, based = np.array(plain), np.array(based)
    p = np.full(3, 1 / 3)
    exact = p * (r - p @ r)
    np.testing.assert_allclose(plain.mean(0), exact, atol=0.25)
    np.testing.assert_allclose(based[5:].mean(0), exact, atol=0.05)
    assert based.var(0).sum() < 0.05 * plain.var(0).sum()


def test_value_baseline_fits_returns() -> None:
    rng = np.random.default_rng(3)
    base = pg.ValueBaseline(2, hidden=(16,), lr=1e-2, rng=rng)
    x = rng.uniform(-1, 1, (256, 2)).astype(np.float32)
    g = 3.0 * x[:, 0] - x[:, 1] + 5.0
    losses = [base.update(x, g) for _ in range(500)]
    assert losses[-1] < 0.01 * losses[0]
    assert np.sqrt(np.mean((base(x) - g) ** 2)) < 0.1 * g.std()


def test_training_is_reproducible_and_agent_has_the_trainer_shape() -> None:
    a = pg.train("CartPole-v1", total_steps=3000, seed=5, progress=False, eval_every=1000)
    b = pg.train("CartPole-v1", total_steps=3000, seed=5, progress=False, eval_every=1000)
    assert a.history.episode_returns == b.history.episode_returns
    assert a.history.eval_returns == b.history.eval_returns
    assert a.history.steps >= 3000 and a.history.wall_time > 0
    assert len(a.history.episode_lengths) == len(a.history.episode_returns)
    obs = np.zeros((3, 4), np.float32)
    assert isinstance(a.act(obs[0]), int) and a.act_batch(obs).shape == (3,)


def test_reinforce_with_value_baseline_solves_cartpole() -> None:
    # gymnasium's CartPole-v1 reward_threshold (475, mean over 100 episodes) with the shared
    # evaluation helper on start states training never evaluated on; the defaults solve it
    # in about 200-300 episodes (benchmarks/reinforce.py).
    agent = pg.train("CartPole-v1", seed=0, progress=False)
    assert agent.history.solved_step is not None
    assert len(agent.history.episode_returns) < 650
    assert evaluate(agent, "CartPole-v1", n_episodes=100, seed=1000).mean() >= 475


def test_bad_arguments() -> None:
    with pytest.raises(ValueError, match="baseline"):
        pg.train("CartPole-v1", total_steps=10, baseline="median", progress=False)


@pytest.mark.parametrize("kind", ["softmax", "gaussian", "gaussian-state-dependent"])
def test_policy_backward_is_the_gradient_of_the_surrogate_loss(kind: str) -> None:
    # L = -(1/N) sum_i (psi_i log pi(a_i|s_i) + c H_i), checked by finite differences (float64).
    rng = np.random.default_rng(7)
    if kind == "softmax":
        policy = pg.SoftmaxPolicy(3, 4, hidden=(5,), rng=rng, dtype=np.float64)
        actions = rng.integers(4, size=6)
    else:
        policy = pg.GaussianPolicy(
            3,
            2,
            hidden=(5,),
            rng=rng,
            state_dependent_std=kind.endswith("dependent"),
            log_std_init=-0.3,
            dtype=np.float64,
        )
        for p in policy.net.parameters():  # larger outputs than the 0.01-gain start
            p += 0.3 * rng.standard_normal(p.shape)
        actions = rng.standard_normal((6, 2))
    obs = rng.standard_normal((6, 3))
    psi = rng.standard_normal(6)

    def loss() -> float:
        d = policy.distribution(obs)
        return float(-np.mean(psi * d.log_prob(actions) + 0.1 * d.entropy()))

    policy.backward(obs, actions, psi, entropy_coef=0.1)
    analytic = [g.copy() for g in policy.gradients()]
    for p, g in zip(policy.parameters(), analytic, strict=True):
        np.testing.assert_allclose(g, nn.numerical_gradient(loss, p), rtol=1e-5, atol=1e-8)


def test_training_runs_numpy_on_one_blas_thread(blas_threads, monkeypatch) -> None:
    seen = []
    weights = pg.pg_weights

    def recorded(*args):
        seen.append(blas_threads())
        return weights(*args)

    monkeypatch.setattr(pg, "pg_weights", recorded)
    pg.train("CartPole-v1", total_steps=200, episodes_per_update=2, progress=False,
             eval_every=10_000)  # fmt: skip
    assert seen and set(seen) == {1}, seen
    assert blas_threads() == 2, "the count is put back when training ends"
