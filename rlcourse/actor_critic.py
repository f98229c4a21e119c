r"""Actor-critic methods in numpy: A2C and PPO on vectorised environments.

An actor (a policy network whose outputs parametrise a :mod:`rlcourse.distributions` head) and
a critic (a state-value network :math:`V_w`) learn together from short rollouts of ``n_envs``
environments run in lock-step. The critic turns each rollout into advantages
(:func:`rlcourse.advantages.gae`); the actor ascends

.. math::
    \nabla_\theta J \approx \frac1B \sum_i \hat A_i\, \nabla_\theta \log \pi_\theta(a_i \mid s_i)
    + \beta\, \nabla_\theta \mathcal H[\pi_\theta(\cdot \mid s_i)],

A2C once per rollout (Mnih et al. 2016, Algorithm S3, synchronous), PPO over several epochs of
minibatches of the clipped surrogate (Schulman et al. 2017, eq. 7):

.. math::
    L^{\text{CLIP}}(\theta) = \mathbb E_t\big[\min\big(\rho_t \hat A_t,\;
    \operatorname{clip}(\rho_t, 1-\epsilon, 1+\epsilon)\, \hat A_t\big)\big], \qquad
    \rho_t = \frac{\pi_\theta(a_t \mid s_t)}{\pi_{\theta_\text{old}}(a_t \mid s_t)}.

The defaults are those of the RL Baselines3 Zoo for CartPole-v1 (Raffin 2020), so
``benchmarks/pg_vs_sb3.py`` compares like with like against Stable-Baselines3.

References
----------
Sutton & Barto (2018), *Reinforcement Learning: An Introduction*, 2nd ed., §13.5.
Mnih et al. (2016), *Asynchronous methods for deep reinforcement learning*, ICML.
Schulman, Wolski, Dhariwal, Radford & Klimov (2017), *Proximal policy optimization
algorithms*, arXiv:1707.06347.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import gymnasium as gym
import numpy as np

from rlcourse.advantages import gae
from rlcourse.distributions import Categorical, DiagGaussian
from rlcourse.evaluation import evaluate
from rlcourse.fast_stepping import fast_vector_env, one_blas_thread
from rlcourse.nn import (
    Adam,
    Dense,
    RMSprop,
    clip_grad_norm,
    huber_loss,
    mse_loss,
)
from rlcourse.progress import progress_bar
from rlcourse.vector_rollouts import VectorRollouts, make_vec_env

__all__ = [
    "DEFAULTS",
    "ActorCritic",
    "ActorCriticAgent",
    "clipped_surrogate",
    "train",
    "value_loss",
]

#: Hyperparameters of :func:`train` per algorithm. PPO: the Zoo's CartPole-v1 entry
#: (``hyperparams/ppo.yml``); A2C: Stable-Baselines3's A2C defaults with the Zoo's
#: ``n_envs: 8, ent_coef: 0.0`` (``hyperparams/a2c.yml``).
DEFAULTS: dict[str, dict[str, Any]] = {
    "ppo": dict(
        n_envs=8, n_steps=32, batch_size=256, n_epochs=20, gamma=0.98, gae_lambda=0.8,
        lr=1e-3, lr_decay=True, clip_range=0.2, clip_decay=True, clip_range_vf=None,
        ent_coef=0.0, vf_coef=0.5, max_grad_norm=0.5, normalize_advantage=True,
        optimizer="adam", hidden=(64, 64), shared=False, critic_loss="mse",
    ),
    "a2c": dict(
        n_envs=8, n_steps=5, gamma=0.99, gae_lambda=1.0, lr=7e-4, lr_decay=False,
        ent_coef=0.0, vf_coef=0.5, max_grad_norm=0.5, normalize_advantage=False,
        optimizer="rmsprop", hidden=(64, 64), shared=False, critic_loss="mse",
    ),
}  # fmt: skip


def _tower_view(
    flat: np.ndarray, start: int, stride: int, towers: int, shape: tuple[int, ...]
) -> np.ndarray:
    """A ``(towers, *shape)`` view of ``flat``: tower ``k``'s C-contiguous block starts at
    ``start + k * stride``, so that one numpy call computes a layer of every tower."""
    if start + (towers - 1) * stride + int(np.prod(shape)) > flat.size:
        raise ValueError("tower view out of bounds")
    block = np.empty(shape, dtype=flat.dtype).strides
    return np.lib.stride_tricks.as_strided(
        flat[start:], shape=(towers, *shape), strides=(stride * flat.itemsize, *block)
    )


class ActorCritic:
    r"""Policy and value networks, separate or on one shared trunk.

    Separate: two tanh MLPs ``obs → hidden → policy outputs`` and ``obs → hidden → 1`` (SB3's
    ``MlpPolicy``). Shared: one trunk, two linear heads; the trunk's gradient is the sum of
    both heads' (the critic's loss is then weighted against the actor's by ``vf_coef``).
    Continuous actions add a state-independent log standard deviation, initialised at 0.

    The layers are initialised as :class:`rlcourse.nn.Dense` (orthogonal, gain :math:`\sqrt 2`
    in the trunk, 0.01 and 1 in the policy and value heads), then every parameter becomes a
    view into one flat vector. The two trunks ("towers") of the separate networks are viewed as
    one stacked array per layer, so that a layer of both is one numpy call: at CartPole's sizes
    (batches of 8 to 256 rows, 64 units) the per-call overhead of numpy is as large as the
    arithmetic. Forward and backward are those of :class:`rlcourse.nn.Dense` and
    :class:`rlcourse.nn.Tanh`, operation for operation, so the numbers are the same, but for
    the bias gradients (column sums), which are products with a vector of ones here, equal to
    :class:`~rlcourse.nn.Dense`'s within float32 rounding (the order of the sum differs):

    .. math::
        h_{l+1} = \tanh(h_l W_l + b_l), \qquad
        \frac{\partial L}{\partial W_l} = h_l^\top g_l, \quad
        g_{l-1} = \big(g_l W_l^\top\big) \odot (1 - h_l^2),

    with :math:`g_l` the gradient of the loss with respect to :math:`h_l W_l + b_l`.

    Parameters
    ----------
    n_obs : int
    n_out : int
        Number of actions (discrete) or action dimensions (continuous).
    continuous : bool
    hidden : tuple of int
    shared : bool
    rng : numpy.random.Generator
    dtype : numpy dtype
        float32 to train, float64 for gradient checks.
    """

    def __init__(
        self,
        n_obs: int,
        n_out: int,
        *,
        continuous: bool,
        hidden: tuple[int, ...] = (64, 64),
        shared: bool = False,
        rng: np.random.Generator,
        dtype: type = np.float32,
    ) -> None:
        self.continuous, self.shared, self.dtype = continuous, shared, dtype
        sizes = list(zip((n_obs, *hidden[:-1]), hidden, strict=True))
        gain = np.sqrt(2.0)
        towers = [
            [Dense(a, b, rng=rng, gain=gain, dtype=dtype) for a, b in sizes]
            for _ in range(1 if shared else 2)
        ]
        # Small policy outputs start the policy near uniform (Andrychowicz et al. 2021, §3).
        pi_head = Dense(hidden[-1], n_out, rng=rng, gain=0.01, dtype=dtype)
        v_head = Dense(hidden[-1], 1, rng=rng, gain=1.0, dtype=dtype)
        self._flatten(towers, pi_head, v_head, n_out if continuous else 0)
        self._ones = np.ones(0, dtype=dtype)

    def _flatten(
        self, towers: list[list[Dense]], pi_head: Dense, v_head: Dense, n_log_std: int
    ) -> None:
        # One flat vector holds every parameter (and another every gradient), so that Adam and
        # gradient clipping are a handful of numpy calls. Its order is the policy network
        # (trunk, head), then the value network (trunk, head), or the shared trunk and the two
        # heads: tower k's layer l sits at the offset of tower 0's plus k times the policy
        # network's size.
        tower = sum(d.W.size + d.b.size for d in towers[0])
        pi_size = pi_head.W.size + pi_head.b.size
        size = len(towers) * tower + pi_size + v_head.W.size + v_head.b.size + n_log_std
        self.flat_params = np.zeros(size, dtype=self.dtype)
        self.flat_grads = np.zeros(size, dtype=self.dtype)
        stride, n = tower + pi_size, len(towers)
        self._W, self._b, self._dW, self._db = [], [], [], []
        at = 0
        for layer, d in enumerate(towers[0]):
            for name, shape in (("W", d.W.shape), ("b", (1, d.b.size))):
                param = _tower_view(self.flat_params, at, stride, n, shape)
                param[...] = np.stack([getattr(t[layer], name).reshape(shape) for t in towers])
                getattr(self, "_" + name).append(param)
                grad = _tower_view(self.flat_grads, at, stride, n, shape)
                getattr(self, "_d" + name).append(grad)
                at += int(np.prod(shape))
        for key, d, start in (("pi", pi_head, tower), ("v", v_head, n * tower + pi_size)):
            for name in ("W", "b"):
                value = getattr(d, name)
                view = self.flat_params[start : start + value.size].reshape(value.shape)
                view[...] = value
                grad = self.flat_grads[start : start + value.size].reshape(value.shape)
                setattr(self, f"_{name}_{key}", view)
                setattr(self, f"_d{name}_{key}", grad)
                start += value.size
        self.log_std = self.flat_params[size - n_log_std :] if n_log_std else None
        self.d_log_std = self.flat_grads[size - n_log_std :] if n_log_std else None

    def parameters(self) -> list[np.ndarray]:
        """All parameters, as one flat float32 vector (the layers hold views into it)."""
        return [self.flat_params]

    def gradients(self) -> list[np.ndarray]:
        """All gradients, as one flat vector in the order of :meth:`parameters`."""
        return [self.flat_grads]

    def _trunks(self, obs: np.ndarray, towers: int | None) -> np.ndarray:
        """The last hidden layer of the first ``towers`` towers (all if None), (towers, N, H)."""
        x = obs
        self._inputs = []
        for W, b in zip(self._W, self._b, strict=True):
            self._inputs.append(x)
            x = np.matmul(x, W[:towers])  # the observations broadcast to every tower
            x += b[:towers]
            np.tanh(x, out=x)
        self._top = x
        return x

    def forward(self, obs: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Policy outputs (N, n_out) and values (N,), keeping what :meth:`backward` needs."""
        x = self._trunks(obs, None)
        out = x[0] @ self._W_pi
        out += self._b_pi
        v = x[-1] @ self._W_v
        v += self._b_v
        return out, v[:, 0]

    def policy(self, obs: np.ndarray) -> np.ndarray:
        """Policy outputs (N, n_out) alone, the same numbers as :meth:`forward`'s, without
        computing the critic (for rollouts that need no values)."""
        out = self._trunks(obs, 1)[0] @ self._W_pi
        out += self._b_pi
        return out

    def distribution(self, out: np.ndarray) -> Categorical | DiagGaussian:
        """The action distribution the policy outputs parametrise."""
        if self.continuous:
            return DiagGaussian(out, self.log_std)
        # Column-major logits: the softmax's max and sum over the few actions of each row are
        # then a few long vector operations, not one short loop per row (the same numbers).
        return Categorical(np.asfortranarray(out))

    def backward(self, d_out: np.ndarray, d_values: np.ndarray) -> None:
        """Set every gradient from ``dL/d policy outputs`` and ``dL/d values``."""
        g_pi = d_out.astype(self.dtype, copy=False)
        g_v = d_values.astype(self.dtype, copy=False)[:, None]
        top = self._top
        # Bias gradients are column sums, taken as products with a row of ones: numpy's sum
        # over the rows of a (256, 64) array is a strided loop several times slower.
        if self._ones.size < len(g_v):
            self._ones = np.ones(len(g_v), dtype=self.dtype)
        ones = self._ones[: len(g_v)]
        np.matmul(top[0].T, g_pi, out=self._dW_pi)
        np.matmul(ones, g_pi, out=self._db_pi)
        np.matmul(top[-1].T, g_v, out=self._dW_v)
        np.matmul(ones, g_v, out=self._db_v)
        # g_v @ W_v.T has an inner dimension of 1, for which numpy's matmul leaves BLAS; the
        # broadcast product is the same numbers.
        if top.shape[0] == 1:
            g = (g_pi @ self._W_pi.T + g_v * self._W_v[:, 0])[None]
        else:
            g = np.empty_like(top)
            np.matmul(g_pi, self._W_pi.T, out=g[0])
            np.multiply(g_v, self._W_v[:, 0], out=g[1])
        for layer in range(len(self._W) - 1, -1, -1):
            y = self._inputs[layer + 1] if layer + 1 < len(self._W) else top
            slope = y * y
            np.subtract(1.0, slope, out=slope)  # tanh' = 1 - tanh^2
            g *= slope
            x = self._inputs[layer]
            np.matmul(np.swapaxes(x, -1, -2), g, out=self._dW[layer])
            np.matmul(ones[None], g, out=self._db[layer])
            if layer:  # the observations need no gradient
                g = np.matmul(g, np.swapaxes(self._W[layer], -1, -2))


def clipped_surrogate(
    log_prob: np.ndarray, old_log_prob: np.ndarray, advantages: np.ndarray, clip: float
) -> tuple[float, np.ndarray]:
    r"""PPO's clipped surrogate as a loss to minimise, and its gradient in ``log_prob``.

    .. math::
        L = -\frac1B \sum_i \min(\rho_i \hat A_i, \operatorname{clip}(\rho_i, 1-\epsilon,
        1+\epsilon)\hat A_i), \qquad
        \frac{\partial L}{\partial \log\pi_i} = -\frac1B \rho_i \hat A_i\,
        \mathbb 1[\rho_i \hat A_i \le \operatorname{clip}(\rho_i)\hat A_i],

    since :math:`\partial\rho/\partial\log\pi = \rho`. The gradient vanishes exactly where
    the ratio has left the trust region in the direction the advantage pushes it
    (Schulman et al. 2017, eq. 7 and Figure 1).
    """
    ratio = np.exp(log_prob - old_log_prob)
    unclipped = ratio * advantages
    # minimum(maximum(.)) is np.clip without its Python-level overhead (called 20 times a batch)
    clipped = np.minimum(np.maximum(ratio, 1.0 - clip), 1.0 + clip) * advantages
    active = unclipped <= clipped
    n = max(log_prob.size, 1)
    # add.reduce / n is np.mean's numbers, without its overhead
    loss = -np.add.reduce(np.minimum(unclipped, clipped)) / n
    return float(loss), (unclipped * active) / -n


def value_loss(
    values: np.ndarray,
    returns: np.ndarray,
    *,
    kind: str | Callable[..., tuple[float, np.ndarray]] = "mse",
    old_values: np.ndarray | None = None,
    clip: float | None = None,
) -> tuple[float, np.ndarray]:
    r"""The critic's loss and its gradient in ``values``: MSE or Huber, optionally clipped.

    With ``clip``, PPO's pessimistic clipped value loss
    :math:`\max\big((V - G)^2, (V_\text{old} + \operatorname{clip}(V - V_\text{old}, \pm c)
    - G)^2\big)` (the OpenAI Baselines PPO2 implementation; Engstrom et al. 2020 found it
    does not help). Huber is :func:`rlcourse.nn.huber_loss` with δ = 1, the CartPole
    lecture's critic loss.
    """
    loss_fn = kind if callable(kind) else {"mse": mse_loss, "huber": huber_loss}[kind]
    if clip is None or old_values is None:
        return loss_fn(values, returns)
    if callable(kind):
        raise ValueError("value clipping needs kind='mse' or 'huber'")
    moved = old_values + np.clip(values - old_values, -clip, clip)
    # Per-sample losses decide, sample by sample, which of the two terms is the larger.
    _, grad = loss_fn(values, returns)
    _, grad_c = loss_fn(moved, returns)
    per, per_c = _per_sample(values - returns, kind), _per_sample(moved - returns, kind)
    use_c = per_c > per
    grad = np.where(use_c, grad_c * (np.abs(values - old_values) <= clip), grad)
    return float(np.mean(np.maximum(per, per_c))), grad


def _per_sample(diff: np.ndarray, kind: str) -> np.ndarray:
    if kind == "mse":
        return diff * diff
    return np.where(np.abs(diff) <= 1.0, 0.5 * diff * diff, np.abs(diff) - 0.5)


@dataclass
class ActorCriticAgent:
    """A trained actor-critic: ``act`` gives the greedy (discrete) or mean (continuous) action.

    Attributes
    ----------
    net : ActorCritic
    history : dict
        ``episode_returns``, ``episode_lengths``, ``episode_end_steps`` (the step count when
        each training episode ended), ``evaluations`` (``(step, mean greedy return)`` pairs),
        ``losses``, ``seconds`` and ``cpu_seconds`` (training wall and CPU time, evaluations
        excluded).
    """

    net: ActorCritic
    low: np.ndarray | None = None
    high: np.ndarray | None = None
    history: dict[str, Any] = field(default_factory=dict)

    def act_batch(self, observations: np.ndarray) -> np.ndarray:
        out = self.net.policy(np.asarray(observations, dtype=np.float32))
        if self.net.continuous:
            return np.clip(out, self.low, self.high)
        return out.argmax(axis=-1)

    def act(self, observation: Any) -> Any:
        a = self.act_batch(np.asarray(observation, dtype=np.float32)[None])[0]
        return a if self.net.continuous else int(a)

    def value(self, observations: np.ndarray) -> np.ndarray:
        """The critic's :math:`V(s)` for a batch of observations."""
        return self.net.forward(np.asarray(observations, dtype=np.float32))[1]


#: What :func:`_update` reads of a rollout (the values only to clip the critic's loss).
_UPDATE_KEYS = ("obs", "actions", "adv", "logp", "values", "returns")


def _update(net, opt, batch: dict, idx: np.ndarray | None, hp: dict, clip: float | None) -> float:
    """One gradient step on the rows ``idx`` of the flattened rollout (all of them, in order,
    when None: no copy), A2C when ``clip`` is None, PPO otherwise."""
    if idx is not None:
        batch = {k: v[idx] for k, v in batch.items()}
    obs, actions, adv = batch["obs"], batch["actions"], batch["adv"]
    n = len(obs)
    if hp["normalize_advantage"] and n > 1:
        # adv.std() is sqrt(mean(centred^2)); add.reduce / n is np.mean's numbers, without
        # its overhead (more than the arithmetic at these sizes)
        centred = adv - np.add.reduce(adv) / adv.size
        adv = centred / (np.sqrt(np.add.reduce(centred * centred) / adv.size) + 1e-8)
    out, values = net.forward(obs)
    dist = net.distribution(out)
    logp = dist.log_prob(actions)
    if clip is None:  # A2C: L = -mean(A log pi)
        loss_pi, d_logp = float(-np.add.reduce(adv * logp) / adv.size), -adv / n
    else:
        loss_pi, d_logp = hp["surrogate_fn"](logp, batch["logp"], adv, clip)
    vf_clip = hp.get("clip_range_vf")
    old_values = None if vf_clip is None else batch["values"]
    loss_v, d_v = value_loss(
        values, batch["returns"], kind=hp["critic_loss"], old_values=old_values, clip=vf_clip
    )
    # Entropy bonus: minimise -beta * mean(H) (a Gaussian's entropy reads log_std, which the
    # step below changes in place: take it now).
    beta = hp["ent_coef"] / n
    entropy = float(np.mean(dist.entropy())) if beta else 0.0
    if net.continuous:
        g_mu, g_ls = dist.grad_log_prob(actions)
        d_out = d_logp[:, None] * g_mu
        net.d_log_std[...] = np.sum(d_logp[:, None] * g_ls, axis=0) - beta * out.shape[0]
    else:
        d_out = d_logp[:, None] * dist.grad_log_prob(actions)
        if beta:
            d_out = d_out - beta * dist.grad_entropy()
        d_out = np.ascontiguousarray(d_out)  # row-major again, as the backward pass sums rows
    net.backward(d_out, hp["vf_coef"] * d_v)
    clip_grad_norm(net.gradients(), hp["max_grad_norm"])
    opt.step(net.gradients())
    return loss_pi + hp["vf_coef"] * loss_v - hp["ent_coef"] * entropy


def train(
    env: str | gym.Env = "CartPole-v1",
    *,
    total_steps: int = 100_000,
    seed: int = 0,
    progress: bool = True,
    algorithm: str = "ppo",
    eval_every: int | None = None,
    eval_episodes: int = 10,
    advantage_fn: Callable[..., np.ndarray] = gae,
    surrogate_fn: Callable[..., tuple[float, np.ndarray]] = clipped_surrogate,
    **hyperparameters: Any,
) -> ActorCriticAgent:
    r"""Train PPO (default) or A2C on ``n_envs`` parallel copies of ``env``.

    Each iteration collects ``n_steps`` steps from every environment, computes GAE(λ)
    advantages and λ-returns :math:`\hat A_t + V(S_t)` (the critic's targets), then updates:
    A2C with one gradient step on the whole rollout, PPO with ``n_epochs`` passes of shuffled
    minibatches of ``batch_size``. Learning rate and clip range decay linearly to 0 when
    ``lr_decay`` / ``clip_decay`` (the Zoo's ``lin_`` schedules).

    Parameters
    ----------
    env : str or gymnasium.Env
        Discrete (Categorical policy) or Box (DiagGaussian policy) actions.
    total_steps : int
        Environment steps, summed over the parallel environments.
    seed : int
        Seeds the networks, the action sampling and the environments.
    progress : bool
        Show a progress bar (:func:`rlcourse.progress.progress_bar`).
    algorithm : {"ppo", "a2c"}
    eval_every : int, optional
        Greedy evaluation (:func:`rlcourse.evaluation.evaluate`, ``eval_episodes`` episodes)
        every this many steps, recorded in ``history["evaluations"]``.
    **hyperparameters
        Override :data:`DEFAULTS` [algorithm]: ``n_envs``, ``n_steps``, ``batch_size``,
        ``n_epochs``, ``gamma``, ``gae_lambda``, ``lr``, ``clip_range``, ``clip_range_vf``,
        ``ent_coef``, ``vf_coef``, ``max_grad_norm``, ``normalize_advantage``,
        ``optimizer`` ("adam" or "rmsprop"), ``hidden``, ``shared``, ``critic_loss``
        ("mse", "huber" or a function ``(pred, target) -> (loss, dloss/dpred)``).
    advantage_fn, surrogate_fn : callable
        Replace :func:`rlcourse.advantages.gae` and :func:`clipped_surrogate` (same
        signatures): how exercise 9 plugs a student's pieces into this trainer.

    Returns
    -------
    ActorCriticAgent
    """
    if algorithm not in DEFAULTS:
        raise ValueError(f"algorithm must be one of {sorted(DEFAULTS)}, got {algorithm!r}")
    unknown = set(hyperparameters) - set(DEFAULTS["ppo"]) - set(DEFAULTS["a2c"])
    if unknown:
        raise TypeError(f"unknown hyperparameters: {sorted(unknown)}")
    hp = {**DEFAULTS[algorithm], **hyperparameters, "surrogate_fn": surrogate_fn}
    rng = np.random.default_rng(seed)
    envs = fast_vector_env(make_vec_env(env, hp["n_envs"], seed))
    space = envs.single_action_space
    continuous = isinstance(space, gym.spaces.Box)
    n_out = int(np.prod(space.shape)) if continuous else int(space.n)
    net = ActorCritic(
        int(np.prod(envs.single_observation_space.shape)),
        n_out,
        continuous=continuous,
        hidden=tuple(hp["hidden"]),
        shared=hp["shared"],
        rng=rng,
    )
    opt_cls = {"adam": lambda p, lr: Adam(p, lr, eps=1e-5), "rmsprop": RMSprop}[hp["optimizer"]]
    opt = opt_cls(net.parameters(), lr=hp["lr"])
    agent = ActorCriticAgent(net, getattr(space, "low", None), getattr(space, "high", None))
    eval_id = env if isinstance(env, str) else env.spec.id if env.spec else env
    rollouts = VectorRollouts(envs, seed)
    per_iter = hp["n_envs"] * hp["n_steps"]
    losses, evaluations, eval_seconds = [], [], 0.0
    next_eval = eval_every or np.inf
    start, start_cpu, eval_cpu = time.perf_counter(), time.process_time(), 0.0
    # Small matrix products: extra BLAS threads only wait on each other (one_blas_thread).
    with (
        one_blas_thread(),
        progress_bar(total_steps, desc=algorithm.upper(), enabled=progress) as bar,
    ):
        while rollouts.steps < total_steps:
            batch = rollouts.collect(net, hp["n_steps"], rng)
            adv = advantage_fn(
                batch["rewards"],
                batch["values"],
                batch["next_values"],
                batch["terminated"],
                batch["truncated"],
                hp["gamma"],
                hp["gae_lambda"],
            )
            batch["adv"], batch["returns"] = adv, adv + batch["values"]
            valid = batch.pop("valid").reshape(-1)
            every = valid.all()  # no auto-reset step in the rollout: nothing to drop
            flat = {
                k: v.reshape(-1, *v.shape[2:]) if every else v.reshape(-1, *v.shape[2:])[valid]
                for k, v in batch.items()
                if k in _UPDATE_KEYS and (k != "values" or hp.get("clip_range_vf") is not None)
            }
            remaining = max(1.0 - rollouts.steps / total_steps, 0.0)
            opt.lr = hp["lr"] * (remaining if hp["lr_decay"] else 1.0)
            n = int(valid.sum())
            if algorithm == "a2c":
                losses.append(_update(net, opt, flat, None, hp, None))
            else:
                clip = hp["clip_range"] * (remaining if hp["clip_decay"] else 1.0)
                for _ in range(hp["n_epochs"]):
                    order = rng.permutation(n)
                    for lo in range(0, n, hp["batch_size"]):
                        idx = order[lo : lo + hp["batch_size"]]
                        losses.append(_update(net, opt, flat, idx, hp, clip))
            bar.update(per_iter)
            if rollouts.returns:
                bar.set_postfix(ret=f"{np.mean(rollouts.returns[-20:]):.0f}")
            if rollouts.steps >= next_eval:
                t0, c0 = time.perf_counter(), time.process_time()
                score = float(np.mean(evaluate(agent, eval_id, eval_episodes, seed=10_000)))
                evaluations.append((rollouts.steps, score))
                eval_seconds += time.perf_counter() - t0
                eval_cpu += time.process_time() - c0
                next_eval += eval_every
    envs.close()
    agent.history = dict(
        episode_returns=np.asarray(rollouts.returns),
        episode_lengths=np.asarray(rollouts.lengths),
        episode_end_steps=np.asarray(rollouts.end_steps),
        evaluations=evaluations,
        losses=np.asarray(losses),
        seconds=time.perf_counter() - start - eval_seconds,
        cpu_seconds=time.process_time() - start_cpu - eval_cpu,
        steps=rollouts.steps,
        hyperparameters=hp,
        algorithm=algorithm,
    )
    return agent
