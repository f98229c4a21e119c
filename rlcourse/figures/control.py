r"""Figures for the chapter on TD control: SARSA, Q-learning, Expected SARSA and their traces.

Experiments the chapter shows, each a thin layer over :mod:`rlcourse.control`:

- :func:`cliff_study` and the ε slider :func:`cliff_figure`: online return and learned greedy
  paths on gymnasium's ``CliffWalking-v1`` (Example 6.6) for several ε, cached per run;
- :func:`windy_runs` and :func:`plot_windy`: SARSA on the windy gridworld (Example 6.5);
- :func:`trace_speedup` and :func:`plot_first_episode`: what SARSA(λ) and Watkins's Q(λ)
  learn from one episode, and how much sooner they find the goal of an open room;
- :func:`greedy_vs_optimal`: Q-learning's greedy policy against value iteration's optimum on
  FrozenLake and Taxi.

References
----------
Sutton & Barto (2018), *Reinforcement Learning: An Introduction*, 2nd ed., §6.4–§6.6
(Examples 6.5 and 6.6, Figure 6.4), §7.2 (Figure 7.4), §12.7 and §12.10.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from functools import lru_cache
from typing import Any

import gymnasium
import matplotlib.pyplot as plt
import numpy as np
from matplotlib.axes import Axes
from matplotlib.colors import PowerNorm
from matplotlib.figure import Figure
from matplotlib.patches import Rectangle
from numpy.typing import ArrayLike

from rlcourse.control import (
    EpisodeStats,
    expected_sarsa,
    greedy_path,
    q_learning,
    sarsa,
    sarsa_lambda,
    watkins_q_lambda,
)
from rlcourse.envs.gridworld import GridWorld
from rlcourse.envs.windy import WindyGridWorld
from rlcourse.mdp import TabularMDP
from rlcourse.planning import greedy_policy, q_from_v, solve_linear, value_iteration
from rlcourse.plotting import plot_learning_curves
from rlcourse.rollout import mc_state_values

__all__ = [
    "CLIFF_EPSILONS",
    "CLIFF_LEARNERS",
    "cliff_figure",
    "cliff_run",
    "cliff_study",
    "first_episode_q",
    "greedy_vs_optimal",
    "plot_cliff_paths",
    "plot_first_episode",
    "plot_windy",
    "trace_speedup",
    "windy_runs",
]

#: The ε values of the cliff slider.
CLIFF_EPSILONS: tuple[float, ...] = (0.0, 0.01, 0.05, 0.1, 0.2, 0.3)
#: Learners of the cliff experiments, by name.
CLIFF_LEARNERS = {"SARSA": sarsa, "Q-learning": q_learning, "Expected SARSA": expected_sarsa}
_CLIFF_SHAPE = (4, 12)
_CLIFF_START, _CLIFF_GOAL = 36, 47
# The order of matplotlib's default cycle, which plot_learning_curves uses.
_COLOURS = {"SARSA": "tab:blue", "Q-learning": "tab:orange", "Expected SARSA": "tab:green"}


# --------------------------------------------------------------------------------------------
# Cliff walking (Example 6.6)
# --------------------------------------------------------------------------------------------


@lru_cache(maxsize=1)
def _cliff_env() -> gymnasium.Env:
    return gymnasium.make("CliffWalking-v1")


@lru_cache(maxsize=256)
def cliff_run(
    method: str, epsilon: float, run: int, *, n_episodes: int = 500, alpha: float = 0.5
) -> tuple[np.ndarray, np.ndarray, float]:
    r"""One seeded run of a learner on ``CliffWalking-v1``, cached.

    Sutton & Barto (2018), *Reinforcement Learning: An Introduction*, 2nd ed., Example 6.6:
    ε-greedy behaviour, α = 0.5, γ = 1, 500 episodes; stepping into the cliff costs −100 and
    sends the agent back to the start without ending the episode.

    Parameters
    ----------
    method : {"SARSA", "Q-learning", "Expected SARSA"}
    epsilon : float
    run : int
        Seed of the run; every method sees the same seed.
    n_episodes : int
    alpha : float

    Returns
    -------
    returns : numpy.ndarray, shape (n_episodes,)
        Online sum of rewards of each episode (read-only).
    path : numpy.ndarray of int
        States visited by the greedy policy of the final Q (at most 100 steps).
    path_return : float
        Return of that greedy path; −100 marks a greedy policy that loops.
    """
    Q, stats = CLIFF_LEARNERS[method](
        _cliff_env(), n_episodes, alpha=alpha, gamma=1.0, epsilon=float(epsilon), seed=run
    )
    path, total = greedy_path(_cliff_env(), Q, max_steps=100)
    returns = stats.returns
    returns.setflags(write=False)
    path.setflags(write=False)
    return returns, path, float(total)


def cliff_study(
    epsilon: float,
    n_runs: int,
    *,
    methods: Sequence[str] = ("SARSA", "Q-learning"),
    n_episodes: int = 500,
    alpha: float = 0.5,
) -> dict[str, dict[str, Any]]:
    """Runs 0..n_runs-1 of each method at one ε (see :func:`cliff_run`).

    Parameters
    ----------
    epsilon : float
    n_runs : int
    methods : sequence of str
    n_episodes : int
    alpha : float

    Returns
    -------
    dict
        Method -> ``{"returns": (n_runs, n_episodes), "paths": list of arrays,
        "path_returns": (n_runs,)}``.
    """
    out = {}
    for method in methods:
        runs = [
            cliff_run(method, float(epsilon), r, n_episodes=n_episodes, alpha=alpha)
            for r in range(n_runs)
        ]
        out[method] = {
            "returns": np.array([r[0] for r in runs]),
            "paths": [r[1] for r in runs],
            "path_returns": np.array([r[2] for r in runs]),
        }
    return out


def plot_cliff_paths(
    paths: Mapping[str, Sequence[ArrayLike]], *, ax: Axes | None = None, title: str | None = None
) -> Axes:
    """Draw the cliff grid and the greedy paths that reach the goal, one colour per method.

    Every run's path is drawn thinly, slightly offset per method so that overlapping paths
    stay visible; paths that do not reach the goal (a looping greedy policy) are counted in
    the legend instead.

    Parameters
    ----------
    paths : mapping of method to a sequence of state arrays
    ax : matplotlib.axes.Axes, optional
    title : str, optional

    Returns
    -------
    matplotlib.axes.Axes
    """
    nrows, ncols = _CLIFF_SHAPE
    if ax is None:
        _, ax = plt.subplots(figsize=(6.0, 2.4), layout="constrained")
    for c in range(1, ncols - 1):
        ax.add_patch(Rectangle((c - 0.5, 2.5), 1, 1, facecolor="0.55", edgecolor="none"))
    ax.text(5.5, 3, "the cliff (−100, back to S)", ha="center", va="center", color="white")
    ax.text(0, 3, "S", ha="center", va="center", fontweight="bold")
    ax.text(ncols - 1, 3, "G", ha="center", va="center", fontweight="bold")
    for k, (method, runs) in enumerate(paths.items()):
        offset = (k - (len(paths) - 1) / 2) * 0.12
        reached = [np.asarray(p) for p in runs if len(p) and int(p[-1]) == _CLIFF_GOAL]
        for p in reached:
            r, c = np.divmod(p, ncols)
            ax.plot(c + offset, r + offset, color=_COLOURS.get(method), lw=1.6, alpha=0.5)
        ax.plot(
            [], [], color=_COLOURS.get(method), lw=2,
            label=f"{method}: {len(reached)}/{len(runs)} reach G",
        )  # fmt: skip
    ax.set_xlim(-0.5, ncols - 0.5)
    ax.set_ylim(nrows - 0.5, -0.5)
    ax.set_xticks(np.arange(-0.5, ncols), minor=True)
    ax.set_yticks(np.arange(-0.5, nrows), minor=True)
    ax.grid(which="minor", color="0.8", lw=0.6)
    ax.tick_params(which="both", length=0, labelbottom=False, labelleft=False)
    ax.set_aspect("equal")
    ax.legend(loc="lower center", bbox_to_anchor=(0.5, 1.0), ncol=2, frameon=False, fontsize=8)
    if title is not None:
        ax.set_title(title, fontsize=10, pad=22)
    return ax


def cliff_figure(
    epsilon: float, *, n_runs: int = 5, n_episodes: int = 500, smooth: int = 10
) -> Figure:
    r"""Slider figure: SARSA against Q-learning on the cliff for one ε.

    Left, the online sum of rewards per episode (mean of ``n_runs`` runs, moving average of
    ``smooth`` episodes; Sutton & Barto, Example 6.6). Middle, the greedy paths learned by each
    run. Right, the mean online return over the second half of the episodes for every ε of
    :data:`CLIFF_EPSILONS`, the chosen one marked: the gap between the methods.

    Parameters
    ----------
    epsilon : float
        One of :data:`CLIFF_EPSILONS`.
    n_runs : int
        Runs per ε and method (cached by :func:`cliff_run`).
    n_episodes : int
    smooth : int

    Returns
    -------
    matplotlib.figure.Figure
    """
    if not any(np.isclose(epsilon, e) for e in CLIFF_EPSILONS):
        raise ValueError(f"epsilon must be one of {CLIFF_EPSILONS}, got {epsilon}")
    studies = {e: cliff_study(e, n_runs, n_episodes=n_episodes) for e in CLIFF_EPSILONS}
    data = studies[min(CLIFF_EPSILONS, key=lambda e: abs(e - epsilon))]
    fig, (ax_c, ax_p, ax_g) = plt.subplots(
        1, 3, figsize=(14.0, 3.6), layout="constrained", gridspec_kw={"width_ratios": [1, 1.5, 1]}
    )
    plot_learning_curves(
        {m: d["returns"] for m, d in data.items()},
        ax=ax_c,
        smooth=smooth,
        xlabel="episode",
        ylabel="sum of rewards during episode",
        title=f"online return, ε = {epsilon:g}",
    )
    ax_c.set_ylim(-100, 0)
    ax_c.legend(frameon=False, fontsize=8, loc="lower right")

    plot_cliff_paths(
        {m: d["paths"] for m, d in data.items()},
        ax=ax_p,
        title=f"greedy paths after {n_episodes} episodes",
    )

    eps = np.array(CLIFF_EPSILONS)
    late_n = max(n_episodes // 2, 1)
    for method in data:
        late = [studies[e][method]["returns"][:, -late_n:].mean() for e in CLIFF_EPSILONS]
        ax_g.plot(eps, late, "o-", color=_COLOURS[method], ms=4, label=method)
        i = int(np.argmin(np.abs(eps - epsilon)))
        ax_g.plot(eps[i], late[i], "o", ms=10, mfc="none", mec="black")
    ax_g.axhline(-13, color="0.5", ls=":", lw=1)
    ax_g.text(0.3, -14, "optimal path: −13", ha="right", va="top", fontsize=8, color="0.4")
    ax_g.set_xlabel("ε")
    ax_g.set_ylabel(f"mean online return, episodes {n_episodes - late_n + 1}–{n_episodes}")
    ax_g.set_title("the gap grows with ε", fontsize=10)
    ax_g.legend(frameon=False, fontsize=8, loc="lower left")
    return fig


# --------------------------------------------------------------------------------------------
# Windy gridworld (Example 6.5)
# --------------------------------------------------------------------------------------------


def windy_runs(
    n_runs: int = 20,
    n_episodes: int = 170,
    *,
    alpha: float = 0.5,
    epsilon: float = 0.1,
    learner: str = "SARSA",
) -> list[tuple[np.ndarray, EpisodeStats, np.ndarray, float]]:
    r"""Seeded runs of SARSA (or another learner) on the windy gridworld, Example 6.5.

    Sutton & Barto (2018), *Reinforcement Learning: An Introduction*, 2nd ed., Example 6.5:
    ε = 0.1, α = 0.5, γ = 1, Q initialised to 0, 170 episodes (about 8000 steps).

    Parameters
    ----------
    n_runs, n_episodes : int
    alpha, epsilon : float
    learner : {"SARSA", "Q-learning", "Expected SARSA"}

    Returns
    -------
    list of (Q, stats, greedy path, greedy return)
        One entry per seed 0..n_runs-1; the greedy path is cut at 100 steps (return −100).
    """
    env = WindyGridWorld()
    out = []
    for seed in range(n_runs):
        Q, stats = CLIFF_LEARNERS[learner](
            env, n_episodes, alpha=alpha, gamma=1.0, epsilon=epsilon, seed=seed
        )
        path, total = greedy_path(env, Q, max_steps=100)
        out.append((Q, stats, path, total))
    return out


def plot_windy(
    env: WindyGridWorld, path: ArrayLike | None = None, *, ax: Axes | None = None, title=None
) -> Axes:
    """The windy grid: wind strength per column (shaded, printed below), S, G and a path.

    Parameters
    ----------
    env : rlcourse.envs.WindyGridWorld
    path : array_like of int, optional
        States of a path, drawn as a line with arrows.
    ax : matplotlib.axes.Axes, optional
    title : str, optional

    Returns
    -------
    matplotlib.axes.Axes
    """
    nrows, ncols = env.nrows, env.ncols
    if ax is None:
        _, ax = plt.subplots(figsize=(5.0, 3.8), layout="constrained")
    for c, w in enumerate(env.wind):
        if w:
            ax.add_patch(
                Rectangle((c - 0.5, -0.5), 1, nrows, facecolor="tab:cyan", alpha=0.12 * w, lw=0)
            )
        ax.text(c, nrows - 0.1, f"{w}", ha="center", va="top", fontsize=9)
    ax.text(-0.7, nrows - 0.1, "wind", ha="right", va="top", fontsize=8)
    for (r, c), label in ((env.start, "S"), (env.goal, "G")):
        ax.text(c, r, label, ha="center", va="center", fontweight="bold", fontsize=12)
    if path is not None:
        r, c = np.divmod(np.asarray(path), ncols)
        ax.plot(c, r, color="tab:red", lw=2, alpha=0.8)
        for i in range(len(r) - 1):
            ax.annotate(
                "",
                xy=(c[i + 1], r[i + 1]),
                xytext=(c[i], r[i]),
                arrowprops={"arrowstyle": "->", "color": "tab:red", "lw": 1.2},
            )
    ax.set_xlim(-0.5, ncols - 0.5)
    ax.set_ylim(nrows + 0.4, -0.5)
    ax.set_xticks(np.arange(-0.5, ncols), minor=True)
    ax.set_yticks(np.arange(-0.5, nrows), minor=True)
    ax.grid(which="minor", color="0.75", lw=0.6)
    ax.tick_params(which="both", length=0, labelbottom=False, labelleft=False)
    ax.set_aspect("equal")
    for side in ("top", "right", "bottom", "left"):
        ax.spines[side].set_visible(False)
    if title is not None:
        ax.set_title(title, fontsize=10)
    return ax


# --------------------------------------------------------------------------------------------
# SARSA(λ) and Watkins's Q(λ)
# --------------------------------------------------------------------------------------------

_TRACE_LEARNERS = {"SARSA": sarsa_lambda, "Q": watkins_q_lambda}


def _trace_room(n: int) -> GridWorld:
    # A fixed start in the far corner: every run has to find the same goal from the same place.
    return GridWorld.open_room(n, start=(0, 0))


def first_episode_q(
    lam: float,
    *,
    n: int = 10,
    seed: int = 0,
    gamma: float = 0.95,
    alpha: float = 0.5,
    epsilon: float = 0.1,
) -> np.ndarray:
    r"""Q after the first episode of SARSA(λ) in ``GridWorld.open_room(n)``, start (0, 0).

    With Q = 0 everywhere the first episode is a random walk that does not depend on λ, so for
    the same seed every λ learns from the same episode (Sutton & Barto (2018), *Reinforcement
    Learning: An Introduction*, 2nd ed., Figure 7.4 and §12.7). Replacing traces.

    Parameters
    ----------
    lam : float
    n : int
    seed : int
    gamma, alpha, epsilon : float

    Returns
    -------
    numpy.ndarray, shape (n * n, 4)
    """
    Q, _ = sarsa_lambda(
        _trace_room(n), 1, alpha=alpha, gamma=gamma, lam=lam, epsilon=epsilon,
        trace="replacing", seed=seed,
    )  # fmt: skip
    return Q


def plot_first_episode(
    Q: ArrayLike, n: int, *, ax: Axes | None = None, title=None, threshold: float = 0.01
) -> Axes:
    """Heatmap of max_a Q after one episode, with the greedy action where it has been learned.

    Parameters
    ----------
    Q : array_like, shape (n * n, 4)
    n : int
        Side of the room.
    ax : matplotlib.axes.Axes, optional
    title : str, optional
    threshold : float
        An arrow for the greedy action of every state whose largest value exceeds this (a
        value of 0.01 is a hundredth of the goal reward); the x label counts them and all the
        pairs that changed at all.

    Returns
    -------
    matplotlib.axes.Axes
    """
    Q = np.asarray(Q, dtype=float)
    if ax is None:
        _, ax = plt.subplots(figsize=(4.0, 4.0), layout="constrained")
    best = Q.max(axis=1)
    ax.imshow(
        best.reshape(n, n), cmap="Greens", norm=PowerNorm(0.5, vmin=0, vmax=max(best.max(), 1e-9))
    )
    # (dx, dy) of actions 0 up, 1 right, 2 down, 3 left, rows growing downwards.
    arrow = np.array([(0, -1), (1, 0), (0, 1), (-1, 0)], dtype=float) * 0.7
    s = np.flatnonzero(best > threshold)
    a = Q[s].argmax(axis=1)
    r, c = np.divmod(s, n)
    ax.quiver(
        c - arrow[a, 0] / 2, r - arrow[a, 1] / 2, arrow[a, 0], arrow[a, 1], angles="xy",
        scale_units="xy", scale=1, width=0.008, color="black",
    )  # fmt: skip
    ax.text(0, 0, "S", ha="center", va="center", fontweight="bold", color="tab:blue")
    ax.text(n - 1, n - 1, "G", ha="center", va="center", fontweight="bold", color="tab:red")
    ax.set_xticks(np.arange(-0.5, n), minor=True)
    ax.set_yticks(np.arange(-0.5, n), minor=True)
    ax.grid(which="minor", color="0.8", lw=0.5)
    ax.tick_params(which="both", length=0, labelbottom=False, labelleft=False)
    changed = int(np.count_nonzero(Q))
    ax.set_xlabel(f"{changed} pairs changed; arrows where max Q > {threshold:g}", fontsize=8)
    if title is not None:
        ax.set_title(title, fontsize=10)
    return ax


def trace_speedup(
    *,
    n: int = 10,
    n_runs: int = 20,
    n_episodes: int = 20,
    lam: float = 0.9,
    gamma: float = 0.95,
    alpha: float = 0.5,
    epsilon: float = 0.1,
) -> dict[str, np.ndarray]:
    r"""Steps per episode of SARSA(λ) and Watkins's Q(λ), λ = 0 and ``lam``, in an open room.

    The room is ``GridWorld.open_room(n)`` with the start in the far corner (0, 0) and +1 on
    reaching the goal, γ = 0.95 so that shorter paths are worth more. λ = 0 is plain SARSA and
    Q-learning. Replacing traces (Singh & Sutton 1996); seeds 0..n_runs-1, shared by all.

    Parameters
    ----------
    n, n_runs, n_episodes : int
    lam, gamma, alpha, epsilon : float

    Returns
    -------
    dict
        Label -> episode lengths, shape (n_runs, n_episodes).
    """
    env = _trace_room(n)
    out = {}
    for name, learner in _TRACE_LEARNERS.items():
        for lam_ in (0.0, lam):
            label = f"{name}({lam_:g})" if name == "SARSA" else f"Watkins Q({lam_:g})"
            lengths = [
                learner(
                    env, n_episodes, alpha=alpha, gamma=gamma, lam=lam_, epsilon=epsilon,
                    trace="replacing", seed=seed,
                )[1].lengths
                for seed in range(n_runs)
            ]  # fmt: skip
            out[label] = np.array(lengths)
    return out


# --------------------------------------------------------------------------------------------
# Q-learning against value iteration (FrozenLake, Taxi)
# --------------------------------------------------------------------------------------------


def greedy_vs_optimal(
    env_id: str,
    *,
    n_episodes: int,
    alpha: float,
    gamma: float = 0.99,
    epsilon: float = 0.1,
    seeds: Sequence[int] = (0, 1, 2),
    n_rollouts: int = 2000,
    seed: int = 0,
) -> dict[str, Any]:
    r"""Train Q-learning on a toy-text env and compare its greedy policy with the optimum.

    The optimum comes from :func:`rlcourse.planning.value_iteration` on
    ``TabularMDP.from_env(env, gamma)`` (chapter 3). Each learned greedy policy is
    evaluated exactly (:func:`rlcourse.planning.solve_linear`) and by simulation
    (:func:`rlcourse.rollout.mc_state_values` on the undiscounted MDP, for the env's own time
    limit): success rate for FrozenLake, where the only reward is 1 at the goal, and average
    return in general. Values at "the start" are averaged over the env's initial-state
    distribution (FrozenLake always starts in state 0; Taxi in one of 300 states).

    Parameters
    ----------
    env_id : str
        A gymnasium id with a toy-text ``P`` (``"FrozenLake-v1"``, ``"Taxi-v4"``).
    n_episodes : int
        Training episodes per seed.
    alpha, gamma, epsilon : float
        Q-learning's step size, discount and exploration.
    seeds : sequence of int
        Training seeds.
    n_rollouts : int
        Simulated episodes per state for each policy.
    seed : int
        Seed of the simulations.

    Returns
    -------
    dict
        ``v_star`` (float), ``v_learned`` (per seed), ``sim_star`` and ``sim_learned`` (per
        seed): undiscounted return within the time limit, averaged over the start
        distribution, ``horizon`` (the time limit), ``train_steps`` (per seed) and
        ``q_error`` (per seed): the largest :math:`|Q(s, a) - q_*(s, a)|` over non-terminal
        states.
    """
    env = gymnasium.make(env_id)
    start = np.asarray(env.unwrapped.initial_state_distrib, dtype=float)
    horizon = int(env.spec.max_episode_steps)
    mdp = TabularMDP.from_env(env, gamma=gamma)
    undiscounted = TabularMDP.from_env(env, gamma=1.0)
    v_star, pi_star = value_iteration(mdp)
    q_star = q_from_v(mdp, v_star)

    def simulate(policy: np.ndarray) -> float:
        v, _ = mc_state_values(
            undiscounted, policy, n_rollouts=n_rollouts, horizon=horizon, seed=seed
        )
        return float(start @ v)

    v_learned, sim_learned, steps, q_error = [], [], [], []
    for s in seeds:
        Q, stats = q_learning(
            env, n_episodes, alpha=alpha, gamma=gamma, epsilon=epsilon, seed=int(s)
        )
        pi = greedy_policy(Q)
        v_learned.append(float(start @ solve_linear(mdp, pi)))
        sim_learned.append(simulate(pi))
        steps.append(int(stats.lengths.sum()))
        q_error.append(float(np.abs(Q - q_star)[~mdp.terminal].max()))
    return {
        "v_star": float(start @ v_star),
        "v_learned": np.array(v_learned),
        "sim_star": simulate(pi_star),
        "sim_learned": np.array(sim_learned),
        "horizon": horizon,
        "train_steps": np.array(steps),
        "q_error": np.array(q_error),
    }
