"""A2C and PPO: loss gradients, the network's backward pass, rollouts, and CartPole-v1 solved."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

from rlcourse.actor_critic import ActorCritic, clipped_surrogate, train, value_loss
from rlcourse.advantages import gae
from rlcourse.evaluation import evaluate
from rlcourse.fast_stepping import CartPoleVectorStepper, fast_vector_env
from rlcourse.nn import Dense, RMSprop, Sequential, Tanh, numerical_gradient
from rlcourse.vector_rollouts import VectorRollouts


def test_clipped_surrogate_gradient_matches_finite_differences() -> None:
    rng = np.random.default_rng(0)
    logp = rng.normal(scale=0.3, size=40)
    old = rng.normal(scale=0.3, size=40)
    adv = rng.normal(size=40)
    _, grad = clipped_surrogate(logp, old, adv, 0.2)
    num = numerical_gradient(lambda: clipped_surrogate(logp, old, adv, 0.2)[0], logp)
    np.testing.assert_allclose(grad, num, atol=1e-7)


def test_clipped_surrogate_is_flat_beyond_the_trust_region() -> None:
    # Schulman et al. (2017), Figure 1: with A > 0 the objective stops rising at r = 1 + eps;
    # with A < 0 it stops falling at r = 1 - eps; on the other side the gradient stays.
    eps = 0.2
    ratios = np.array([0.5, 0.9, 1.1, 1.5])
    logp = np.log(ratios)
    for a, zero in ((1.0, [False, False, False, True]), (-1.0, [True, False, False, False])):
        loss, grad = clipped_surrogate(logp, np.zeros(4), np.full(4, a), eps)
        assert np.array_equal(grad == 0, zero)
        np.testing.assert_allclose(grad[~np.array(zero)], -a * ratios[~np.array(zero)] / 4)
    # The value: -mean(min(r A, clip(r) A)) for A = 1 is -mean(0.5, 0.9, 1.1, 1.2).
    loss, _ = clipped_surrogate(logp, np.zeros(4), np.ones(4), eps)
    assert loss == pytest.approx(-np.mean([0.5, 0.9, 1.1, 1.2]))


@pytest.mark.parametrize("kind", ["mse", "huber"])
@pytest.mark.parametrize("clip", [None, 0.3])
def test_value_loss_gradients(kind: str, clip: float | None) -> None:
    rng = np.random.default_rng(1)
    v = rng.normal(scale=2.0, size=30)
    ret = rng.normal(scale=2.0, size=30)
    old = v + rng.normal(scale=0.5, size=30)
    _, grad = value_loss(v, ret, kind=kind, old_values=old, clip=clip)
    num = numerical_gradient(
        lambda: value_loss(v, ret, kind=kind, old_values=old, clip=clip)[0], v
    )
    np.testing.assert_allclose(grad, num, atol=1e-6)


def test_huber_critic_loss_bounds_the_gradient() -> None:
    # The CartPole lecture's critic loss: beyond |error| = 1 each sample's gradient is +-1/N.
    _, grad = value_loss(np.array([0.0, 0.0]), np.array([10.0, 0.5]), kind="huber")
    np.testing.assert_allclose(grad, [-0.5, -0.25])


@pytest.mark.parametrize("shared", [False, True])
@pytest.mark.parametrize("continuous", [False, True])
def test_actor_critic_backward_matches_finite_differences(shared: bool, continuous: bool) -> None:
    rng = np.random.default_rng(2)
    net = ActorCritic(3, 2, continuous=continuous, hidden=(5, 4), shared=shared, rng=rng,
                      dtype=np.float64)  # fmt: skip
    net.flat_params += rng.normal(scale=0.3, size=net.flat_params.size)  # off the initial point
    obs = rng.normal(size=(6, 3))
    c_out, c_v = rng.normal(size=(6, 2)), rng.normal(size=6)

    def loss() -> float:
        out, v = net.forward(obs)
        extra = float(np.sum(net.log_std**2)) if continuous else 0.0
        return float(np.sum(c_out * out) + np.sum(c_v * v)) + extra

    net.forward(obs)
    net.backward(c_out, c_v)
    if continuous:
        net.d_log_std[...] = 2 * net.log_std
    np.testing.assert_allclose(
        net.flat_grads, numerical_gradient(loss, net.flat_params), rtol=1e-5, atol=1e-8
    )


@pytest.mark.parametrize("shared", [False, True])
def test_actor_critic_computes_what_nn_layers_compute(shared: bool) -> None:
    # The stacked towers are rlcourse.nn's Dense and Tanh layers, operation for operation:
    # the same numbers forward and backward, and the flat vector in the order policy network,
    # value network (shared: trunk, policy head, value head).
    net = ActorCritic(4, 2, continuous=False, shared=shared, rng=np.random.default_rng(5))
    rng = np.random.default_rng(5)  # the same draws in the same order as the constructor's
    towers = [
        [Dense(a, b, rng=rng, gain=np.sqrt(2.0)) for a, b in [(4, 64), (64, 64)]]
        for _ in range(1 if shared else 2)
    ]
    pi_head, v_head = Dense(64, 2, rng=rng, gain=0.01), Dense(64, 1, rng=rng, gain=1.0)
    trunks = [Sequential([layer for d in t for layer in (d, Tanh())]) for t in towers]
    pi, v = Sequential([*trunks[0].layers, pi_head]), Sequential([*trunks[-1].layers, v_head])
    flat = pi.parameters() + (v_head.params if shared else v.parameters())
    np.testing.assert_array_equal(net.flat_params, np.concatenate([p.ravel() for p in flat]))

    obs = rng.normal(size=(7, 4)).astype(np.float32)
    out, values = net.forward(obs)
    np.testing.assert_array_equal(out, pi.forward(obs))
    np.testing.assert_array_equal(values, v.forward(obs)[:, 0])
    np.testing.assert_array_equal(net.policy(obs), out)

    d_out = rng.normal(size=(7, 2)).astype(np.float32)
    d_v = rng.normal(size=7).astype(np.float32)
    net.forward(obs)
    net.backward(d_out, d_v)
    if shared:
        trunks[0].forward(obs)
        g = pi_head.backward(d_out) + v_head.backward(d_v[:, None])
        trunks[0].backward(g)
        grads = trunks[0].gradients() + pi_head.grads + v_head.grads
    else:
        pi.forward(obs), v.forward(obs)
        pi.backward(d_out), v.backward(d_v[:, None])
        grads = pi.gradients() + v.gradients()
    want = np.concatenate([g.ravel() for g in grads])
    # Weight gradients are the same numbers; bias gradients are the same column sums in
    # another order (a product with ones), equal within float32 rounding.
    bias = np.concatenate([np.full(g.size, g.ndim == 1) for g in grads])
    np.testing.assert_array_equal(net.flat_grads[~bias], want[~bias])
    np.testing.assert_allclose(net.flat_grads[bias], want[bias], rtol=1e-5, atol=1e-6)
    assert not np.array_equal(net.flat_grads[bias], np.zeros(bias.sum()))


def test_rmsprop_follows_the_pytorch_definition() -> None:
    # torch.optim.RMSprop: v = alpha v + (1 - alpha) g^2; p -= lr g / (sqrt(v) + eps).
    p = np.array([1.0, -2.0])
    opt = RMSprop([p], lr=0.1, alpha=0.99, eps=1e-5)
    g = np.array([0.5, -3.0])
    opt.step([g])
    v = 0.01 * g * g
    np.testing.assert_allclose(p, [1.0, -2.0] - 0.1 * g / (np.sqrt(v) + 1e-5))
    opt.step([g])
    v = 0.99 * v + 0.01 * g * g
    np.testing.assert_allclose(p, [1.0, -2.0] - 0.1 * g / (np.sqrt(0.01 * g * g) + 1e-5)
                               - 0.1 * g / (np.sqrt(v) + 1e-5))  # fmt: skip


def test_rollouts_mask_the_reset_step_and_keep_the_final_state() -> None:
    # A 10-step time limit: every episode is truncated (or terminated) by step 10, the step
    # after an episode's end is the auto-reset (invalid), and episode lengths count only
    # valid steps.
    envs = gym.make_vec("CartPole-v1", num_envs=3, vectorization_mode="vector_entry_point",
                        max_episode_steps=10)  # fmt: skip
    net = ActorCritic(4, 2, continuous=False, rng=np.random.default_rng(0))
    roll = VectorRollouts(envs, seed=0)
    batch = roll.collect(net, 40, np.random.default_rng(0))
    done = batch["terminated"] | batch["truncated"]
    assert batch["truncated"].any()
    np.testing.assert_array_equal(batch["valid"][1:], ~done[:-1])
    assert all(n <= 10 for n in roll.lengths) and 10 in roll.lengths
    assert (
        batch["valid"][0].all() and batch["valid"].sum() == batch["valid"].size - done[:-1].sum()
    )
    # The observation after a time-out is that episode's final state (the value GAE bootstraps
    # from); the fresh start comes one step later (every coordinate of a fresh CartPole state
    # is within 0.05 of 0).
    t, i = np.argwhere(batch["truncated"][:-2])[0]
    np.testing.assert_allclose(batch["next_values"][t, i], batch["values"][t + 1, i])
    assert not batch["valid"][t + 1, i] and batch["valid"][t + 2, i]
    assert np.all(np.abs(batch["obs"][t + 2, i]) < 0.05)
    assert not np.allclose(batch["obs"][t + 1, i], batch["obs"][t + 2, i])


@pytest.mark.parametrize("n_envs", [5, 40])  # Python floats, numpy arrays
@pytest.mark.parametrize("limit", [500, 10])
def test_fast_vector_cartpole_steps_as_gymnasium(limit: int, n_envs: int) -> None:
    # Same observations, rewards, flags (dtypes and memory layout included) and next-step
    # auto-resets from the same generator, through terminations and (limit 10) truncations.
    def make() -> gym.vector.VectorEnv:
        return gym.make_vec("CartPole-v1", num_envs=n_envs, max_episode_steps=limit,
                            vectorization_mode="vector_entry_point")  # fmt: skip

    ours, theirs = fast_vector_env(make()), make()
    assert isinstance(ours, CartPoleVectorStepper)
    np.testing.assert_array_equal(ours.reset(seed=7)[0], theirs.reset(seed=7)[0])
    rng = np.random.default_rng(0)
    ends = truncations = 0
    for _ in range(2_000):
        actions = rng.integers(0, 2, size=n_envs)
        got, want = ours.step(actions)[:4], theirs.step(actions)[:4]
        for a, b in zip(got, want, strict=True):
            assert a.dtype == b.dtype and a.flags.f_contiguous == b.flags.f_contiguous
            np.testing.assert_array_equal(a, b)
        ends += int((got[2] | got[3]).sum())
        truncations += int(got[3].sum())
    assert ends > 50 and (truncations > 0) == (limit == 10)
    state = ours.unwrapped.np_random.bit_generator.state
    assert state == theirs.unwrapped.np_random.bit_generator.state


def test_fast_vector_env_leaves_other_environments_alone() -> None:
    sutton_barto = gym.make_vec("CartPole-v1", num_envs=2, vectorization_mode="vector_entry_point",
                                sutton_barto_reward=True)  # fmt: skip
    assert fast_vector_env(sutton_barto) is sutton_barto
    sync = gym.make_vec("CartPole-v1", num_envs=2, vectorization_mode="sync")
    assert fast_vector_env(sync) is sync


def test_same_seed_same_run() -> None:
    a = train("CartPole-v1", total_steps=2_000, seed=3, progress=False)
    # Periodic greedy evaluations have their own environments and draw no training randomness,
    # so they leave the run unchanged (the chapter compares its evaluated PPO agent with
    # variants trained without evaluations).
    b = train("CartPole-v1", total_steps=2_000, seed=3, progress=False, eval_every=1_000)
    np.testing.assert_array_equal(a.net.flat_params, b.net.flat_params)
    np.testing.assert_array_equal(a.history["episode_returns"], b.history["episode_returns"])
    assert [step for step, _ in b.history["evaluations"]] == [1_024, 2_048]
    with pytest.raises(TypeError, match="unknown"):
        train("CartPole-v1", total_steps=100, seed=0, progress=False, learning_rate=1e-3)


@pytest.mark.slow  # 100 000 steps of training (11-13 s)
def test_ppo_defaults_solve_cartpole() -> None:
    # CartPole-v1 is solved at a mean return >= 475 over 100 episodes (its reward_threshold in
    # gymnasium's registration); the RL Zoo's PPO settings solve it within their budget of 1e5
    # steps (Raffin 2020). At that budget the greedy policy scored 500 in 10 of 10 seeds (0-9);
    # at 40 000 steps in 6 of 10, and seed 2 solved it on one CPU and scored 206 on another
    # (their BLAS and SIMD kernels round differently): a shorter run tests the machine.
    agent = train("CartPole-v1", total_steps=100_000, seed=2, progress=False)
    returns = evaluate(agent, "CartPole-v1", n_episodes=100, seed=1_000)
    assert returns.mean() >= gym.spec("CartPole-v1").reward_threshold, returns.mean()
    h = agent.history
    assert h["steps"] >= 100_000 and len(h["episode_returns"]) == len(h["episode_end_steps"])
    assert np.all(h["episode_lengths"] <= 500)


def test_continuous_ppo_acts_in_bounds_and_learns_its_std() -> None:
    agent = train("Pendulum-v1", total_steps=4_096, seed=0, progress=False, n_envs=4,
                  n_steps=256, batch_size=64, n_epochs=2)  # fmt: skip
    assert agent.net.continuous and not np.allclose(agent.net.log_std, 0.0)
    a = agent.act(np.array([1.0, 0.0, 0.0], dtype=np.float32))
    assert a.shape == (1,) and -2.0 <= a[0] <= 2.0


def test_training_runs_numpy_on_one_blas_thread(blas_threads) -> None:
    # A kernel in JupyterLab has as many BLAS threads as cores; on a busy machine they only
    # wait on each other in these small products, so the trainer keeps to one.
    seen = []

    def advantages(*args):
        seen.append(blas_threads())
        return gae(*args)

    train(total_steps=64, n_envs=2, n_steps=16, batch_size=16, n_epochs=1, progress=False,
          advantage_fn=advantages)  # fmt: skip
    assert seen and set(seen) == {1}, seen
    assert blas_threads() == 2, "the count is put back when training ends"
