r"""Figures for the chapter on value function approximation.

Every experiment is computed by :mod:`rlcourse.experiments.approximation` or
:mod:`rlcourse.baird`; this module only draws:

- :func:`plot_tilings`: a few tilings over a 2-d box and the tiles one state activates
  (Sutton & Barto, Figure 9.9);
- :func:`plot_cost_to_go`: the cost-to-go surfaces of Figure 10.1;
- :func:`plot_steps_per_episode` and :func:`alpha_figure` (the α slider): Figure 10.2;
- :func:`plot_baird`: the weights of Figure 11.2;
- :func:`table_memory`: how much memory a table over a discretised CartPole state needs.

References
----------
Sutton & Barto (2018), *Reinforcement Learning: An Introduction*, 2nd ed., §9.5.4
(Figure 9.9), Example 10.1 (Figures 10.1 and 10.2), Example 11.1 (Figure 11.2).
"""

from __future__ import annotations

import functools
from collections.abc import Sequence

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.patches import Rectangle
from numpy.typing import ArrayLike

from rlcourse.baird import BairdRun
from rlcourse.experiments.approximation import CostToGo, MountainCarStudy
from rlcourse.features import TileCoder
from rlcourse.plotting import plot_learning_curves

__all__ = [
    "alpha_figure",
    "plot_baird",
    "plot_cost_to_go",
    "plot_steps_per_episode",
    "plot_tilings",
    "table_memory",
]

# The chosen α of the slider: the colour plot_steps_per_episode gives a single α (the first
# of the colour cycle), as the curve had when it was drawn alone over the grey ones.
_HIGHLIGHT = "tab:blue"


def table_memory(bins: Sequence[int], n_dims: int = 4, n_actions: int = 2) -> np.ndarray:
    """Bytes of a float64 action-value table over ``bins`` cells per state dimension.

    Returns
    -------
    numpy.ndarray of float, shape (len(bins),)
        :math:`k^{d} \\cdot |\\mathcal A| \\cdot 8` for every :math:`k` in ``bins``.
    """
    k = np.asarray(bins, dtype=float)
    return k**n_dims * n_actions * 8.0


def plot_tilings(coder: TileCoder, state: ArrayLike, *, n_show: int | None = None) -> Figure:
    """The first ``n_show`` tilings of a 2-d coder, with the tile ``state`` activates in each."""
    if coder.n_dims != 2:
        raise ValueError("plot_tilings draws 2-d tile coders only")
    n_show = coder.n_tilings if n_show is None else min(n_show, coder.n_tilings)
    low, high = np.asarray(coder.low), np.asarray(coder.high)
    width = (high - low) / coder.n_tiles
    state = np.asarray(state, dtype=float)
    fig, ax = plt.subplots(figsize=(5.0, 4.2))
    colours = plt.cm.tab10(np.arange(n_show) % 10)
    for t in range(n_show):
        shift = coder._offsets[t] * width  # the grid of tiling t starts this far below low
        for k in range(coder.n_tiles + 2):
            x = low[0] - shift[0] + k * width[0]
            y = low[1] - shift[1] + k * width[1]
            ax.axvline(x, color=colours[t], lw=0.6, alpha=0.5)
            ax.axhline(y, color=colours[t], lw=0.6, alpha=0.5)
        u = coder.n_tiles * (state - low) / (high - low)
        corner = low - shift + np.floor(u + coder._offsets[t]) * width
        ax.add_patch(Rectangle(corner, *width, fill=True, alpha=0.18, color=colours[t], lw=1.5))
    ax.plot(*state, "k*", ms=12, label="the state")
    ax.add_patch(Rectangle(low, *(high - low), fill=False, color="k", lw=1.5))
    pad = width
    ax.set_xlim(low[0] - pad[0], high[0] + pad[0])
    ax.set_ylim(low[1] - pad[1], high[1] + pad[1])
    ax.set_xlabel("position $x$")
    ax.set_ylabel(r"velocity $\dot x$")
    ax.set_title(f"{n_show} of {coder.n_tilings} tilings; shaded: the active tile of each")
    ax.legend(loc="upper left", frameon=False)
    fig.tight_layout()
    return fig


def plot_cost_to_go(result: CostToGo) -> Figure:
    r"""Figure 10.1: :math:`-\max_a \hat q(s, a, \mathbf w)` after each listed episode."""
    n = len(result.episodes)
    fig = plt.figure(figsize=(3.2 * n, 3.4))
    X, V = np.meshgrid(result.positions, result.velocities)
    for k, episode in enumerate(result.episodes):
        ax = fig.add_subplot(1, n, k + 1, projection="3d")
        ax.plot_surface(X, V, result.surfaces[k], cmap="viridis", linewidth=0, antialiased=False)
        ax.set_title(f"episode {episode}")
        ax.set_xlabel("position", fontsize=8, labelpad=-2)
        ax.set_ylabel("velocity", fontsize=8, labelpad=-2)
        ax.tick_params(labelsize=6, pad=0)
        ax.view_init(elev=35, azim=-60)
    fig.suptitle(r"cost-to-go $-\max_a \hat q(s, a, \mathbf{w})$ of one run")
    return fig


def plot_steps_per_episode(
    study: MountainCarStudy, alphas: Sequence[float] | None = None, *, ax=None
) -> plt.Axes:
    """Figure 10.2: steps per episode (log scale) averaged over runs, one line per α."""
    chosen = study.alphas if alphas is None else alphas
    curves = {
        rf"$\alpha$ = {a:g}/{study.n_tilings}": study.steps[study.alphas.index(a)] for a in chosen
    }
    ax = plot_learning_curves(curves, ax=ax, ylabel="steps per episode", log=True)
    n_runs = study.steps.shape[1]
    ax.set_title(f"Mountain Car, semi-gradient SARSA, {n_runs} runs")
    return ax


def alpha_figure(alpha: float, study: MountainCarStudy) -> Figure:
    """The α slider's picture: one α's curve in colour over all the others in grey.

    Every α of ``study`` is drawn once by :func:`plot_steps_per_episode` (Figure 10.2); the
    chosen one is coloured, with its band of one standard error, and the mean length of its
    last 50 episodes is the title. The y limits are those of all the curves, whichever α is
    chosen.

    Parameters
    ----------
    alpha : float
        One of ``study.alphas``.
    study : MountainCarStudy

    Returns
    -------
    matplotlib.figure.Figure
    """
    fig, ax = plt.subplots(figsize=(6.0, 3.5), layout="constrained")
    plot_steps_per_episode(study, ax=ax)
    for band in ax.collections:  # one per α when there are several runs; one is shown
        band.set_color(_HIGHLIGHT)
    ax.set_ylim(80, max(3000.0, float(study.mean_steps().max()) * 1.1))
    # One entry, the chosen α, whose label _show_alpha writes.
    ax.legend([Line2D([], [], color=_HIGHLIGHT, lw=1.2)], [""], frameon=False)
    # The slider redraws this figure in place (rlcourse.widgets.UPDATE_HOOK).
    fig.slider_update = functools.partial(_show_alpha, fig, study=study)
    _show_alpha(fig, alpha, study=study)
    return fig


def _show_alpha(fig: Figure, alpha: float, *, study: MountainCarStudy) -> None:
    """Highlight ``alpha`` in a figure made by :func:`alpha_figure`."""
    ax = fig.axes[0]
    k = study.alphas.index(alpha)
    # plot_steps_per_episode drew one line per α in the study's order. The chosen one goes
    # over the grey ones (zorder 2) and under the spines (2.5), as if it were drawn last.
    for i, line in enumerate(ax.lines):
        if i == k:
            line.set(color=_HIGHLIGHT, lw=1.2, zorder=2.1)
        else:
            line.set(color="0.8", lw=1.0, zorder=2)
    for i, band in enumerate(ax.collections):
        band.set_visible(i == k)
    ax.get_legend().texts[0].set_text(ax.lines[k].get_label())
    last = study.mean_steps()[k, -50:].mean()
    ax.set_title(rf"$\alpha$ = {alpha:g}/{study.n_tilings}: last 50 episodes {last:.0f} steps")


def plot_baird(runs: Sequence[BairdRun]) -> Figure:
    """Figure 11.2: the components of the weight vector during each run."""
    fig, axes = plt.subplots(1, len(runs), figsize=(5.0 * len(runs), 3.4), squeeze=False)
    for ax, run in zip(axes[0], runs, strict=True):
        steps = np.arange(len(run.weights))
        for i in range(6):
            ax.plot(steps, run.weights[:, i], color="tab:blue", lw=0.8,
                    label=r"$w_1, \dots, w_6$" if i == 0 else None)  # fmt: skip
        ax.plot(steps, run.weights[:, 6], color="tab:orange", lw=1.5, label="$w_7$")
        ax.plot(steps, run.weights[:, 7], color="tab:green", lw=1.5, label="$w_8$")
        name = "semi-gradient off-policy TD" if run.method == "td" else "semi-gradient DP"
        ax.set_title(name)
        ax.set_xlabel("steps" if run.method == "td" else "sweeps")
        ax.legend(frameon=False)
    axes[0, 0].set_ylabel("weight")
    fig.tight_layout()
    return fig
