r"""Tabular TD control: SARSA, Q-learning, Expected SARSA, SARSA(λ) and Watkins's Q(λ).

Sutton & Barto (2018), *Reinforcement Learning: An Introduction*, 2nd ed., §6.4–§6.6 and
§12.7, §12.10. Every learner takes a gymnasium environment with ``Discrete`` observation and
action spaces and returns ``(Q, stats)``: the action values, shape ``(n_states, n_actions)``,
and an :class:`EpisodeStats` with the undiscounted return and the length of every episode.

Episodes that *terminate* bootstrap from 0; episodes that are *truncated* (by the
environment's time limit or by ``max_steps``) bootstrap from the next state.

Speed: by default (``fast=True``) the learners step ``env.unwrapped`` — through its toy-text
table ``P`` when it has one (FrozenLake, CliffWalking, Taxi, every ``rlcourse`` environment),
else through its ``step`` — so that gymnasium's per-step wrapper checks are skipped; the time
limit of ``env.spec`` is still applied. ``fast=False`` steps ``env`` exactly as given, with
all its wrappers (use it when a wrapper changes rewards or observations).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from functools import partial
from typing import Any

import gymnasium
import numpy as np
from numpy.typing import ArrayLike

from rlcourse.policies import (
    epsilon_greedy_probs,
    greedy_action,
    softmax_action,
    softmax_probs,
)
from rlcourse.utils import SeedLike, as_generator

__all__ = [
    "EpisodeStats",
    "expected_sarsa",
    "expected_sarsa_target",
    "greedy_path",
    "q_learning",
    "q_learning_target",
    "sarsa",
    "sarsa_lambda",
    "sarsa_lambda_step",
    "sarsa_target",
    "watkins_q_lambda",
    "watkins_q_lambda_step",
]


@dataclass(frozen=True)
class EpisodeStats:
    """What happened in each training episode.

    Attributes
    ----------
    returns : numpy.ndarray, shape (n_episodes,)
        Undiscounted sum of rewards of each episode, collected while learning (the
        "sum of rewards during episode" in the figure of Example 6.6).
    lengths : numpy.ndarray of int, shape (n_episodes,)
        Number of steps of each episode.
    """

    returns: np.ndarray
    lengths: np.ndarray

    @property
    def total_steps(self) -> np.ndarray:
        """Cumulative time steps at the end of each episode (the x-axis of Example 6.5)."""
        return np.cumsum(self.lengths)


# --------------------------------------------------------------------------------------------
# Targets and single steps (graded separately in the exercises)
# --------------------------------------------------------------------------------------------


def _is_scalar(*xs: Any) -> bool:
    return all(np.ndim(x) == 0 for x in xs)


def sarsa_target(
    r: ArrayLike, q_next_sa: ArrayLike, gamma: float, terminated: ArrayLike
) -> float | np.ndarray:
    r"""SARSA target :math:`R_{t+1} + \gamma\, Q(S_{t+1}, A_{t+1})`, or :math:`R_{t+1}` at the end.

    Sutton & Barto (2018), *Reinforcement Learning: An Introduction*, 2nd ed., §6.4, eq. 6.7.
    Only termination stops the bootstrap; a truncated step still uses
    :math:`Q(S_{t+1}, A_{t+1})`.

    Parameters
    ----------
    r : float or array_like
        Reward(s) :math:`R_{t+1}`.
    q_next_sa : float or array_like
        :math:`Q(S_{t+1}, A_{t+1})`, ignored where terminated.
    gamma : float
    terminated : bool or array_like of bool

    Returns
    -------
    float or numpy.ndarray
    """
    if _is_scalar(r, q_next_sa, terminated):
        return float(r) if terminated else float(r + gamma * q_next_sa)
    r = np.asarray(r, dtype=float)
    return np.where(terminated, r, r + gamma * np.asarray(q_next_sa, dtype=float))


def q_learning_target(
    r: ArrayLike, q_next: ArrayLike, gamma: float, terminated: ArrayLike
) -> float | np.ndarray:
    r"""Q-learning target :math:`R_{t+1} + \gamma \max_a Q(S_{t+1}, a)`, or :math:`R_{t+1}`.

    Sutton & Barto (2018), *Reinforcement Learning: An Introduction*, 2nd ed., §6.5, eq. 6.8.

    Parameters
    ----------
    r : float or array_like, shape (...)
    q_next : array_like, shape (A,) or (..., A)
        Action values of the next state(s).
    gamma : float
    terminated : bool or array_like of bool, shape (...)

    Returns
    -------
    float or numpy.ndarray, shape (...)
    """
    q_next = np.asarray(q_next, dtype=float)
    return sarsa_target(r, q_next.max(axis=-1), gamma, terminated)


def expected_sarsa_target(
    r: ArrayLike, q_next: ArrayLike, probs_next: ArrayLike, gamma: float, terminated: ArrayLike
) -> float | np.ndarray:
    r"""Expected SARSA target :math:`R_{t+1} + \gamma \sum_a \pi(a \mid S_{t+1}) Q(S_{t+1}, a)`.

    Sutton & Barto (2018), *Reinforcement Learning: An Introduction*, 2nd ed., §6.6, eq. 6.9.
    With a greedy :math:`\pi` this is the Q-learning target.

    Parameters
    ----------
    r : float or array_like, shape (...)
    q_next, probs_next : array_like, shape (A,) or (..., A)
        Action values and target-policy probabilities of the next state(s).
    gamma : float
    terminated : bool or array_like of bool, shape (...)

    Returns
    -------
    float or numpy.ndarray, shape (...)
    """
    expected = np.sum(np.asarray(probs_next, float) * np.asarray(q_next, float), axis=-1)
    return sarsa_target(r, expected, gamma, terminated)


def sarsa_lambda_step(
    Q: np.ndarray,
    e: np.ndarray,
    s: int,
    a: int,
    r: float,
    s_next: int,
    a_next: int,
    terminated: bool,
    *,
    alpha: float,
    gamma: float,
    lam: float,
    trace: str = "accumulating",
) -> float:
    r"""One step of tabular SARSA(λ), updating ``Q`` and the traces ``e`` in place.

    .. math::

        \delta &= R_{t+1} + \gamma Q(S_{t+1}, A_{t+1}) - Q(S_t, A_t), \\
        e(S_t, A_t) &\leftarrow e(S_t, A_t) + 1 \quad(\text{replacing: } \leftarrow 1), \\
        Q &\leftarrow Q + \alpha\,\delta\, e, \qquad e \leftarrow \gamma\lambda\, e

    (Sutton & Barto (2018), *Reinforcement Learning: An Introduction*, 2nd ed., §12.7,
    eqs. 12.5 and 12.7 with action values).

    Parameters
    ----------
    Q, e : numpy.ndarray, shape (n_states, n_actions)
        Action values and eligibility traces, both modified in place.
    s, a, r, s_next, a_next, terminated
        The transition :math:`S_t, A_t, R_{t+1}, S_{t+1}, A_{t+1}`.
    alpha, gamma, lam : float
    trace : {"accumulating", "replacing"}

    Returns
    -------
    float
        The TD error :math:`\delta`.
    """
    delta = sarsa_target(r, Q[s_next, a_next], gamma, terminated) - Q[s, a]
    _bump(e, s, a, trace)
    Q += (alpha * delta) * e
    e *= gamma * lam
    return float(delta)


def watkins_q_lambda_step(
    Q: np.ndarray,
    e: np.ndarray,
    s: int,
    a: int,
    r: float,
    s_next: int,
    a_next: int,
    terminated: bool,
    *,
    alpha: float,
    gamma: float,
    lam: float,
    trace: str = "accumulating",
) -> float:
    r"""One step of Watkins's Q(λ): traces are cut when the next action is not greedy.

    .. math::

        \delta &= R_{t+1} + \gamma \max_a Q(S_{t+1}, a) - Q(S_t, A_t), \\
        e(S_t, A_t) &\leftarrow e(S_t, A_t) + 1, \qquad Q \leftarrow Q + \alpha\,\delta\, e,\\
        e &\leftarrow \begin{cases}\gamma\lambda\, e & A_{t+1} \text{ greedy in } S_{t+1}
             \text{ (ties count as greedy)}\\ 0 & \text{otherwise}\end{cases}

    The λ-return of an off-policy greedy target stops at the first exploratory action, so
    credit must not flow back past it (Sutton & Barto (2018), *Reinforcement Learning: An
    Introduction*, 2nd ed., §12.10; Watkins 1989).

    Parameters
    ----------
    Q, e : numpy.ndarray, shape (n_states, n_actions)
        Action values and eligibility traces, both modified in place.
    s, a, r, s_next, a_next, terminated
        The transition; ``a_next`` is the behaviour's next action.
    alpha, gamma, lam : float
    trace : {"accumulating", "replacing"}

    Returns
    -------
    float
        The TD error :math:`\delta`.
    """
    q_next = Q[s_next]
    greedy = bool(q_next[a_next] == q_next.max())
    delta = q_learning_target(r, q_next, gamma, terminated) - Q[s, a]
    _bump(e, s, a, trace)
    Q += (alpha * delta) * e
    if greedy:
        e *= gamma * lam
    else:
        e[...] = 0.0
    return float(delta)


def _bump(e: np.ndarray, s: int, a: int, trace: str) -> None:
    if trace == "accumulating":
        e[s, a] += 1.0
    elif trace == "replacing":
        e[s, a] = 1.0
    else:
        raise ValueError(f"trace must be 'accumulating' or 'replacing', got {trace!r}")


# --------------------------------------------------------------------------------------------
# Environment plumbing
# --------------------------------------------------------------------------------------------


class _Stepper:
    """Reset and step an environment with integer states, as fast as its interface allows."""

    def __init__(
        self, env: gymnasium.Env, *, fast: bool, max_steps: int | None, rng: np.random.Generator
    ) -> None:
        obs_space, act_space = env.observation_space, env.action_space
        if not isinstance(obs_space, gymnasium.spaces.Discrete) or not isinstance(
            act_space, gymnasium.spaces.Discrete
        ):
            raise TypeError(
                "tabular control needs Discrete observation and action spaces, got "
                f"{obs_space} and {act_space}"
            )
        self.n_states, self.n_actions = int(obs_space.n), int(act_space.n)
        self.offset = int(obs_space.start)
        self.env = env
        self.fast = fast
        self.rng = rng
        self.P = getattr(env.unwrapped, "P", None) if fast else None
        spec_limit = env.spec.max_episode_steps if env.spec is not None else None
        self.max_steps = max_steps if max_steps is not None else spec_limit
        self.s = 0
        self._seeded = False

    def reset(self, seed: int | None) -> int:
        target = self.env.unwrapped if self.fast else self.env
        if not self._seeded:
            obs, _ = target.reset(seed=seed)
            self._seeded = True
        else:
            obs, _ = target.reset()
        self.s = int(obs) - self.offset
        return self.s

    def step(self, a: int) -> tuple[int, float, bool, bool]:
        if self.P is not None:
            transitions = self.P[self.s + self.offset][a]
            if len(transitions) == 1:
                _, s2, r, term = transitions[0]
            else:
                probs = np.fromiter((t[0] for t in transitions), float, len(transitions))
                i = int(np.searchsorted(np.cumsum(probs), self.rng.random() * probs.sum()))
                _, s2, r, term = transitions[min(i, len(transitions) - 1)]
            trunc = False
        else:
            target = self.env.unwrapped if self.fast else self.env
            s2, r, term, trunc, _ = target.step(a + int(self.env.action_space.start))
        self.s = int(s2) - self.offset
        return self.s, float(r), bool(term), bool(trunc)


def _behaviour(
    n_actions: int, epsilon: float, temperature: float | None, rng: np.random.Generator
) -> tuple[Callable[[np.ndarray], int], Callable[[np.ndarray], np.ndarray]]:
    """The behaviour policy as (sample action from q-row, probabilities of a q-row)."""
    if temperature is not None:
        return (
            lambda q: softmax_action(q, temperature, rng),
            lambda q: softmax_probs(q, temperature),
        )
    if not 0.0 <= epsilon <= 1.0:
        raise ValueError(f"epsilon must be in [0, 1], got {epsilon}")

    def select(q: np.ndarray) -> int:
        # Same distribution as policies.epsilon_greedy, without its per-call checks.
        if epsilon > 0.0 and rng.random() < epsilon:
            return int(rng.integers(n_actions))
        return greedy_action(q, rng)

    return select, lambda q: epsilon_greedy_probs(q, epsilon)


def _train(
    kind: str,
    env: gymnasium.Env,
    n_episodes: int,
    *,
    alpha: float,
    gamma: float,
    epsilon: float,
    temperature: float | None,
    lam: float = 0.0,
    trace: str = "accumulating",
    q_init: float | np.ndarray = 0.0,
    max_steps: int | None,
    fast: bool,
    seed: SeedLike,
) -> tuple[np.ndarray, EpisodeStats]:
    if trace not in ("accumulating", "replacing"):
        raise ValueError(f"trace must be 'accumulating' or 'replacing', got {trace!r}")
    rng = as_generator(seed)
    env_seed = int(rng.integers(2**31))
    stepper = _Stepper(env, fast=fast, max_steps=max_steps, rng=rng)
    shape = (stepper.n_states, stepper.n_actions)
    # An array continues from earlier learning; it is copied, never changed in place.
    Q = np.array(np.broadcast_to(np.asarray(q_init, dtype=float), shape))
    e = np.zeros_like(Q) if kind in ("sarsa_lambda", "q_lambda") else None
    select, probs = _behaviour(stepper.n_actions, epsilon, temperature, rng)
    step_fn = sarsa_lambda_step if kind == "sarsa_lambda" else watkins_q_lambda_step
    trace_step = partial(step_fn, alpha=alpha, gamma=gamma, lam=lam, trace=trace)
    returns = np.zeros(n_episodes)
    lengths = np.zeros(n_episodes, dtype=int)
    limit = stepper.max_steps

    for episode in range(n_episodes):
        s = stepper.reset(env_seed if episode == 0 else None)
        a = select(Q[s])
        if e is not None:
            e[...] = 0.0
        total, t = 0.0, 0
        while True:
            s2, r, terminated, truncated = stepper.step(a)
            t += 1
            total += r
            truncated = truncated or (limit is not None and t >= limit)
            # The next action is needed to bootstrap (SARSA) or to act, not after termination.
            a2 = select(Q[s2]) if not terminated else 0
            if kind == "sarsa":
                Q[s, a] += alpha * (sarsa_target(r, Q[s2, a2], gamma, terminated) - Q[s, a])
            elif kind == "q_learning":
                Q[s, a] += alpha * (q_learning_target(r, Q[s2], gamma, terminated) - Q[s, a])
            elif kind == "expected_sarsa":
                target = expected_sarsa_target(r, Q[s2], probs(Q[s2]), gamma, terminated)
                Q[s, a] += alpha * (target - Q[s, a])
            else:
                trace_step(Q, e, s, a, r, s2, a2, terminated)
            if terminated or truncated:
                break
            s, a = s2, a2
        returns[episode], lengths[episode] = total, t
    return Q, EpisodeStats(returns=returns, lengths=lengths)


_COMMON_PARAMS = r"""
    Parameters
    ----------
    env : gymnasium.Env
        Discrete observation and action spaces.
    n_episodes : int
    alpha : float
        Step size.
    gamma : float
        Discount factor.
    epsilon : float
        Exploration probability of the ε-greedy behaviour (random tie-breaking).
    temperature : float, optional
        If given, act with softmax (Boltzmann) probabilities at this temperature instead.
    q_init : float or array_like, shape (S, A)
        Initial action values: a number (optimism encourages exploration) or a table to
        continue learning from (copied, not modified).
    max_steps : int, optional
        Truncate episodes after this many steps; default ``env.spec.max_episode_steps``.
    fast : bool
        Step ``env.unwrapped`` (its ``P`` table when present); see the module docstring.
    seed : int, numpy.random.Generator or None
        Seeds the behaviour, the stochastic transitions and the environment's first reset.

    Returns
    -------
    Q : numpy.ndarray, shape (n_states, n_actions)
    stats : EpisodeStats
"""


def sarsa(
    env: gymnasium.Env,
    n_episodes: int,
    *,
    alpha: float = 0.5,
    gamma: float = 1.0,
    epsilon: float = 0.1,
    temperature: float | None = None,
    q_init: float | np.ndarray = 0.0,
    max_steps: int | None = None,
    fast: bool = True,
    seed: SeedLike = None,
) -> tuple[np.ndarray, EpisodeStats]:
    return _train(
        "sarsa",
        env,
        n_episodes,
        alpha=alpha,
        gamma=gamma,
        epsilon=epsilon,
        temperature=temperature,
        q_init=q_init,
        max_steps=max_steps,
        fast=fast,
        seed=seed,
    )


sarsa.__doc__ = (
    r"""SARSA, on-policy TD control.

    .. math::

        Q(S_t, A_t) \leftarrow Q(S_t, A_t)
            + \alpha\bigl[R_{t+1} + \gamma Q(S_{t+1}, A_{t+1}) - Q(S_t, A_t)\bigr]

    with :math:`A_{t+1}` drawn from the same ε-greedy policy that acts (Sutton & Barto (2018),
    *Reinforcement Learning: An Introduction*, 2nd ed., §6.4, eq. 6.7; Example 6.5 and
    Example 6.6).
"""
    + _COMMON_PARAMS
)


def q_learning(
    env: gymnasium.Env,
    n_episodes: int,
    *,
    alpha: float = 0.5,
    gamma: float = 1.0,
    epsilon: float = 0.1,
    temperature: float | None = None,
    q_init: float | np.ndarray = 0.0,
    max_steps: int | None = None,
    fast: bool = True,
    seed: SeedLike = None,
) -> tuple[np.ndarray, EpisodeStats]:
    return _train(
        "q_learning",
        env,
        n_episodes,
        alpha=alpha,
        gamma=gamma,
        epsilon=epsilon,
        temperature=temperature,
        q_init=q_init,
        max_steps=max_steps,
        fast=fast,
        seed=seed,
    )


q_learning.__doc__ = (
    r"""Q-learning, off-policy TD control.

    .. math::

        Q(S_t, A_t) \leftarrow Q(S_t, A_t)
            + \alpha\bigl[R_{t+1} + \gamma \max_a Q(S_{t+1}, a) - Q(S_t, A_t)\bigr]

    (Sutton & Barto (2018), *Reinforcement Learning: An Introduction*, 2nd ed., §6.5,
    eq. 6.8). On the cliff (Example 6.6) it learns the optimal path along the edge but, acting
    ε-greedily, falls off more often than SARSA.
"""
    + _COMMON_PARAMS
)


def expected_sarsa(
    env: gymnasium.Env,
    n_episodes: int,
    *,
    alpha: float = 0.5,
    gamma: float = 1.0,
    epsilon: float = 0.1,
    temperature: float | None = None,
    q_init: float | np.ndarray = 0.0,
    max_steps: int | None = None,
    fast: bool = True,
    seed: SeedLike = None,
) -> tuple[np.ndarray, EpisodeStats]:
    return _train(
        "expected_sarsa",
        env,
        n_episodes,
        alpha=alpha,
        gamma=gamma,
        epsilon=epsilon,
        temperature=temperature,
        q_init=q_init,
        max_steps=max_steps,
        fast=fast,
        seed=seed,
    )


expected_sarsa.__doc__ = (
    r"""Expected SARSA (on-policy: the target policy is the ε-greedy or softmax behaviour).

    .. math::

        Q(S_t, A_t) \leftarrow Q(S_t, A_t) + \alpha\Bigl[R_{t+1}
            + \gamma \sum_a \pi(a \mid S_{t+1}) Q(S_{t+1}, a) - Q(S_t, A_t)\Bigr]

    (Sutton & Barto (2018), *Reinforcement Learning: An Introduction*, 2nd ed., §6.6,
    eq. 6.9; Figure 6.3). Removing the variance of :math:`A_{t+1}` lets it use large α.
"""
    + _COMMON_PARAMS
)


_LAMBDA_PARAMS = _COMMON_PARAMS.replace(
    "    q_init : float or array_like",
    "    lam : float\n        Trace decay λ in [0, 1].\n"
    '    trace : {"accumulating", "replacing"}\n    q_init : float or array_like',
)


def sarsa_lambda(
    env: gymnasium.Env,
    n_episodes: int,
    *,
    alpha: float = 0.5,
    gamma: float = 1.0,
    lam: float = 0.9,
    epsilon: float = 0.1,
    temperature: float | None = None,
    trace: str = "accumulating",
    q_init: float | np.ndarray = 0.0,
    max_steps: int | None = None,
    fast: bool = True,
    seed: SeedLike = None,
) -> tuple[np.ndarray, EpisodeStats]:
    return _train(
        "sarsa_lambda",
        env,
        n_episodes,
        alpha=alpha,
        gamma=gamma,
        epsilon=epsilon,
        temperature=temperature,
        lam=lam,
        trace=trace,
        q_init=q_init,
        max_steps=max_steps,
        fast=fast,
        seed=seed,
    )


sarsa_lambda.__doc__ = (
    r"""SARSA(λ) with eligibility traces over state–action pairs (tabular).

    Each step applies :func:`sarsa_lambda_step`; traces start at 0 in every episode. One
    reward updates every recently visited pair, so the first successful episode already
    teaches a whole path (Sutton & Barto (2018), *Reinforcement Learning: An Introduction*,
    2nd ed., §12.7, Example 12.1).
"""
    + _LAMBDA_PARAMS
)


def watkins_q_lambda(
    env: gymnasium.Env,
    n_episodes: int,
    *,
    alpha: float = 0.5,
    gamma: float = 1.0,
    lam: float = 0.9,
    epsilon: float = 0.1,
    temperature: float | None = None,
    trace: str = "accumulating",
    q_init: float | np.ndarray = 0.0,
    max_steps: int | None = None,
    fast: bool = True,
    seed: SeedLike = None,
) -> tuple[np.ndarray, EpisodeStats]:
    return _train(
        "q_lambda",
        env,
        n_episodes,
        alpha=alpha,
        gamma=gamma,
        epsilon=epsilon,
        temperature=temperature,
        lam=lam,
        trace=trace,
        q_init=q_init,
        max_steps=max_steps,
        fast=fast,
        seed=seed,
    )


watkins_q_lambda.__doc__ = (
    r"""Watkins's Q(λ): Q-learning with traces that are cut after every exploratory action.

    Each step applies :func:`watkins_q_lambda_step` (Sutton & Barto (2018), *Reinforcement
    Learning: An Introduction*, 2nd ed., §12.10; Watkins 1989).
"""
    + _LAMBDA_PARAMS
)


def greedy_path(
    env: gymnasium.Env,
    Q: ArrayLike,
    *,
    max_steps: int = 1000,
    fast: bool = True,
    seed: SeedLike = None,
) -> tuple[np.ndarray, float]:
    r"""Follow the greedy policy :math:`\operatorname{argmax}_a Q(s, a)` for one episode.

    Ties go to the lowest action index, so the path is reproducible. Used to draw and score
    the paths learned on the cliff (Sutton & Barto (2018), *Reinforcement Learning: An
    Introduction*, 2nd ed., Example 6.6).

    Parameters
    ----------
    env : gymnasium.Env
        Discrete spaces.
    Q : array_like, shape (n_states, n_actions)
    max_steps : int
        Stop (truncate) after this many steps; a greedy policy can loop forever.
    fast : bool
        As for the learners.
    seed : int, numpy.random.Generator or None
        For the reset and for stochastic transitions.

    Returns
    -------
    states : numpy.ndarray of int
        :math:`S_0, \dots, S_T`.
    total_reward : float
        Undiscounted return.
    """
    Q = np.asarray(Q, dtype=float)
    rng = as_generator(seed)
    stepper = _Stepper(env, fast=fast, max_steps=max_steps, rng=rng)
    s = stepper.reset(int(rng.integers(2**31)))
    states, total = [s], 0.0
    for _ in range(max_steps):
        s, r, terminated, truncated = stepper.step(int(np.argmax(Q[s])))
        states.append(s)
        total += r
        if terminated or truncated:
            break
    return np.asarray(states), total
