r"""Policy gradient: softmax and Gaussian policies on :mod:`rlcourse.nn` networks, baselines,
and REINFORCE with a baseline.

REINFORCE (Williams 1992) climbs the gradient of :math:`J(\theta) = \mathbb E_{\pi_\theta}[G_0]`
using the log-derivative trick :math:`\nabla \pi = \pi \nabla \log \pi`; the environment's
dynamics drop out, leaving a sample estimate over the steps of whole episodes,

.. math::
    \nabla_\theta J \approx \frac1N \sum_{t} \Psi_t \, \nabla_\theta \log \pi_\theta(A_t \mid S_t),
    \qquad \Psi_t = G_t - b(S_t), \quad G_t = \sum_{k \ge t} \gamma^{k-t} R_{k+1}

(Sutton & Barto 2018, *Reinforcement Learning: An Introduction*, 2nd ed., §13.3 eq. 13.8 and
§13.4 eq. 13.11). The weight :math:`\Psi_t` comes in the versions of Hung-yi Lee's lecture
(:data:`WEIGHTS`): the immediate reward, the whole episode's return, the (discounted) reward to
go, each optionally minus a baseline :math:`b(s)` that does not depend on the action (a
running mean of returns, or a learned :math:`\hat v(s)`), which keeps the estimate unbiased
and shrinks its variance. Episodes are collected on gymnasium's vector environments, several
at once with one forward pass per step.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Any

import gymnasium as gym
import numpy as np

from rlcourse import nn
from rlcourse.distributions import Categorical, DiagGaussian
from rlcourse.evaluation import evaluate
from rlcourse.fast_stepping import fast_vector_env, one_blas_thread
from rlcourse.progress import progress_bar
from rlcourse.rollout import returns_to_go
from rlcourse.vector_rollouts import make_vec_env

__all__ = [
    "WEIGHTS",
    "Batch",
    "GaussianPolicy",
    "History",
    "MovingAverageBaseline",
    "PolicyAgent",
    "SoftmaxPolicy",
    "ValueBaseline",
    "collect_episodes",
    "make_policy",
    "make_vector_env",
    "pg_weights",
    "train",
]

#: Lee's versions of the weight :math:`\Psi_t` of :math:`\nabla \log \pi(A_t \mid S_t)`.
WEIGHTS = ("immediate", "total", "reward_to_go")


class SoftmaxPolicy:
    r"""A discrete policy :math:`\pi(a \mid s) = \operatorname{softmax}(f_\theta(s))_a`.

    Parameters
    ----------
    obs_dim, n_actions : int
    hidden : tuple of int
        Hidden widths of the MLP :math:`f_\theta`.
    rng : numpy.random.Generator
    activation : {"tanh", "relu"}
    """

    def __init__(
        self,
        obs_dim: int,
        n_actions: int,
        *,
        hidden: tuple[int, ...] = (64,),
        rng: np.random.Generator,
        activation: str = "tanh",
        dtype: type = np.float32,
    ) -> None:
        # Logits start near zero (gain 0.01): a near-uniform first policy explores.
        self.net = nn.mlp(
            (obs_dim, *hidden, n_actions),
            rng=rng,
            activation=activation,
            out_gain=0.01,
            dtype=dtype,
        )
        self.dtype = dtype

    def distribution(self, obs: np.ndarray) -> Categorical:
        # Column-major logits: the softmax's max and sum over the few actions of each row are
        # then a few long vector operations, not one short loop per row (the same numbers).
        return Categorical(np.asfortranarray(self.net(np.asarray(obs, dtype=self.dtype))))

    def mode(self, obs: np.ndarray) -> np.ndarray:
        """The most probable actions: the argmax of the logits (no softmax needed)."""
        return self.net.predict(np.asarray(obs, dtype=self.dtype)).argmax(axis=-1)

    def parameters(self) -> list[np.ndarray]:
        return self.net.parameters()

    def gradients(self) -> list[np.ndarray]:
        return self.net.gradients()

    def backward(
        self, obs: np.ndarray, actions: np.ndarray, weights: np.ndarray, entropy_coef: float = 0.0
    ) -> float:
        r"""Gradients of the surrogate loss (its negative gradient is the policy-gradient
        estimate plus an entropy bonus); returns the mean entropy:

        .. math::
            L = -\frac1N \sum_i \big(\Psi_i \log \pi(a_i \mid s_i) + c\, H_i\big).
        """
        dist = self.distribution(obs)
        n = len(weights)
        grad = dist.grad_log_prob(actions) * (-np.asarray(weights, self.dtype)[:, None] / n)
        if entropy_coef:
            grad -= (entropy_coef / n) * dist.grad_entropy()
        # row-major again: the layers' bias gradients sum its rows in that order
        self.net.backward(np.ascontiguousarray(grad, dtype=self.dtype))
        return float(dist.entropy().mean())


class GaussianPolicy:
    r"""A continuous policy :math:`a \sim \mathcal N(\mu_\theta(s), \sigma^2)`.

    The standard deviation :math:`\sigma = e^{\ell}` is either one learned vector shared by
    all states (the default) or a second output of the network (``state_dependent_std``).
    Actions are clipped to ``[low, high]`` when the environment is stepped; the log-probability
    is that of the unclipped sample (Sutton & Barto 2018, §13.7).
    """

    def __init__(
        self,
        obs_dim: int,
        action_dim: int,
        *,
        hidden: tuple[int, ...] = (64,),
        rng: np.random.Generator,
        activation: str = "tanh",
        log_std_init: float = 0.0,
        state_dependent_std: bool = False,
        low: np.ndarray | float = -np.inf,
        high: np.ndarray | float = np.inf,
        dtype: type = np.float32,
    ) -> None:
        self.state_dependent = state_dependent_std
        n_out = 2 * action_dim if state_dependent_std else action_dim
        self.net = nn.mlp(
            (obs_dim, *hidden, n_out), rng=rng, activation=activation, out_gain=0.01, dtype=dtype
        )
        if state_dependent_std:
            self.net.layers[-1].b[action_dim:] = log_std_init
        self.log_std = np.full(action_dim, log_std_init, dtype=dtype)
        self.d_log_std = np.zeros_like(self.log_std)
        self.action_dim, self.dtype = action_dim, dtype
        self.low, self.high = low, high

    def distribution(self, obs: np.ndarray) -> DiagGaussian:
        out = self.net(np.asarray(obs, dtype=self.dtype))
        if self.state_dependent:
            return DiagGaussian(out[:, : self.action_dim], out[:, self.action_dim :])
        return DiagGaussian(out, self.log_std)

    def mode(self, obs: np.ndarray) -> np.ndarray:
        return np.clip(self.distribution(obs).mode(), self.low, self.high)

    def parameters(self) -> list[np.ndarray]:
        return self.net.parameters() + ([] if self.state_dependent else [self.log_std])

    def gradients(self) -> list[np.ndarray]:
        return self.net.gradients() + ([] if self.state_dependent else [self.d_log_std])

    def backward(
        self, obs: np.ndarray, actions: np.ndarray, weights: np.ndarray, entropy_coef: float = 0.0
    ) -> float:
        """As :meth:`SoftmaxPolicy.backward`; a shared ``log_std`` sums its rows' gradients."""
        dist = self.distribution(obs)
        scale = -np.asarray(weights, self.dtype)[:, None] / len(weights)
        d_mean, d_ls = dist.grad_log_prob(actions)
        d_mean, d_ls = d_mean * scale, d_ls * scale
        if entropy_coef:
            d_ls -= entropy_coef / len(weights)
        if self.state_dependent:
            self.net.backward(np.concatenate([d_mean, d_ls], axis=1))
        else:
            self.net.backward(d_mean)
            self.d_log_std[...] = d_ls.sum(axis=0)
        return float(dist.entropy().mean())


def make_policy(
    observation_space: gym.Space, action_space: gym.Space, *, rng: np.random.Generator, **kwargs
) -> SoftmaxPolicy | GaussianPolicy:
    """A softmax policy for a ``Discrete`` action space, a Gaussian one for a ``Box``."""
    obs_dim = int(np.prod(observation_space.shape))
    if isinstance(action_space, gym.spaces.Discrete):
        kwargs.pop("log_std_init", None)
        kwargs.pop("state_dependent_std", None)
        return SoftmaxPolicy(obs_dim, int(action_space.n), rng=rng, **kwargs)
    return GaussianPolicy(
        obs_dim,
        int(np.prod(action_space.shape)),
        rng=rng,
        low=action_space.low,
        high=action_space.high,
        **kwargs,
    )


class MovingAverageBaseline:
    r"""The constant baseline :math:`b \leftarrow b + \beta(\bar G - b)`, a running mean of the
    returns (Williams 1992, section 7: a reinforcement comparison; Sutton & Barto 2018, §2.8)."""

    def __init__(self, beta: float = 0.1) -> None:
        self.beta, self.b, self._started = beta, 0.0, False

    def __call__(self, obs: np.ndarray) -> np.ndarray:
        return np.full(len(obs), self.b, dtype=np.float32)

    def update(self, obs: np.ndarray, returns: np.ndarray) -> float:
        mean = float(np.mean(returns))
        # The first batch sets b outright, so it does not start from an arbitrary 0.
        self.b = mean if not self._started else self.b + self.beta * (mean - self.b)
        self._started = True
        return self.b


class ValueBaseline:
    r"""A learned state-value baseline :math:`\hat v_w(s)`, fitted to the returns by
    :math:`\min_w \frac1N \sum_t (\hat v_w(S_t) - G_t)^2` with Adam (Sutton & Barto 2018,
    §13.4, "REINFORCE with Baseline")."""

    def __init__(
        self,
        obs_dim: int,
        *,
        hidden: tuple[int, ...] = (64,),
        lr: float = 1e-2,
        epochs: int = 1,
        rng: np.random.Generator,
        activation: str = "tanh",
    ) -> None:
        self.net = nn.mlp((obs_dim, *hidden, 1), rng=rng, activation=activation)
        self.opt = nn.Adam(self.net.parameters(), lr=lr)
        self.epochs = epochs

    def __call__(self, obs: np.ndarray) -> np.ndarray:
        return self.net(np.asarray(obs, dtype=np.float32))[:, 0]

    def update(self, obs: np.ndarray, returns: np.ndarray) -> float:
        obs = np.asarray(obs, dtype=np.float32)
        target = np.asarray(returns, dtype=np.float32)[:, None]
        for _ in range(self.epochs):
            loss, grad = nn.mse_loss(self.net(obs), target)
            self.net.backward(grad)
            self.opt.step(self.net.gradients())
        return loss


@dataclass
class Batch:
    """Whole episodes collected by :func:`collect_episodes`, the steps concatenated.

    ``observations``, ``actions``: one row per step; ``rewards`` a list of one array per
    episode; ``terminated`` per episode; ``final_observations``: :math:`S_T` of each episode
    (to bootstrap from after a truncation).
    """

    observations: np.ndarray
    actions: np.ndarray
    rewards: list[np.ndarray]
    terminated: np.ndarray
    final_observations: np.ndarray

    @property
    def lengths(self) -> np.ndarray:
        return np.array([len(r) for r in self.rewards])


def make_vector_env(
    env: str | gym.Env | gym.vector.VectorEnv, num_envs: int
) -> gym.vector.VectorEnv:
    """``num_envs`` copies of an id (:func:`rlcourse.vector_rollouts.make_vec_env`: numpy
    CartPole, stepped by :func:`rlcourse.fast_stepping.fast_vector_env`, else a
    ``SyncVectorEnv``); an ``Env`` instance becomes a vector of one (itself, wrappers
    included); a ``VectorEnv`` is used as it is."""
    if isinstance(env, gym.vector.VectorEnv):
        return env
    if isinstance(env, gym.Env):
        return gym.vector.SyncVectorEnv([lambda: env])
    return fast_vector_env(make_vec_env(env, num_envs, seed=0))


def collect_episodes(
    envs: gym.vector.VectorEnv,
    policy: SoftmaxPolicy | GaussianPolicy,
    rng: np.random.Generator,
    *,
    seed: int | None = None,
) -> Batch:
    """One complete episode from every sub-environment of ``envs``, sampled from ``policy``.

    All sub-environments are reset together and stepped until each has finished once; what
    they do after that (gymnasium's next-step autoreset) is discarded.
    """
    obs, _ = envs.reset(seed=seed)
    n = envs.num_envs
    alive = np.ones(n, dtype=bool)
    all_obs, all_act, all_rew, all_alive = [], [], [], []
    terminated = np.zeros(n, dtype=bool)
    final_obs = np.zeros_like(obs)
    while alive.any():
        actions = policy.distribution(obs).sample(rng)
        step_actions = actions
        if isinstance(policy, GaussianPolicy):
            step_actions = np.clip(actions, policy.low, policy.high)
        all_obs.append(obs)
        all_act.append(actions)
        all_alive.append(alive)  # replaced, not changed in place, when an episode ends
        obs, reward, term, trunc, _ = envs.step(step_actions)
        all_rew.append(reward)  # only the steps each episode lived are kept below
        ended = alive & (term | trunc)
        if ended.any():  # on a few steps of hundreds
            terminated[ended] = term[ended]
            final_obs[ended] = obs[ended]
            alive = alive & ~ended
    # Time-major (T, n) → episode-major rows, keeping only the steps each episode lived.
    mask = np.stack(all_alive, axis=1)
    observations = np.stack(all_obs, axis=1)[mask]
    actions = np.stack(all_act, axis=1)[mask]
    rewards = np.stack(all_rew, axis=1)
    lengths = mask.sum(axis=1)
    return Batch(
        observations=observations,
        actions=actions,
        rewards=[rewards[i, : lengths[i]].astype(np.float64) for i in range(n)],
        terminated=terminated,
        final_observations=final_obs,
    )


def pg_weights(
    rewards: list[np.ndarray],
    weight: str = "reward_to_go",
    gamma: float = 0.99,
    bootstrap: np.ndarray | None = None,
) -> np.ndarray:
    r"""The weight :math:`\Psi_t` of every step, concatenated over episodes (before any
    baseline).

    ``"immediate"``: :math:`R_{t+1}` (Lee's version 0); ``"total"``: the episode's whole
    return :math:`\sum_k \gamma^k R_{k+1}` at every step (version 1, Williams 1992's
    episodic REINFORCE); ``"reward_to_go"``: :math:`G_t` of eq. 3.9 (versions 2–3; with
    ``gamma=1`` the undiscounted reward to go). ``bootstrap`` gives :math:`\hat v(S_T)` per
    episode (0 after termination).
    """
    if weight not in WEIGHTS:
        raise ValueError(f"weight must be one of {WEIGHTS}, got {weight!r}")
    boot = np.zeros(len(rewards)) if bootstrap is None else np.asarray(bootstrap, dtype=float)
    out = []
    for r, b in zip(rewards, boot, strict=True):
        if weight == "immediate":
            out.append(np.asarray(r, dtype=float))
            continue
        g = returns_to_go(r, gamma, bootstrap=float(b))
        out.append(np.full(len(r), g[0]) if weight == "total" else g)
    return np.concatenate(out) if out else np.zeros(0)


class PolicyAgent:
    """A trained policy: ``act`` gives the greedy (discrete) or mean (continuous) action."""

    def __init__(self, policy: SoftmaxPolicy | GaussianPolicy, baseline: Any, history: History):
        self.policy, self.baseline, self.history = policy, baseline, history

    def act_batch(self, observations: np.ndarray) -> np.ndarray:
        return self.policy.mode(np.asarray(observations).reshape(len(observations), -1))

    def act(self, observation: Any) -> Any:
        action = self.act_batch(np.asarray(observation)[None])[0]
        return int(action) if isinstance(self.policy, SoftmaxPolicy) else action


@dataclass
class History:
    """What happened during training (one entry per episode, per evaluation)."""

    episode_returns: list[float] = field(default_factory=list)
    episode_lengths: list[int] = field(default_factory=list)
    eval_steps: list[int] = field(default_factory=list)
    eval_returns: list[float] = field(default_factory=list)
    entropy: list[float] = field(default_factory=list)
    steps: int = 0
    wall_time: float = 0.0
    solved_step: int | None = None
    solved_episode: int | None = None


def _fast_greedy_returns(envs: gym.vector.VectorEnv, agent: PolicyAgent, seed: int) -> np.ndarray:
    # One greedy episode per sub-environment on the vector env, all in one forward pass a step.
    obs, _ = envs.reset(seed=seed)
    alive = np.ones(envs.num_envs, dtype=bool)
    total = np.zeros(envs.num_envs)
    while alive.any():
        obs, reward, term, trunc, _ = envs.step(agent.act_batch(obs))
        total += np.where(alive, reward, 0.0)
        alive &= ~(term | trunc)
    return total


def train(
    env: str | gym.Env | gym.vector.VectorEnv = "CartPole-v1",
    *,
    total_steps: int = 200_000,
    seed: int = 0,
    progress: bool = True,
    weight: str = "reward_to_go",
    baseline: str | None = "value",
    gamma: float = 0.99,
    lr: float = 1e-2,
    value_lr: float = 1e-2,
    hidden: tuple[int, ...] = (64,),
    activation: str = "tanh",
    episodes_per_update: int = 8,
    normalize: bool = True,
    entropy_coef: float = 0.0,
    max_grad_norm: float | None = None,
    eval_every: int = 10_000,
    eval_episodes: int = 100,
    target_return: float | None = None,
    stop_when_solved: bool = True,
    **policy_kwargs: Any,
) -> PolicyAgent:
    r"""REINFORCE with a baseline (Sutton & Barto 2018, §13.4; Williams 1992).

    Every update collects ``episodes_per_update`` episodes with the current policy, forms the
    weights :math:`\Psi_t` (:func:`pg_weights`, minus the baseline), optionally normalises
    them to mean 0 and standard deviation 1 over the batch, takes one Adam step on the policy,
    and refits the baseline to the returns.

    Parameters
    ----------
    env : str, gymnasium.Env or gymnasium.vector.VectorEnv
        An id, one environment, or a vector environment (then ``episodes_per_update`` is its
        number of sub-environments, and evaluations run one greedy episode on each).
    total_steps : int
        Budget of environment steps (whole updates; the last may overshoot).
    seed : int
        Seeds the networks, the action sampling and the environments.
    progress : bool
        Show a progress bar (:func:`rlcourse.progress.progress_bar`).
    weight : {"immediate", "total", "reward_to_go"}
        Lee's version of the weight (:data:`WEIGHTS`).
    baseline : {"value", "moving_average", None}
    gamma : float
        Discount of the returns.
    lr, value_lr : float
        Adam step sizes of the policy and of the value baseline.
    episodes_per_update : int
        Episodes per gradient step, collected side by side on a vector environment.
    normalize : bool
        Standardise the weights within each batch (a per-batch baseline and step-size
        control; not in Williams 1992, but common practice).
    eval_every, eval_episodes : int
        Greedy evaluation every ``eval_every`` steps over ``eval_episodes`` episodes.
    target_return : float, optional
        Solved when an evaluation reaches it; defaults to the env's ``reward_threshold``.
    stop_when_solved : bool
        Stop training at the first evaluation that reaches ``target_return``.
    **policy_kwargs
        ``log_std_init`` or ``state_dependent_std`` for a Gaussian policy.

    Returns
    -------
    PolicyAgent
        With ``act``, ``act_batch``, ``policy``, ``baseline`` and ``history``.
    """
    start = time.perf_counter()
    rng = np.random.default_rng(seed)
    envs = make_vector_env(env, episodes_per_update)
    spec = gym.spec(env) if isinstance(env, str) else getattr(env, "spec", None)
    if target_return is None and spec is not None:
        target_return = spec.reward_threshold
    policy = make_policy(
        envs.single_observation_space,
        envs.single_action_space,
        rng=rng,
        hidden=hidden,
        activation=activation,
        **policy_kwargs,
    )
    obs_dim = int(np.prod(envs.single_observation_space.shape))
    if baseline == "value":
        base: Any = ValueBaseline(obs_dim, hidden=hidden, lr=value_lr, rng=rng)
    elif baseline == "moving_average":
        base = MovingAverageBaseline()
    elif baseline is None:
        base = None
    else:
        raise ValueError(f"baseline must be 'value', 'moving_average' or None, got {baseline!r}")
    opt = nn.Adam(policy.parameters(), lr=lr)
    history = History()
    agent = PolicyAgent(policy, base, history)
    if isinstance(env, gym.vector.VectorEnv):
        eval_envs = env  # its own sub-environments, one greedy episode each
    elif isinstance(env, str) and gym.spec(env).vector_entry_point is not None:
        eval_envs = make_vector_env(env, eval_episodes)
    else:
        eval_envs = None
    next_eval, update = eval_every, 0
    # Small matrix products: extra BLAS threads only wait on each other (one_blas_thread).
    with one_blas_thread(), progress_bar(total_steps, desc="REINFORCE", enabled=progress) as bar:
        while history.steps < total_steps:
            batch = collect_episodes(envs, policy, rng, seed=seed if update == 0 else None)
            update += 1
            boot = None
            if isinstance(base, ValueBaseline):
                boot = np.where(batch.terminated, 0.0, base(batch.final_observations))
            psi = pg_weights(batch.rewards, weight, gamma, boot)
            returns = psi
            if base is not None:
                if weight != "reward_to_go":
                    returns = pg_weights(batch.rewards, "reward_to_go", gamma, boot)
                psi = psi - base(batch.observations)
                base.update(batch.observations, returns)
            if normalize:
                psi = (psi - psi.mean()) / (psi.std() + 1e-8)
            history.entropy.append(
                policy.backward(batch.observations, batch.actions, psi, entropy_coef)
            )
            grads = policy.gradients()
            if max_grad_norm is not None:
                nn.clip_grad_norm(grads, max_grad_norm)
            opt.step(grads)
            n_steps = int(batch.lengths.sum())
            history.steps += n_steps
            history.episode_returns.extend(float(r.sum()) for r in batch.rewards)
            history.episode_lengths.extend(int(n) for n in batch.lengths)
            bar.update(n_steps)
            if history.steps >= next_eval or history.steps >= total_steps:
                next_eval += eval_every
                if eval_envs is not None:
                    score = _fast_greedy_returns(eval_envs, agent, seed + 10_000).mean()
                else:
                    score = evaluate(agent, env, eval_episodes, seed + 10_000).mean()
                history.eval_steps.append(history.steps)
                history.eval_returns.append(float(score))
                bar.set_postfix(eval=f"{score:.0f}")
                if target_return is not None and score >= target_return:
                    if history.solved_step is None:
                        history.solved_step = history.steps
                        history.solved_episode = len(history.episode_returns)
                    if stop_when_solved:
                        break
    history.wall_time = time.perf_counter() - start
    return agent
