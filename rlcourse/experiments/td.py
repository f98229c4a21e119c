r"""Experiments of the chapter on Monte Carlo and temporal-difference prediction.

Each a thin layer over :mod:`rlcourse.prediction`:

- :func:`td_walk_snapshots`: TD(0) values on the 5-state random walk after a few episodes
  (Example 6.2, left);
- :func:`lambda_study`: the 19-state random-walk error of the offline λ-return algorithm and of
  online TD(λ) with accumulating and replacing traces, for every λ and α of Figures 12.3 and
  12.6, computed once and cached for the λ slider;
- :func:`trace_lifetime` and :func:`trace_weights`: how long an eligibility trace lasts;
- :func:`room_episodes`, :func:`room_snapshots`, :func:`room_true_values`: how TD(0), TD(λ)
  and Monte Carlo spread a single goal reward through an open room;
- :func:`critic_regression`: Monte Carlo and TD as two regression problems for the critic.

References
----------
Sutton & Barto (2018), *Reinforcement Learning: An Introduction*, 2nd ed., §5.1, §6.1–§6.3
(Example 6.2, Figure 6.2), §7.1 (Figure 7.2), §12.1–§12.2 (Figures 12.3 and 12.6).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from functools import lru_cache
from typing import Any

import numpy as np

from rlcourse.envs.gridworld import GridWorld
from rlcourse.experiments.mdp import discount_weights, effective_horizon
from rlcourse.mdp import TabularMDP
from rlcourse.planning import solve_linear, uniform_policy
from rlcourse.prediction import mc_prediction, td0_prediction, td_lambda
from rlcourse.random_walk_experiments import lambda_experiment, random_walk_episodes
from rlcourse.rollout import Episode, returns_to_go, run_episode
from rlcourse.utils import SeedLike, as_generator

__all__ = [
    "LAMBDAS",
    "LAMBDA_ALPHAS",
    "LAMBDA_PANELS",
    "CriticFits",
    "LambdaStudy",
    "critic_regression",
    "lambda_study",
    "room_episodes",
    "room_snapshots",
    "room_true_values",
    "td_walk_snapshots",
    "trace_lifetime",
    "trace_weights",
]

#: The λ values of Figures 12.3 and 12.6 (and of the λ slider).
LAMBDAS: tuple[float, ...] = (0.0, 0.4, 0.8, 0.9, 0.95, 0.975, 0.99, 1.0)
#: Step sizes of the λ study: dense near 0, where the large-λ methods do best.
LAMBDA_ALPHAS: np.ndarray = np.array(
    [0.0, 0.01, 0.02, 0.03, 0.04, 0.05, 0.075, 0.1, 0.15, 0.2, 0.25, 0.3, 0.35, 0.4, 0.5, 0.6,
     0.7, 0.8, 0.9, 1.0]
)  # fmt: skip
#: The three panels of the λ slider: method name of
#: :func:`rlcourse.random_walk_experiments.lambda_experiment` and its title.
LAMBDA_PANELS: tuple[tuple[str, str], ...] = (
    ("offline_lambda_return", "offline λ-return (Fig. 12.3)"),
    ("accumulating", "TD(λ), accumulating traces (Fig. 12.6)"),
    ("replacing", "TD(λ), replacing traces"),
)


# --------------------------------------------------------------------------------------------
# The 5-state random walk (Example 6.2)
# --------------------------------------------------------------------------------------------


def td_walk_snapshots(
    checkpoints: Sequence[int] = (0, 1, 10, 100),
    *,
    alpha: float = 0.1,
    initial_value: float = 0.5,
    seed: SeedLike = 0,
) -> dict[int, np.ndarray]:
    r"""TD(0) estimates on the 5-state random walk after each of ``checkpoints`` episodes.

    One run of :func:`rlcourse.prediction.td0_prediction` through seeded episodes, with V of
    the non-terminal states A..E initialised to 0.5 (Sutton & Barto (2018), *Reinforcement
    Learning: An Introduction*, 2nd ed., Example 6.2, left panel: 0, 1, 10 and 100 episodes,
    α = 0.1).

    Parameters
    ----------
    checkpoints : sequence of int
        Increasing episode counts.
    alpha, initial_value : float
    seed : int, numpy.random.Generator or None

    Returns
    -------
    dict
        Episode count -> values of A..E, shape (5,).
    """
    checkpoints = [int(k) for k in checkpoints]
    if checkpoints != sorted(checkpoints) or (checkpoints and checkpoints[0] < 0):
        raise ValueError(f"checkpoints must be increasing and non-negative, got {checkpoints}")
    episodes = random_walk_episodes(max(checkpoints, default=0), n_states=5, seed=seed)
    V = np.zeros(7)
    V[1:-1] = initial_value
    out, done = {}, 0
    for k in checkpoints:
        # Carrying V over reproduces one uninterrupted TD(0) run.
        V = td0_prediction(episodes[done:k], 7, alpha=alpha, initial_value=V)
        done = k
        out[k] = V[1:-1].copy()
    return out


# --------------------------------------------------------------------------------------------
# The 19-state random walk and eligibility traces
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class LambdaStudy:
    """Errors of the λ methods on the 19-state walk, for every λ and α.

    Attributes
    ----------
    lambdas : tuple of float
    alphas : numpy.ndarray, shape (n_alpha,)
    errors : dict
        Method name of :data:`LAMBDA_PANELS` -> errors of shape (len(lambdas), n_alpha),
        read-only, ``nan`` where a run diverged: the RMS error over the 19 states averaged over
        the first 10 episodes and over the runs.
    """

    lambdas: tuple[float, ...]
    alphas: np.ndarray
    errors: dict[str, np.ndarray]

    def best(self, method: str, lam: float) -> tuple[float, float]:
        """The best step size of ``method`` at ``lam`` and its error, ``(alpha, error)``."""
        row = self.errors[method][self.index(lam)]
        if not np.isfinite(row).any():
            return float("nan"), float("nan")
        j = int(np.nanargmin(row))
        return float(self.alphas[j]), float(row[j])

    def index(self, lam: float) -> int:
        """Position of ``lam`` in :attr:`lambdas`; ValueError if it is not there."""
        matches = [i for i, v in enumerate(self.lambdas) if np.isclose(v, lam)]
        if not matches:
            raise ValueError(f"lam must be one of {self.lambdas}, got {lam}")
        return matches[0]


@lru_cache(maxsize=4)
def lambda_study(n_runs: int = 100, seed: int = 0) -> LambdaStudy:
    r"""Errors of the λ methods on the 19-state walk for every λ in :data:`LAMBDAS`.

    Calls :func:`rlcourse.random_walk_experiments.lambda_experiment` for each method of
    :data:`LAMBDA_PANELS` with the step sizes :data:`LAMBDA_ALPHAS` (Sutton & Barto (2018),
    Figures 12.3 and 12.6: the RMS error over the 19 states, averaged over the first 10
    episodes and over ``n_runs`` runs). Every method, λ and α sees the same episodes. Cached:
    the λ slider only draws.

    Parameters
    ----------
    n_runs : int
    seed : int

    Returns
    -------
    LambdaStudy
    """
    errors = {}
    for method, _ in LAMBDA_PANELS:
        e = lambda_experiment(LAMBDAS, LAMBDA_ALPHAS, method=method, n_runs=n_runs, seed=seed)
        e.setflags(write=False)
        errors[method] = e
    return LambdaStudy(lambdas=LAMBDAS, alphas=LAMBDA_ALPHAS, errors=errors)


def trace_weights(gamma: float, lam: float, n: int) -> np.ndarray:
    r"""Weight :math:`(\gamma\lambda)^k` of a visit :math:`k = 0, \dots, n-1` steps ago.

    An accumulating or replacing trace of a state visited once decays by :math:`\gamma\lambda`
    per step (Sutton & Barto (2018), §12.2, eq. 12.5), so a TD error :math:`k` steps later
    reaches that state with this weight.

    Parameters
    ----------
    gamma, lam : float
    n : int

    Returns
    -------
    numpy.ndarray, shape (n,)
    """
    return discount_weights(float(gamma) * float(lam), n)


def trace_lifetime(gamma: float, lam: float) -> float:
    r"""How many steps an eligibility trace lasts: :math:`1/(1-\gamma\lambda)`.

    A visit's trace decays by :math:`\gamma\lambda` per step (Sutton & Barto (2018), §12.2),
    so the weights it gives to the TD errors that follow sum to
    :math:`\sum_{k \ge 0} (\gamma\lambda)^k = 1/(1-\gamma\lambda)`: the trace credits a
    visit as much as that many undecayed steps would, and a trace that survived each step with
    probability :math:`\gamma\lambda` would live that long on average. ``inf`` when
    :math:`\gamma\lambda = 1` (Monte Carlo: the trace never decays).

    Parameters
    ----------
    gamma, lam : float

    Returns
    -------
    float
    """
    # The same sum as the effective horizon of a discount, with γλ in place of γ.
    return float(effective_horizon(float(gamma) * float(lam)))


# --------------------------------------------------------------------------------------------
# Spreading a goal reward through an open room
# --------------------------------------------------------------------------------------------


def room_true_values(n: int = 8, gamma: float = 0.95) -> np.ndarray:
    r""":math:`v_\pi` of the equiprobable random policy in ``GridWorld.open_room(n)``.

    Solved exactly with :func:`rlcourse.planning.solve_linear`; the goal (terminal) is 0.

    Parameters
    ----------
    n : int
    gamma : float
        Discount in [0, 1); with γ = 1 every state would be worth 1 (the walk always ends).

    Returns
    -------
    numpy.ndarray, shape (n * n,)
    """
    env = GridWorld.open_room(n)
    mdp = TabularMDP.from_env(env, gamma=gamma)
    return solve_linear(mdp, uniform_policy(mdp.n_states, mdp.n_actions))


def room_episodes(n: int = 8, n_episodes: int = 50, *, seed: SeedLike = 0) -> list[Episode]:
    """Episodes of the equiprobable random policy in ``GridWorld.open_room(n)``.

    Each episode starts in a uniformly random non-goal cell and ends at the goal (bottom
    right); every learner in :func:`room_snapshots` is fed the same episodes.

    Parameters
    ----------
    n, n_episodes : int
    seed : int, numpy.random.Generator or None

    Returns
    -------
    list of rlcourse.rollout.Episode
    """
    env = GridWorld.open_room(n)
    policy = uniform_policy(env.n_states, 4)
    rng = as_generator(seed)
    return [run_episode(env, policy, seed=int(rng.integers(2**31))) for _ in range(n_episodes)]


def room_snapshots(
    episodes: Sequence[Any],
    n_states: int,
    checkpoints: Sequence[int] = (1, 2, 5, 10, 50),
    *,
    gamma: float = 0.95,
    alpha: float = 0.3,
    lam: float = 0.9,
) -> dict[str, np.ndarray]:
    r"""Values learned from the first k episodes, for each k in ``checkpoints``, by four methods.

    TD(0) and TD(λ) (replacing traces) with constant step size α, both starting from V = 0;
    first-visit and every-visit Monte Carlo with sample averages (unvisited states stay 0).
    Sutton & Barto (2018), *Reinforcement Learning: An Introduction*, 2nd ed., §5.1, §6.1,
    §12.2.

    Parameters
    ----------
    episodes : sequence of episodes
    n_states : int
    checkpoints : sequence of int
        Increasing episode counts, at most ``len(episodes)``.
    gamma, alpha, lam : float

    Returns
    -------
    dict
        Method label -> values, shape (len(checkpoints), n_states).
    """
    checkpoints = [int(k) for k in checkpoints]
    if checkpoints != sorted(checkpoints) or checkpoints[-1] > len(episodes):
        raise ValueError(f"checkpoints must increase up to {len(episodes)}, got {checkpoints}")
    out: dict[str, list[np.ndarray]] = {
        "TD(0)": [],
        f"TD(λ={lam:g})": [],
        "first-visit MC": [],
        "every-visit MC": [],
    }
    v_td = np.zeros(n_states)
    v_lam = np.zeros(n_states)
    done = 0
    for k in checkpoints:
        new = episodes[done:k]
        # TD runs are continued from the last checkpoint: the same as one run through k.
        v_td = td0_prediction(new, n_states, alpha=alpha, gamma=gamma, initial_value=v_td)
        v_lam = td_lambda(
            new, n_states, lam=lam, alpha=alpha, gamma=gamma, trace="replacing",
            initial_value=v_lam,
        )  # fmt: skip
        done = k
        out["TD(0)"].append(v_td.copy())
        out[f"TD(λ={lam:g})"].append(v_lam.copy())
        for label, first in (("first-visit MC", True), ("every-visit MC", False)):
            V = mc_prediction(episodes[:k], n_states, gamma=gamma, first_visit=first)
            out[label].append(V)
    return {label: np.array(rows) for label, rows in out.items()}


# --------------------------------------------------------------------------------------------
# The critic as regression
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class CriticFits:
    r"""Least-squares values of the two regression views of the critic.

    Attributes
    ----------
    mc : numpy.ndarray, shape (S,)
        The fit of :math:`V(S_t)` to the returns :math:`G_t`.
    td : numpy.ndarray, shape (S,)
        The fit of :math:`V(S_t) - \gamma V(S_{t+1})` to the rewards :math:`R_{t+1}`.
    n_pairs : int
        Number of regression examples (time steps) in the data.
    """

    mc: np.ndarray
    td: np.ndarray
    n_pairs: int


def critic_regression(
    episodes: Sequence[tuple[np.ndarray, np.ndarray]], n_states: int, *, gamma: float = 1.0
) -> CriticFits:
    r"""Monte Carlo and TD as two regression problems for a table of state values.

    Monte Carlo regresses the value of each visited state on the return that followed it, and
    TD regresses the *difference* of successive values on the reward between them (Hung-yi
    Lee's lectures put MC and TD this way; Sutton & Barto (2018), §6.3 and §9.2):

    .. math::

        V_{\text{MC}} = \arg\min_V \sum_t \bigl(V(S_t) - G_t\bigr)^2, \qquad
        V_{\text{TD}} = \arg\min_V \sum_t \bigl(V(S_t) - \gamma V(S_{t+1}) - R_{t+1}\bigr)^2,

    with :math:`V(\text{terminal}) = 0`. Both are ordinary least squares, solved with
    :func:`numpy.linalg.lstsq` (minimum-norm for states the data never visit). The first is
    batch MC's answer; the second minimises the squared TD error, which equals batch TD(0)'s
    fixed point when every state's successor is deterministic in the data, and differs from it
    otherwise (Sutton & Barto, §11.5: TD's semi-gradient does not minimise this error).

    Parameters
    ----------
    episodes : sequence of (states, rewards)
        ``states`` of length T + 1 (the last one terminal), ``rewards`` of length T.
    n_states : int
    gamma : float

    Returns
    -------
    CriticFits
    """
    mc_rows, mc_targets, td_rows, td_targets = [], [], [], []
    eye = np.eye(n_states)
    for states, rewards in episodes:
        states = np.asarray(states, dtype=int)
        rewards = np.asarray(rewards, dtype=float)
        for t, g in enumerate(returns_to_go(rewards, gamma)):
            mc_rows.append(eye[states[t]])
            mc_targets.append(g)
            nxt = eye[states[t + 1]] if t + 1 < len(rewards) else np.zeros(n_states)
            td_rows.append(eye[states[t]] - gamma * nxt)
            td_targets.append(rewards[t])
    mc = np.linalg.lstsq(np.array(mc_rows), np.array(mc_targets), rcond=None)[0]
    td = np.linalg.lstsq(np.array(td_rows), np.array(td_targets), rcond=None)[0]
    return CriticFits(mc=mc, td=td, n_pairs=len(mc_targets))
