r"""Figures for the chapter on Monte Carlo and temporal-difference prediction.

Experiments that the chapter shows, each a thin layer over :mod:`rlcourse.prediction`:

- :func:`td_walk_snapshots`: TD(0) values on the 5-state random walk after a few episodes
  (Example 6.2, left);
- :func:`lambda_study`: the 19-state random-walk error of the offline λ-return algorithm and of
  online TD(λ) with accumulating and replacing traces, for every λ and α of Figures 12.3 and
  12.6, computed once and cached for the λ slider :func:`lambda_figure`;
- :func:`room_episodes`, :func:`room_snapshots`, :func:`plot_room_snapshots`: how TD(0),
  TD(λ) and Monte Carlo spread a single goal reward through an open room.

References
----------
Sutton & Barto (2018), *Reinforcement Learning: An Introduction*, 2nd ed., §5.1, §6.1–§6.3
(Example 6.2, Figure 6.2), §7.1 (Figure 7.2), §12.1–§12.2 (Figures 12.3 and 12.6).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from functools import lru_cache
from typing import Any

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.axes import Axes
from matplotlib.colors import PowerNorm
from matplotlib.figure import Figure
from numpy.typing import ArrayLike

from rlcourse.envs.gridworld import GridWorld
from rlcourse.envs.random_walk import RandomWalk
from rlcourse.mdp import TabularMDP
from rlcourse.planning import solve_linear, uniform_policy
from rlcourse.prediction import (
    lambda_experiment,
    mc_prediction,
    random_walk_episodes,
    td0_prediction,
    td_lambda,
)
from rlcourse.rollout import Episode, run_episode
from rlcourse.utils import SeedLike, as_generator

__all__ = [
    "LAMBDAS",
    "LAMBDA_ALPHAS",
    "LAMBDA_PANELS",
    "lambda_figure",
    "lambda_study",
    "plot_alpha_curves",
    "plot_room_snapshots",
    "plot_walk_values",
    "room_episodes",
    "room_snapshots",
    "room_true_values",
    "td_walk_snapshots",
]

#: The λ values of Figures 12.3 and 12.6 (and of the λ slider).
LAMBDAS: tuple[float, ...] = (0.0, 0.4, 0.8, 0.9, 0.95, 0.975, 0.99, 1.0)
#: Step sizes of the λ study: dense near 0, where the large-λ methods do best.
LAMBDA_ALPHAS: np.ndarray = np.array(
    [0.0, 0.01, 0.02, 0.03, 0.04, 0.05, 0.075, 0.1, 0.15, 0.2, 0.25, 0.3, 0.35, 0.4, 0.5, 0.6,
     0.7, 0.8, 0.9, 1.0]
)  # fmt: skip
#: The three panels of the λ slider: method name of :func:`rlcourse.prediction.lambda_experiment`
#: and its title.
LAMBDA_PANELS: tuple[tuple[str, str], ...] = (
    ("offline_lambda_return", "offline λ-return (Fig. 12.3)"),
    ("accumulating", "TD(λ), accumulating traces (Fig. 12.6)"),
    ("replacing", "TD(λ), replacing traces"),
)
# The book's y-range for the 19-state figures: larger errors are cut off there too.
_ERROR_YLIM = (0.2, 0.56)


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


def plot_walk_values(
    snapshots: Mapping[int, ArrayLike], *, ax: Axes | None = None, title: str | None = None
) -> Axes:
    """Estimated values of A..E after several episodes, with the true values 1/6..5/6.

    Parameters
    ----------
    snapshots : mapping of episode count to values of A..E
        As returned by :func:`td_walk_snapshots`.
    ax : matplotlib.axes.Axes, optional
    title : str, optional

    Returns
    -------
    matplotlib.axes.Axes
    """
    if ax is None:
        _, ax = plt.subplots(figsize=(5.0, 3.5), layout="constrained")
    x = np.arange(5)
    shades = plt.cm.Blues(np.linspace(0.35, 1.0, len(snapshots)))
    for colour, (k, values) in zip(shades, snapshots.items(), strict=True):
        ax.plot(x, np.asarray(values), "o-", color=colour, ms=4, lw=1.3, label=f"{k}")
    true = RandomWalk(5).true_values()[1:-1]
    ax.plot(x, true, "k--", lw=1.2, label="true $v_\\pi$")
    ax.set_xticks(x, list("ABCDE"))
    ax.set_xlabel("state")
    ax.set_ylabel("estimated value")
    ax.set_ylim(0, 1)
    ax.legend(title="episodes", frameon=False, fontsize=8, title_fontsize=8)
    if title is not None:
        ax.set_title(title)
    return ax


# --------------------------------------------------------------------------------------------
# The 19-state random walk: error against α (Figures 7.2, 12.3, 12.6)
# --------------------------------------------------------------------------------------------


def plot_alpha_curves(
    alphas: ArrayLike,
    errors: ArrayLike,
    labels: Sequence[str],
    *,
    ax: Axes | None = None,
    title: str | None = None,
    legend_title: str | None = None,
    highlight: int | None = None,
) -> Axes:
    """Average RMS error against the step size α, one curve per row of ``errors``.

    Parameters
    ----------
    alphas : array_like, shape (n_alpha,)
    errors : array_like, shape (n_curves, n_alpha)
        ``nan`` (a diverged run) leaves a gap, as the curves of the book stop there.
    labels : sequence of str
        One label per curve.
    ax : matplotlib.axes.Axes, optional
    title, legend_title : str, optional
    highlight : int, optional
        Index of a curve to draw boldly over the others, which are then grey.

    Returns
    -------
    matplotlib.axes.Axes
    """
    if ax is None:
        _, ax = plt.subplots(figsize=(5.0, 3.6), layout="constrained")
    errors = np.atleast_2d(np.asarray(errors, dtype=float))
    colours = plt.cm.viridis(np.linspace(0.0, 0.92, len(errors)))
    for i, (row, label) in enumerate(zip(errors, labels, strict=True)):
        if highlight is None:
            ax.plot(alphas, row, color=colours[i], lw=1.4, label=label)
        elif i != highlight:
            ax.plot(alphas, row, color="0.75", lw=1.0)
    if highlight is not None:
        ax.plot(alphas, errors[highlight], color="tab:red", lw=2.4, label=labels[highlight])
    ax.set_ylim(*_ERROR_YLIM)
    ax.set_xlim(0, float(np.max(alphas)))
    ax.set_xlabel(r"step size $\alpha$")
    ax.set_ylabel("RMS error, first 10 episodes")
    ax.legend(title=legend_title, frameon=False, fontsize=7, title_fontsize=7, ncol=2)
    if title is not None:
        ax.set_title(title, fontsize=10)
    return ax


@lru_cache(maxsize=4)
def lambda_study(n_runs: int = 100, seed: int = 0) -> dict[str, np.ndarray]:
    r"""Errors of the λ methods on the 19-state walk for every λ in :data:`LAMBDAS`.

    Calls :func:`rlcourse.prediction.lambda_experiment` for each method of
    :data:`LAMBDA_PANELS` with the step sizes :data:`LAMBDA_ALPHAS` (Sutton & Barto (2018),
    *Reinforcement Learning: An Introduction*, 2nd ed., Figures 12.3 and 12.6: the RMS error
    over the 19 states, averaged over the first 10 episodes and over ``n_runs`` runs). Every
    method, λ and α sees the same episodes. Cached: the λ slider only draws.

    Parameters
    ----------
    n_runs : int
    seed : int

    Returns
    -------
    dict
        Method name -> errors of shape (len(LAMBDAS), len(LAMBDA_ALPHAS)), read-only, ``nan``
        where a run diverged.
    """
    out = {}
    for method, _ in LAMBDA_PANELS:
        errors = lambda_experiment(LAMBDAS, LAMBDA_ALPHAS, method=method, n_runs=n_runs, seed=seed)
        errors.setflags(write=False)
        out[method] = errors
    return out


def lambda_figure(lam: float, *, data: Mapping[str, np.ndarray] | None = None) -> Figure:
    r"""Slider figure: error against α on the 19-state walk, the chosen λ highlighted.

    Three panels, the offline λ-return algorithm (Figure 12.3), online TD(λ) with accumulating
    traces (Figure 12.6) and with replacing traces; the curve of ``lam`` is drawn in red over
    the other λ of :data:`LAMBDAS` in grey, and its best α and error are printed.

    Parameters
    ----------
    lam : float
        One of :data:`LAMBDAS`.
    data : mapping, optional
        Precomputed errors as returned by :func:`lambda_study`; by default ``lambda_study()``
        (computed once, then cached).

    Returns
    -------
    matplotlib.figure.Figure
    """
    if data is None:
        data = lambda_study()
    matches = [i for i, v in enumerate(LAMBDAS) if np.isclose(v, lam)]
    if not matches:
        raise ValueError(f"lam must be one of {LAMBDAS}, got {lam}")
    i = matches[0]
    labels = [f"λ={v:g}" for v in LAMBDAS]
    fig, axes = plt.subplots(1, len(LAMBDA_PANELS), figsize=(12.5, 3.7), layout="constrained")
    for ax, (method, title) in zip(axes, LAMBDA_PANELS, strict=True):
        errors = np.asarray(data[method])
        plot_alpha_curves(LAMBDA_ALPHAS, errors, labels, ax=ax, title=title, highlight=i)
        row = errors[i]
        if np.isfinite(row).any():
            j = int(np.nanargmin(row))
            ax.plot(LAMBDA_ALPHAS[j], row[j], "o", color="tab:red", ms=6)
            ax.text(
                0.97,
                0.04,
                f"best: α={LAMBDA_ALPHAS[j]:.2f}, error {row[j]:.3f}",
                transform=ax.transAxes,
                ha="right",
                va="bottom",
                fontsize=8,
                color="tab:red",
            )
        ax.get_legend().remove()
        if ax is not axes[0]:
            ax.set_ylabel("")
    fig.suptitle(f"19-state random walk, λ = {lam:g} (grey: the other λ)", fontsize=11)
    return fig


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


def plot_room_snapshots(
    snapshots: Mapping[str, np.ndarray],
    v_true: ArrayLike,
    checkpoints: Sequence[int],
    shape: tuple[int, int],
    *,
    goal: int | None = None,
) -> Figure:
    """Grid of value heatmaps: one row per method, one column per checkpoint, truth at right.

    The colour scale is a square root (``PowerNorm(0.5)``), shared by every panel, so that the
    small values far from the goal stay visible; each panel's title gives its RMS error
    against :math:`v_\\pi`.

    Parameters
    ----------
    snapshots : mapping of label to array of shape (len(checkpoints), S)
        As returned by :func:`room_snapshots`.
    v_true : array_like, shape (S,)
    checkpoints : sequence of int
    shape : (nrows, ncols)
    goal : int, optional
        State index of the goal, marked "G"; the bottom-right cell by default.

    Returns
    -------
    matplotlib.figure.Figure
    """
    v_true = np.asarray(v_true, dtype=float)
    rows, cols = len(snapshots), len(checkpoints) + 1
    fig, axes = plt.subplots(
        rows, cols, figsize=(1.75 * cols + 0.8, 1.8 * rows + 0.4), layout="constrained"
    )
    axes = np.atleast_2d(axes)
    norm = PowerNorm(0.5, vmin=0.0, vmax=float(v_true.max()))
    image = None
    for i, (label, values) in enumerate(snapshots.items()):
        for j, k in enumerate(checkpoints):
            V = values[j]
            ax = axes[i, j]
            image = ax.imshow(V.reshape(shape), cmap="viridis", norm=norm)
            err = np.sqrt(np.mean((V - v_true) ** 2))
            ax.set_title(f"{k} episode{'s' if k > 1 else ''}, RMS {err:.3f}", fontsize=7.5)
            if j == 0:
                ax.set_ylabel(label, fontsize=9)
        axes[i, -1].imshow(v_true.reshape(shape), cmap="viridis", norm=norm)
        axes[i, -1].set_title(r"true $v_\pi$", fontsize=8)
    gr, gc = divmod(v_true.size - 1 if goal is None else int(goal), shape[1])
    for ax in axes.flat:
        ax.set_xticks([])
        ax.set_yticks([])
        ax.text(gc, gr, "G", ha="center", va="center", color="white", fontsize=7)
    if image is not None:
        fig.colorbar(image, ax=axes, shrink=0.6, label=r"$V(s)$ (square-root scale)")
    return fig
