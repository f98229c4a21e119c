r"""Figures for the chapter on TD control: SARSA, Q-learning, Expected SARSA and their traces.

The functions only draw; the experiments are those of :mod:`rlcourse.experiments.control`
over :mod:`rlcourse.control`: the cliff (and its ε slider, :func:`cliff_figure`), the windy
gridworld (:func:`plot_windy`) and what one episode of SARSA(λ) teaches
(:func:`plot_first_episode`).

References
----------
Sutton & Barto (2018), *Reinforcement Learning: An Introduction*, 2nd ed., §6.4–§6.6
(Examples 6.5 and 6.6, Figure 6.4), §7.2 (Figure 7.4), §12.7 and §12.10.
"""

from __future__ import annotations

import functools
from collections.abc import Mapping, Sequence

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.axes import Axes
from matplotlib.colors import PowerNorm
from matplotlib.figure import Figure
from matplotlib.patches import Rectangle
from numpy.typing import ArrayLike

from rlcourse.envs.windy import WindyGridWorld
from rlcourse.experiments.control import CLIFF_EPSILONS, CliffRuns, cliff_study
from rlcourse.plotting import plot_learning_curves, update_learning_curves

__all__ = [
    "cliff_figure",
    "plot_cliff_paths",
    "plot_first_episode",
    "plot_windy",
]

_CLIFF_SHAPE = (4, 12)
_CLIFF_START, _CLIFF_GOAL = 36, 47
# The order of matplotlib's default cycle, which plot_learning_curves uses.
_COLOURS = {"SARSA": "tab:blue", "Q-learning": "tab:orange", "Expected SARSA": "tab:green"}


# --------------------------------------------------------------------------------------------
# Cliff walking (Example 6.6)
# --------------------------------------------------------------------------------------------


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
    if ax is None:
        _, ax = plt.subplots(figsize=(6.0, 2.4), layout="constrained")
    _cliff_paths_panel(ax, {m: len(runs) for m, runs in paths.items()}, title=title)
    _show_cliff_paths(ax, paths)
    return ax


def _cliff_paths_panel(ax: Axes, n_runs: Mapping[str, int], *, title: str | None) -> None:
    """The cliff grid with ``n_runs[method]`` empty path lines per method, then one legend
    entry per method, for :func:`_show_cliff_paths` to fill."""
    nrows, ncols = _CLIFF_SHAPE
    for c in range(1, ncols - 1):
        ax.add_patch(Rectangle((c - 0.5, 2.5), 1, 1, facecolor="0.55", edgecolor="none"))
    ax.text(5.5, 3, "the cliff (−100, back to S)", ha="center", va="center", color="white")
    ax.text(0, 3, "S", ha="center", va="center", fontweight="bold")
    ax.text(ncols - 1, 3, "G", ha="center", va="center", fontweight="bold")
    for method, n in n_runs.items():
        colour = _COLOURS.get(method)
        for _ in range(n):  # as many lines as runs: a slider shows or hides them
            ax.plot([], [], color=colour, lw=1.6, alpha=0.5)
        ax.plot([], [], color=colour, lw=2, label=method)  # the legend's entry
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


def _show_cliff_paths(ax: Axes, paths: Mapping[str, Sequence[ArrayLike]]) -> None:
    """Put ``paths`` into a panel made by :func:`_cliff_paths_panel` (as many runs)."""
    ncols = _CLIFF_SHAPE[1]
    lines, texts = iter(ax.lines), iter(ax.get_legend().get_texts())
    for k, (method, runs) in enumerate(paths.items()):
        offset = (k - (len(paths) - 1) / 2) * 0.12
        reached = [np.asarray(p) for p in runs if len(p) and int(p[-1]) == _CLIFF_GOAL]
        for i in range(len(runs)):
            line = next(lines)
            line.set_visible(i < len(reached))
            r, c = np.divmod(reached[i], ncols) if i < len(reached) else ([], [])
            line.set_data(np.asarray(c) + offset, np.asarray(r) + offset)
        next(lines)  # the legend's entry
        next(texts).set_text(f"{method}: {len(reached)}/{len(runs)} reach G")


def cliff_figure(
    epsilon: float, *, n_runs: int = 5, n_episodes: int = 500, smooth: int = 10
) -> Figure:
    r"""Slider figure: SARSA against Q-learning on the cliff for one ε.

    Left, the online sum of rewards per episode (mean of ``n_runs`` runs, moving average of
    ``smooth`` episodes; Sutton & Barto, Example 6.6). Middle, the greedy paths learned by each
    run. Right, the mean online return over the second half of the episodes for every ε of
    :data:`rlcourse.experiments.control.CLIFF_EPSILONS`, the chosen one marked: the gap between
    the methods. The figure carries an update hook (:data:`rlcourse.slider_parts.UPDATE_HOOK`) that
    redraws it in place for another ε, with the same axes limits for every ε.

    Parameters
    ----------
    epsilon : float
        One of :data:`rlcourse.experiments.control.CLIFF_EPSILONS`.
    n_runs : int
        Runs per ε and method (cached by :func:`rlcourse.experiments.control.cliff_run`).
    n_episodes : int
    smooth : int

    Returns
    -------
    matplotlib.figure.Figure
    """
    chosen = _cliff_epsilon(epsilon)
    studies = {e: cliff_study(e, n_runs, n_episodes=n_episodes) for e in CLIFF_EPSILONS}
    data = studies[chosen]
    fig, (ax_c, ax_p, ax_g) = plt.subplots(
        1, 3, figsize=(14.0, 3.6), layout="constrained", gridspec_kw={"width_ratios": [1, 1.5, 1]}
    )
    plot_learning_curves(
        {m: d.returns for m, d in data.items()},
        ax=ax_c,
        smooth=smooth,
        xlabel="episode",
        ylabel="sum of rewards during episode",
        title="online return",
    )
    ax_c.set_ylim(-100, 0)
    ax_c.legend(frameon=False, fontsize=8, loc="lower right")

    _cliff_paths_panel(
        ax_p, {m: n_runs for m in data}, title=f"greedy paths after {n_episodes} episodes"
    )

    eps = np.array(CLIFF_EPSILONS)
    late_n = max(n_episodes // 2, 1)
    for method in data:
        late = [studies[e][method].returns[:, -late_n:].mean() for e in CLIFF_EPSILONS]
        ax_g.plot(eps, late, "o-", color=_COLOURS[method], ms=4, label=method)
        ax_g.plot([], [], "o", ms=10, mfc="none", mec="black")  # placed by _show_cliff
    ax_g.axhline(-13, color="0.5", ls=":", lw=1)
    ax_g.text(0.3, -14, "optimal path: −13", ha="right", va="top", fontsize=8, color="0.4")
    ax_g.set_xlabel("ε")
    ax_g.set_ylabel(f"mean online return, episodes {n_episodes - late_n + 1}–{n_episodes}")
    ax_g.set_title("the gap grows with ε", fontsize=10)
    ax_g.legend(frameon=False, fontsize=8, loc="lower left")
    # The slider redraws this figure in place (rlcourse.widgets.UPDATE_HOOK).
    fig.slider_update = functools.partial(_show_cliff, fig, studies=studies, smooth=smooth)
    _show_cliff(fig, epsilon, studies=studies, smooth=smooth)
    return fig


def _cliff_epsilon(epsilon: float) -> float:
    """The ε of :data:`rlcourse.experiments.control.CLIFF_EPSILONS` that ``epsilon`` names."""
    if not any(np.isclose(epsilon, e) for e in CLIFF_EPSILONS):
        raise ValueError(f"epsilon must be one of {CLIFF_EPSILONS}, got {epsilon}")
    return min(CLIFF_EPSILONS, key=lambda e: abs(e - epsilon))


def _show_cliff(
    fig: Figure, epsilon: float, *, studies: Mapping[float, Mapping[str, CliffRuns]], smooth: int
) -> None:
    """Show ``epsilon``'s runs in a figure made by :func:`cliff_figure`."""
    chosen = _cliff_epsilon(epsilon)
    data = studies[chosen]
    ax_c, ax_p, ax_g = fig.axes
    update_learning_curves(ax_c, {m: d.returns for m, d in data.items()}, smooth=smooth)
    ax_c.set_title(f"online return, ε = {chosen:g}")
    _show_cliff_paths(ax_p, {m: d.paths for m, d in data.items()})
    # ax_g holds per method its curve over every ε, then the ring that marks the chosen one.
    i = CLIFF_EPSILONS.index(chosen)
    lines = ax_g.lines[: 2 * len(data)]
    for curve, ring in zip(lines[::2], lines[1::2], strict=True):
        ring.set_data(*(np.asarray(xy)[[i]] for xy in curve.get_data()))


# --------------------------------------------------------------------------------------------
# Windy gridworld (Example 6.5)
# --------------------------------------------------------------------------------------------


def plot_windy(
    env: WindyGridWorld, path: ArrayLike | None = None, *, ax: Axes | None = None, title=None
) -> Axes:
    """The windy grid: wind strength per column (shaded, printed below), S, G and a path.

    Parameters
    ----------
    env : rlcourse.envs.windy.WindyGridWorld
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
