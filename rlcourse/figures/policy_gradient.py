r"""Figures for the chapter on policy gradient, each a thin layer over
:mod:`rlcourse.policy_gradient`.

- :func:`train_versions`, :func:`plot_versions`: Hung-yi Lee's versions of the weight of
  :math:`\nabla \log \pi(A_t \mid S_t)`, each trained on CartPole-v1;
- :func:`gradient_variance`, :func:`plot_gradient_variance`: the spread of the one-episode
  gradient estimate at one fixed policy, with and without each variance reduction;
- :func:`gamma_study`, :func:`gamma_figure`: REINFORCE for several discounts, precomputed for
  a γ slider;
- :func:`plot_ppo_objective`: the clipped surrogate objective of PPO (Schulman et al. 2017,
  Figure 1);
- :class:`ContinuousCartPoleVector`, :class:`ContinuousCartPole`: CartPole with a continuous
  force in [-1, 1] (times 10 N), a continuous-control task whose optimum (500, the time limit)
  is known, for the Gaussian policy.

References
----------
Sutton & Barto (2018), *Reinforcement Learning: An Introduction*, 2nd ed., chapter 13;
Williams (1992); Schulman et al. (2017), *Proximal Policy Optimization Algorithms*.
"""

from __future__ import annotations

import functools
from collections.abc import Sequence
from typing import Any

import gymnasium as gym
import matplotlib.pyplot as plt
import numpy as np
from gymnasium.envs.classic_control.cartpole import CartPoleVectorEnv
from matplotlib.figure import Figure

from rlcourse import policy_gradient as pg
from rlcourse.rollout import returns_to_go

__all__ = [
    "GAMMAS",
    "VERSIONS",
    "ContinuousCartPole",
    "ContinuousCartPoleVector",
    "gamma_figure",
    "gamma_study",
    "gradient_variance",
    "plot_gradient_variance",
    "plot_learning_curve",
    "plot_ppo_objective",
    "plot_versions",
    "train_versions",
]

#: Lee's versions: (label, hyperparameters of :func:`rlcourse.policy_gradient.train`).
VERSIONS: dict[str, dict[str, Any]] = {
    "v0 immediate reward": dict(weight="immediate", baseline=None, normalize=False),
    "v1 whole return": dict(weight="total", gamma=1.0, baseline=None, normalize=False),
    "v2 reward to go, γ = 0.99": dict(weight="reward_to_go", baseline=None, normalize=False),
    "v3 minus learned baseline": dict(weight="reward_to_go", baseline="value", normalize=True),
}

#: Discounts of the γ slider.
GAMMAS = (0.9, 0.95, 0.99, 1.0)


def _smooth(x: Sequence[float], n: int = 20) -> np.ndarray:
    x = np.asarray(x, dtype=float)
    if len(x) < n:
        return x
    return np.convolve(x, np.ones(n) / n, mode="valid")


def _curve(history: pg.History) -> tuple[np.ndarray, np.ndarray]:
    """Smoothed episode returns against the environment steps at each episode's end."""
    steps = np.cumsum(history.episode_lengths)
    y = _smooth(history.episode_returns)
    return steps[len(steps) - len(y) :], y


def train_versions(
    seeds: Sequence[int] = (0,), total_steps: int = 30_000
) -> dict[str, list[pg.History]]:
    """Train each of :data:`VERSIONS` on CartPole-v1 for the whole budget (no early stop)."""
    return {
        name: [
            pg.train(
                "CartPole-v1",
                total_steps=total_steps,
                seed=s,
                progress=False,
                stop_when_solved=False,
                eval_every=10**9,
                **kw,
            ).history
            for s in seeds
        ]
        for name, kw in VERSIONS.items()
    }


def plot_versions(results: dict[str, list[pg.History]]) -> Figure:
    """Learning curves (left) and the policy's entropy (right) of each version."""
    fig, (ax, ax_h) = plt.subplots(1, 2, figsize=(10, 3.6))
    for i, (name, histories) in enumerate(results.items()):
        for j, h in enumerate(histories):
            x, y = _curve(h)
            ax.plot(x, y, color=f"C{i}", lw=1.2, label=name if j == 0 else None)
            n = len(h.entropy)
            ax_h.plot(np.linspace(0, h.steps, n), h.entropy, color=f"C{i}", lw=1.2)
    ax.axhline(475, color="k", ls=":", lw=1)
    ax.set(xlabel="environment steps", ylabel="episode return (20-episode mean)", ylim=(0, 520))
    ax.legend(fontsize=8, loc="upper left")
    ax_h.set(xlabel="environment steps", ylabel="policy entropy (nats)", ylim=(0, 0.72))
    ax_h.axhline(np.log(2), color="k", ls=":", lw=1)
    fig.tight_layout()
    return fig


def _episode_gradient(policy: pg.SoftmaxPolicy, obs, actions, psi) -> np.ndarray:
    """:math:`\\sum_t \\Psi_t \\nabla_\\theta \\log \\pi(A_t \\mid S_t)`, flattened."""
    # backward() averages over the steps and negates (a loss): undo both.
    policy.backward(obs, actions, -np.asarray(psi) * len(psi))
    return np.concatenate([g.ravel() for g in policy.gradients()]).astype(np.float64)


def gradient_variance(
    n_episodes: int = 300, *, pretrain_steps: int = 3000, seed: int = 0
) -> dict[str, Any]:
    r"""The one-episode REINFORCE estimate at one fixed policy, under each reduction.

    A policy is trained briefly (so that episodes last a few dozen steps), then frozen;
    ``n_episodes`` episodes are sampled from it and, for each weighting, the estimate of every
    episode is formed. Returned per weighting: ``variance``, the total variance
    :math:`\operatorname{tr}\operatorname{Cov}[\hat g]` of one episode's estimate, and
    ``cosine``, the cosine between its mean and the mean of the undiscounted estimates (the
    direction of :math:`\nabla J` for the undiscounted return).
    """
    agent = pg.train(
        "CartPole-v1",
        total_steps=pretrain_steps,
        seed=seed,
        progress=False,
        stop_when_solved=False,
        eval_every=10**9,
    )
    policy = agent.policy
    rng = np.random.default_rng(seed + 1)
    # Both batches reset from seeds: an unseeded reset draws fresh entropy, and the figure
    # (and its test) would change from run to run.
    fit = pg.collect_episodes(
        pg.make_vector_env("CartPole-v1", n_episodes), policy, rng, seed=seed + 1
    )
    value = pg.ValueBaseline(4, hidden=(64,), lr=1e-2, epochs=300, rng=rng)
    value.update(fit.observations, pg.pg_weights(fit.rewards, "reward_to_go", 0.99))
    batch = pg.collect_episodes(
        pg.make_vector_env("CartPole-v1", n_episodes), policy, rng, seed=seed + 2
    )
    ends = np.cumsum(batch.lengths)[:-1]
    obs, acts = np.split(batch.observations, ends), np.split(batch.actions, ends)
    mean_rtg = pg.pg_weights(batch.rewards, "reward_to_go", 0.99).mean()
    weightings = {
        "whole return": lambda r, o: np.full(len(r), r.sum()),
        "reward to go": lambda r, o: returns_to_go(r, 1.0),
        "+ discount 0.99": lambda r, o: returns_to_go(r, 0.99),
        "+ mean baseline": lambda r, o: returns_to_go(r, 0.99) - mean_rtg,
        "+ learned v(s)": lambda r, o: returns_to_go(r, 0.99) - value(o),
    }
    grads = {
        name: np.array(
            [
                _episode_gradient(policy, o, a, f(r, o))
                for r, o, a in zip(batch.rewards, obs, acts, strict=True)
            ]
        )
        for name, f in weightings.items()
    }
    reference = grads["whole return"].mean(axis=0)
    out = {}
    for name, g in grads.items():
        mean = g.mean(axis=0)
        cosine = float(mean @ reference / (np.linalg.norm(mean) * np.linalg.norm(reference)))
        out[name] = dict(variance=float(g.var(axis=0).sum()), cosine=cosine)
    return dict(results=out, mean_length=float(batch.lengths.mean()), n_episodes=n_episodes)


def plot_gradient_variance(result: dict[str, Any]) -> Figure:
    """Bars of the total variance of a one-episode estimate (log scale)."""
    names = list(result["results"])
    var = [result["results"][n]["variance"] for n in names]
    fig, ax = plt.subplots(figsize=(7, 3.2))
    ax.bar(range(len(names)), var, color=[f"C{i}" for i in range(len(names))])
    ax.set_xticks(range(len(names)), names, fontsize=9)
    ax.set_yscale("log")
    ax.set_ylabel(r"tr Cov of one episode's $\hat g$")
    ax.set_title(
        f"{result['n_episodes']} episodes of one fixed policy "
        f"(mean length {result['mean_length']:.0f} steps)",
        fontsize=10,
    )
    fig.tight_layout()
    return fig


def gamma_study(
    gammas: Sequence[float] = GAMMAS, seeds: Sequence[int] = (0,), total_steps: int = 30_000
) -> dict[float, list[pg.History]]:
    """REINFORCE with a learned baseline for each discount, full budget, no early stop."""
    return {
        g: [
            pg.train(
                "CartPole-v1",
                total_steps=total_steps,
                seed=s,
                gamma=g,
                progress=False,
                stop_when_solved=False,
                eval_every=10**9,
            ).history
            for s in seeds
        ]
        for g in gammas
    }


def gamma_figure(gamma: float, data: dict[float, list[pg.History]]) -> Figure:
    """Left: the weight :math:`G_t` of each step of a 500-step CartPole episode (+1 a step)
    under ``gamma``, normalised to its maximum; right: learning curves, ``gamma``'s in colour.

    Every discount of ``data`` is drawn, the chosen one in colour over the others in grey, so
    the axes are the same for every ``gamma``; the γ slider redraws the figure in place
    through its update hook (:data:`rlcourse.slider_parts.UPDATE_HOOK`).
    """
    fig, (ax_w, ax) = plt.subplots(1, 2, figsize=(10, 3.4), layout="constrained")
    t = np.arange(500)
    for g in data:
        w = returns_to_go(np.ones(500), g)
        ax_w.plot(t, w / w.max())
    ax_w.set(xlabel="step t", ylabel=r"$G_t / \max_t G_t$", ylim=(0, 1.05))
    for histories in data.values():
        for h in histories:
            ax.plot(*_curve(h))
    ax.axhline(475, color="k", ls=":", lw=1)
    ax.set(xlabel="environment steps", ylabel="episode return (20-episode mean)", ylim=(0, 520))
    # The slider redraws this figure in place (rlcourse.widgets.UPDATE_HOOK).
    fig.slider_update = functools.partial(_show_gamma, fig, data=data)
    _show_gamma(fig, gamma, data=data)
    return fig


def _show_gamma(fig: Figure, gamma: float, *, data: dict[float, list[pg.History]]) -> None:
    """Highlight ``gamma`` in a figure made by :func:`gamma_figure`."""
    ax_w, ax = fig.axes
    # gamma_figure drew one weight line per discount, then every run's curve, in data's order.
    for g, line in zip(data, ax_w.lines, strict=True):
        chosen = g == gamma
        line.set(color="C3" if chosen else "0.8", lw=2 if chosen else 1)
    horizon = "∞" if gamma == 1 else f"{1 / (1 - gamma):.0f}"
    ax_w.set_title(f"credit of step t, γ = {gamma:g} (horizon 1/(1-γ) = {horizon})", fontsize=10)
    runs = [g for g, histories in data.items() for _ in histories]
    for g, line in zip(runs, ax.lines, strict=False):  # the last line is the 475 threshold
        chosen = g == gamma
        line.set(
            color="C3" if chosen else "0.8", lw=1.5 if chosen else 0.8, zorder=3 if chosen else 1
        )
    ax.set_title(f"REINFORCE with learned baseline, γ = {gamma:g}", fontsize=10)


def plot_ppo_objective(epsilon: float = 0.2) -> Figure:
    r"""One term of :math:`L^{CLIP} = \min(\rho A, \operatorname{clip}(\rho, 1-\epsilon,
    1+\epsilon) A)` against the probability ratio :math:`\rho`, for :math:`A > 0` and
    :math:`A < 0` (Schulman et al. 2017, Figure 1)."""
    rho = np.linspace(0.0, 2.0, 401)
    fig, axes = plt.subplots(1, 2, figsize=(8, 3), sharey=True)
    for ax, adv in zip(axes, (1.0, -1.0), strict=True):
        clipped = np.minimum(rho * adv, np.clip(rho, 1 - epsilon, 1 + epsilon) * adv)
        ax.plot(rho, rho * adv, color="0.7", ls="--", label=r"$\rho A$ (unclipped)")
        ax.plot(rho, clipped, color="C0", lw=2, label=r"$L^{CLIP}$")
        ax.axvline(1.0, color="k", lw=0.8, ls=":")
        ax.set(xlabel=r"ratio $\rho = \pi_\theta(a|s)/\pi_{old}(a|s)$", title=f"A = {adv:+g}")
    axes[0].legend(fontsize=8)
    fig.tight_layout()
    return fig


def plot_learning_curve(history: pg.History, *, title: str = "", target: float | None = None):
    """Episode returns (smoothed) and the periodic greedy evaluations against steps."""
    fig, ax = plt.subplots(figsize=(6, 3.2))
    x, y = _curve(history)
    ax.plot(x, y, label="training episodes (20-episode mean)")
    ax.plot(history.eval_steps, history.eval_returns, "o-", label="greedy (mean action)")
    if target is not None:
        ax.axhline(target, color="k", ls=":", lw=1)
    ax.set(xlabel="environment steps", ylabel="return", title=title)
    ax.legend(fontsize=8)
    fig.tight_layout()
    return fig


class ContinuousCartPoleVector(gym.vector.VectorWrapper):
    """CartPole-v1 pushed by a continuous force :math:`10\\,a` N, :math:`a \\in [-1, 1]`,
    on gymnasium's numpy vector CartPole (same dynamics, reward and 500-step limit)."""

    def __init__(self, num_envs: int, max_force: float = 10.0) -> None:
        super().__init__(CartPoleVectorEnv(num_envs=num_envs, max_episode_steps=500))
        self.max_force = max_force
        self.single_action_space = gym.spaces.Box(-1.0, 1.0, (1,), np.float32)
        self.action_space = gym.vector.utils.batch_space(self.single_action_space, num_envs)

    def step(self, actions: np.ndarray):
        a = np.clip(np.asarray(actions, dtype=np.float64).reshape(self.num_envs), -1.0, 1.0)
        # CartPole pushes with sign(action - 0.5) * force_mag: a per-env magnitude does the rest.
        self.env.force_mag = self.max_force * np.abs(a)
        return self.env.step((a > 0).astype(np.int64))


class ContinuousCartPole(gym.Wrapper):
    """The single-environment twin of :class:`ContinuousCartPoleVector` (for evaluation and
    animation: ``unwrapped.state`` is CartPole's)."""

    def __init__(self, max_force: float = 10.0) -> None:
        super().__init__(gym.make("CartPole-v1"))
        self.max_force = max_force
        self.action_space = gym.spaces.Box(-1.0, 1.0, (1,), np.float32)

    def step(self, action):
        a = float(np.clip(np.asarray(action, dtype=np.float64).reshape(-1)[0], -1.0, 1.0))
        self.env.unwrapped.force_mag = self.max_force * abs(a)
        return self.env.step(int(a > 0))
