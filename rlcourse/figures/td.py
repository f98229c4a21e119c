r"""Figures for the chapter on Monte Carlo and temporal-difference prediction.

The functions only draw; the experiments they draw are those of
:mod:`rlcourse.experiments.td` over :mod:`rlcourse.prediction`: the random-walk values of
Example 6.2, the error-against-α curves of Figures 7.2, 12.3 and 12.6 (and the λ slider, which
also shows how long a trace lasts), and the open room into which a goal reward spreads.

References
----------
Sutton & Barto (2018), *Reinforcement Learning: An Introduction*, 2nd ed., §5.1, §6.1–§6.3
(Example 6.2, Figure 6.2), §7.1 (Figure 7.2), §12.1–§12.2 (Figures 12.3 and 12.6).
"""

from __future__ import annotations

import functools
from collections.abc import Mapping, Sequence

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.axes import Axes
from matplotlib.colors import PowerNorm
from matplotlib.figure import Figure
from numpy.typing import ArrayLike

from rlcourse.envs.random_walk import RandomWalk
from rlcourse.experiments.td import (
    LAMBDA_PANELS,
    LambdaStudy,
    lambda_study,
    trace_lifetime,
    trace_weights,
)

__all__ = [
    "lambda_figure",
    "plot_alpha_curves",
    "plot_room_snapshots",
    "plot_walk_values",
]

# The book's y-range for the 19-state figures: larger errors are cut off there too.
_ERROR_YLIM = (0.2, 0.56)


# --------------------------------------------------------------------------------------------
# The 5-state random walk (Example 6.2)
# --------------------------------------------------------------------------------------------


def plot_walk_values(
    snapshots: Mapping[int, ArrayLike], *, ax: Axes | None = None, title: str | None = None
) -> Axes:
    """Estimated values of A..E after several episodes, with the true values 1/6..5/6.

    Parameters
    ----------
    snapshots : mapping of episode count to values of A..E
        As returned by :func:`rlcourse.experiments.td.td_walk_snapshots`.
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


def lambda_figure(lam: float, *, data: LambdaStudy | None = None) -> Figure:
    r"""Slider figure: error against α on the 19-state walk, the chosen λ highlighted, and how
    long its eligibility trace lasts.

    Three panels, the offline λ-return algorithm (Figure 12.3), online TD(λ) with accumulating
    traces (Figure 12.6) and with replacing traces; the curve of ``lam`` is drawn in red over
    the other λ of :data:`rlcourse.experiments.td.LAMBDAS` in grey, and its best α and error
    are printed. A fourth panel shows the weight :math:`(\gamma\lambda)^k` with which a TD
    error reaches a state visited :math:`k` steps earlier, and the trace's lifetime
    :math:`1/(1-\gamma\lambda)` (γ = 1 on the walk).

    Parameters
    ----------
    lam : float
        One of :data:`rlcourse.experiments.td.LAMBDAS`.
    data : LambdaStudy, optional
        As returned by :func:`rlcourse.experiments.td.lambda_study`; by default
        ``lambda_study()`` (computed once, then cached).

    Returns
    -------
    matplotlib.figure.Figure
    """
    if data is None:
        data = lambda_study()
    i = data.index(lam)
    labels = [f"λ={v:g}" for v in data.lambdas]
    fig, axes = plt.subplots(
        1,
        len(LAMBDA_PANELS) + 1,
        figsize=(15.5, 3.7),
        layout="constrained",
        gridspec_kw={"width_ratios": [1] * len(LAMBDA_PANELS) + [0.8]},
    )
    for ax, (method, title) in zip(axes, LAMBDA_PANELS, strict=False):
        errors = np.asarray(data.errors[method])
        plot_alpha_curves(data.alphas, errors, labels, ax=ax, title=title, highlight=i)
        ax.plot([], [], "o", color="tab:red", ms=6)  # the best alpha, placed by _show_lambda
        ax.text(
            0.97,
            0.04,
            "",
            transform=ax.transAxes,
            ha="right",
            va="bottom",
            fontsize=8,
            color="tab:red",
        )
        ax.get_legend().remove()
        if ax is not axes[0]:
            ax.set_ylabel("")
    _trace_panel(axes[-1])
    # The slider redraws this figure in place (rlcourse.widgets.UPDATE_HOOK).
    fig.slider_update = functools.partial(_show_lambda, fig, data=data)
    _show_lambda(fig, lam, data=data)
    return fig


def _show_lambda(fig: Figure, lam: float, *, data: LambdaStudy) -> None:
    """Highlight ``lam`` in a figure made by :func:`lambda_figure`."""
    i = data.index(lam)
    for ax, (method, _) in zip(fig.axes, LAMBDA_PANELS, strict=False):
        errors = np.asarray(data.errors[method])
        # plot_alpha_curves drew the other rows in grey in row order, then the highlighted one.
        *grey, red, best = ax.lines
        for line, row in zip(grey, np.delete(errors, i, axis=0), strict=True):
            line.set_ydata(row)
        red.set_ydata(errors[i])
        best_alpha, best_error = data.best(method, lam)
        finite = bool(np.isfinite(best_error))
        best.set_data([best_alpha], [best_error])
        best.set_visible(finite)
        ax.texts[-1].set_text(
            f"best: α={best_alpha:.2f}, error {best_error:.3f}" if finite else ""
        )
    _show_trace(fig.axes[len(LAMBDA_PANELS)], lam, gamma=1.0)
    fig.suptitle(f"19-state random walk, λ = {lam:g} (grey: the other λ)", fontsize=11)


def _trace_panel(ax: Axes, n: int = 40) -> None:
    ax.bar(np.arange(n), np.zeros(n), width=0.8, color="tab:red", alpha=0.7)
    ax.axvline(0.0, color="black", lw=1.0, ls="--")
    ax.text(0.97, 0.95, "", transform=ax.transAxes, ha="right", va="top", fontsize=8)
    ax.set_xlim(-0.5, n - 0.5)
    ax.set_ylim(0, 1.05)
    ax.set_xlabel("steps since the visit, $k$")
    ax.set_ylabel(r"trace weight $(\gamma\lambda)^k$")
    ax.set_title("the eligibility trace of one visit", fontsize=10)


def _show_trace(ax: Axes, lam: float, *, gamma: float) -> None:
    """The trace weights of ``lam`` and their lifetime in the panel of :func:`_trace_panel`."""
    bars = ax.containers[0]
    for bar, height in zip(bars, trace_weights(gamma, lam, len(bars)), strict=True):
        bar.set_height(height)
    life = trace_lifetime(gamma, lam)
    line = ax.lines[0]
    line.set_visible(bool(np.isfinite(life)))
    if np.isfinite(life):
        line.set_xdata([life, life])
        label = f"lasts about 1/(1 − γλ) = {life:.3g} steps"
    else:
        label = "γλ = 1: the trace never decays (Monte Carlo)"
    ax.texts[0].set_text(label)


# --------------------------------------------------------------------------------------------
# Spreading a goal reward through an open room
# --------------------------------------------------------------------------------------------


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
        As returned by :func:`rlcourse.experiments.td.room_snapshots`.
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
