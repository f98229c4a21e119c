"""Figures for grid worlds and learning curves, drawn with matplotlib's object API.

Every ``plot_*`` function takes an optional ``ax`` and returns the axes it drew on; with
``ax=None`` it makes a new figure with ``plt.subplots`` (so that a notebook shows it) and
otherwise uses only the object API, so the functions work under any backend, Agg included.
The ``update_*`` functions (and :func:`gridworld_panel`, which builds what
:func:`update_gridworld` fills) change a drawn picture in place, for a slider's update hook
(:data:`rlcourse.slider_parts.UPDATE_HOOK`).

References
----------
Sutton & Barto (2018), *Reinforcement Learning: An Introduction*, 2nd ed., Figures 3.2, 3.5
and 4.1 (the grid-world pictures imitated here).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.axes import Axes
from matplotlib.image import AxesImage
from matplotlib.patches import FancyArrowPatch, Rectangle
from matplotlib.text import Annotation, Text
from numpy.typing import ArrayLike

__all__ = [
    "GridPanel",
    "gridworld_panel",
    "plot_bars",
    "plot_gridworld",
    "plot_learning_curves",
    "plot_policy",
    "plot_values",
    "update_gridworld",
    "update_learning_curves",
]

# (dx, dy) in plot coordinates of actions 0 up, 1 right, 2 down, 3 left (rows grow downwards).
_ARROW_XY = np.array([(0.0, -1.0), (1.0, 0.0), (0.0, 1.0), (-1.0, 0.0)])
_LETTERS = "ABCDEFGHIJKLMNOPQRSTUVWXYZ"


def _new_axes(ax: Axes | None, figsize: tuple[float, float] = (4.0, 4.0)) -> Axes:
    if ax is not None:
        return ax
    # pyplot only to create the figure: a notebook's inline backend then shows it by itself.
    _, new_ax = plt.subplots(figsize=figsize, layout="constrained")
    return new_ax


def _grid_layout(env_or_shape: Any) -> tuple[tuple[int, int], dict, tuple[int, ...]]:
    """Shape, jumps and terminal states of a grid world or a bare ``(nrows, ncols)``."""
    if isinstance(env_or_shape, (tuple, list, np.ndarray)):
        nrows, ncols = (int(v) for v in env_or_shape)
        return (nrows, ncols), {}, ()
    base = getattr(env_or_shape, "unwrapped", env_or_shape)
    shape = getattr(base, "shape", None)
    if shape is None and hasattr(base, "nrows"):
        shape = (base.nrows, base.ncols)
    if shape is None:
        raise TypeError(
            f"expected a grid-world environment or an (nrows, ncols) shape, got "
            f"{type(env_or_shape).__name__}"
        )
    jumps = dict(getattr(base, "jumps", {}) or {})
    terminal = tuple(int(s) for s in getattr(base, "terminal_states", ()) or ())
    return (int(shape[0]), int(shape[1])), jumps, terminal


def plot_gridworld(
    env_or_shape: Any,
    *,
    ax: Axes | None = None,
    values: ArrayLike | None = None,
    policy: ArrayLike | None = None,
    special: bool = True,
    fmt: str = "{:.1f}",
    cmap: str = "RdYlGn",
    title: str | None = None,
    colorbar: bool = False,
    vmin: float | None = None,
    vmax: float | None = None,
) -> Axes:
    """Draw a grid world: cells, special states, a value heatmap and policy arrows.

    Parameters
    ----------
    env_or_shape : GridWorld, gymnasium.Env or (nrows, ncols)
        An environment with ``shape`` (or ``nrows``/``ncols``) and, optionally, ``jumps`` and
        ``terminal_states`` (as :class:`rlcourse.envs.gridworld.GridWorld` has); or a bare shape.
    ax : matplotlib.axes.Axes, optional
    values : array_like, shape (S,) or (nrows, ncols), optional
        State values, drawn as a heatmap with each number printed in its cell.
    policy : array_like, shape (S, A), optional
        Action probabilities (actions 0 up, 1 right, 2 down, 3 left); an arrow is drawn for
        every action whose probability equals the state's maximum (so ties show every
        optimal action, as in Figure 3.5). Terminal states get no arrows.
    special : bool
        Label jump states A, B, ... and their targets A', B', ... with an arrow and the
        jump's reward (Example 3.5), and shade terminal states.
    fmt : str
        Format of the printed values.
    cmap : str
        Colormap of the heatmap.
    title : str, optional
    colorbar : bool
        Add a colorbar for the heatmap.
    vmin, vmax : float, optional
        Fix the colour scale (so that the frames of a slider share one); by default the range
        of ``values``, widened around a constant array so that it draws in the neutral middle.

    Returns
    -------
    matplotlib.axes.Axes

    See Also
    --------
    gridworld_panel, update_gridworld : the same picture in two steps, for a slider that
        changes values and policy in place.
    """
    (nrows, ncols), _, terminal = _grid_layout(env_or_shape)
    ax = _new_axes(ax, figsize=(0.8 * ncols + 0.6, 0.8 * nrows + 0.6))
    # Only the arrows this policy shows are built: a still picture has no others to hide.
    arrows = None if policy is None else _best_actions(policy, nrows * ncols, terminal)
    panel = gridworld_panel(
        env_or_shape,
        ax=ax,
        values=values,
        arrows=arrows,
        special=special,
        cmap=cmap,
        colorbar=colorbar,
        vmin=vmin,
        vmax=vmax,
    )
    update_gridworld(panel, values=values, policy=policy, fmt=fmt, vmin=vmin, vmax=vmax)
    if title is not None:
        ax.set_title(title)
    return ax


@dataclass
class GridPanel:
    """The artists of a grid-world panel that :func:`update_gridworld` changes in place.

    Attributes
    ----------
    ax : matplotlib.axes.Axes
    shape : (nrows, ncols)
    terminal : tuple of int
        Terminal states (they never get an arrow).
    image : matplotlib.image.AxesImage or None
        The value heatmap.
    texts : list of matplotlib.text.Text
        The printed values, one per cell in row-major order (empty without a heatmap).
    arrows : dict of (state, action) to matplotlib.text.Annotation
        The policy arrows built, shown or hidden by the policy.
    """

    ax: Axes
    shape: tuple[int, int]
    terminal: tuple[int, ...]
    image: AxesImage | None
    texts: list[Text]
    arrows: dict[tuple[int, int], Annotation]


def gridworld_panel(
    env_or_shape: Any,
    *,
    ax: Axes | None = None,
    values: ArrayLike | None = None,
    arrows: ArrayLike | None = None,
    special: bool = True,
    cmap: str = "RdYlGn",
    colorbar: bool = False,
    vmin: float | None = None,
    vmax: float | None = None,
) -> GridPanel:
    """Build the artists of :func:`plot_gridworld` once; :func:`update_gridworld` fills them.

    A slider that changes values or policy (:data:`rlcourse.slider_parts.UPDATE_HOOK`) then changes
    existing artists only (image data, texts, arrow visibility), and the axes limits stay: the
    partial redraw (:mod:`rlcourse.blitting`) draws them over a background drawn once. The
    artists are created in :func:`plot_gridworld`'s order (heatmap, value texts, special
    states, arrows row-major by state then action, grid lines), so the pictures are its own.

    Parameters
    ----------
    env_or_shape, ax, special, cmap, colorbar
        As for :func:`plot_gridworld`.
    values : array_like, shape (S,) or (nrows, ncols), optional
        Build a heatmap (with these first values and colour scale) and the value texts (empty
        until :func:`update_gridworld` writes them).
    arrows : array_like of bool, shape (S, A), optional
        The state-action pairs to build an arrow for (all of them, say, when the number of
        optimal actions changes from one frame to the next).
    vmin, vmax : float, optional
        As for :func:`plot_gridworld`: the first colour scale.

    Returns
    -------
    GridPanel
    """
    (nrows, ncols), jumps, terminal = _grid_layout(env_or_shape)
    ax = _new_axes(ax, figsize=(0.8 * ncols + 0.6, 0.8 * nrows + 0.6))
    image, texts = None, []
    if values is not None:
        grid = np.asarray(values, dtype=float).reshape(nrows, ncols)
        lo, hi = _value_range(grid, vmin, vmax)
        image = ax.imshow(
            grid,
            cmap=cmap,
            origin="upper",
            extent=(-0.5, ncols - 0.5, nrows - 0.5, -0.5),
            vmin=lo,
            vmax=hi,
        )
        if colorbar:
            ax.figure.colorbar(image, ax=ax, shrink=0.8)
        # Above the cell's arrows when there are arrows, smaller so that both fit.
        y_shift, size = (0.22, 7) if arrows is not None else (0.0, 9)
        texts = [
            ax.text(c, r - y_shift, "", ha="center", va="center", fontsize=size)
            for r in range(nrows)
            for c in range(ncols)
        ]

    if special:
        _draw_special_states(ax, ncols, jumps, terminal)

    built: dict[tuple[int, int], Annotation] = {}
    if arrows is not None:
        wanted = np.asarray(arrows, dtype=bool)
        centre_dy = 0.12 if values is not None else 0.0
        length = 0.3
        for s, a in zip(*np.nonzero(wanted), strict=True):
            r, c = divmod(int(s), ncols)
            dx, dy = _ARROW_XY[a] * length
            built[int(s), int(a)] = ax.annotate(
                "",
                xy=(c + dx, r + centre_dy + dy),
                xytext=(c, r + centre_dy),
                arrowprops={"arrowstyle": "->", "lw": 1.2, "color": "black"},
                zorder=4,
            )

    ax.set_xlim(-0.5, ncols - 0.5)
    ax.set_ylim(nrows - 0.5, -0.5)
    ax.set_xticks(np.arange(-0.5, ncols), minor=True)
    ax.set_yticks(np.arange(-0.5, nrows), minor=True)
    ax.grid(which="minor", color="0.3", linewidth=0.8)
    ax.tick_params(which="both", length=0, labelbottom=False, labelleft=False)
    ax.set_xticks([])
    ax.set_yticks([])
    for x in range(ncols + 1):
        ax.axvline(x - 0.5, color="0.3", lw=0.8, zorder=2)
    for y in range(nrows + 1):
        ax.axhline(y - 0.5, color="0.3", lw=0.8, zorder=2)
    ax.set_aspect("equal")
    return GridPanel(ax, (nrows, ncols), terminal, image, texts, built)


def update_gridworld(
    panel: GridPanel,
    *,
    values: ArrayLike | None = None,
    policy: ArrayLike | None = None,
    fmt: str = "{:.1f}",
    vmin: float | None = None,
    vmax: float | None = None,
    title: str | None = None,
) -> None:
    """Show ``values`` and ``policy`` in a panel built by :func:`gridworld_panel`, in place.

    No artist is added or removed and the axes limits stay as they are.

    Parameters
    ----------
    panel : GridPanel
    values : array_like, shape (S,) or (nrows, ncols), optional
        New values for the heatmap and texts (the panel must have been built with values).
    policy : array_like, shape (S, A), optional
        The arrows of the actions of maximal probability are shown, the others hidden (each
        shown arrow must have been built).
    fmt, vmin, vmax, title
        As for :func:`plot_gridworld`.

    Raises
    ------
    ValueError
        If the panel lacks the heatmap or an arrow that ``values`` or ``policy`` needs.
    """
    nrows, ncols = panel.shape
    if values is not None:
        if panel.image is None:
            raise ValueError("the panel was built without values")
        grid = np.asarray(values, dtype=float).reshape(nrows, ncols)
        lo, hi = _value_range(grid, vmin, vmax)
        panel.image.set_data(grid)
        panel.image.set_clim(lo, hi)
        for text, v in zip(panel.texts, grid.ravel(), strict=True):
            # Dark text on the pale middle of a diverging map, light text on its dark ends.
            shade = float(np.clip((v - lo) / (hi - lo), 0.0, 1.0))
            text.set_text(fmt.format(v))
            text.set_color("white" if abs(shade - 0.5) > 0.38 else "black")
    if policy is not None:
        best = _best_actions(policy, nrows * ncols, panel.terminal)
        missing = [sa for sa in zip(*np.nonzero(best), strict=True) if sa not in panel.arrows]
        if missing:
            raise ValueError(f"the panel has no arrow for (state, action) {missing[0]}")
        for (s, a), arrow in panel.arrows.items():
            arrow.set_visible(bool(best[s, a]))
    if title is not None:
        panel.ax.set_title(title)


def _value_range(grid: np.ndarray, vmin: float | None, vmax: float | None) -> tuple[float, float]:
    """The colour scale of a heatmap: ``vmin``/``vmax`` or the values' range, widened if flat."""
    lo = float(np.nanmin(grid)) if vmin is None else float(vmin)
    hi = float(np.nanmax(grid)) if vmax is None else float(vmax)
    if hi <= lo:
        # A constant array (v_0 = 0, say) would take the darkest colour; centre it instead.
        lo, hi = lo - 1.0, hi + 1.0
    return lo, hi


def _best_actions(policy: ArrayLike, n_states: int, terminal: tuple[int, ...]) -> np.ndarray:
    """Boolean (S, A): the actions of maximal probability (ties all), none in terminal states."""
    pi = np.asarray(policy, dtype=float)
    if pi.shape[0] != n_states or pi.ndim != 2 or pi.shape[1] > len(_ARROW_XY):
        raise ValueError(f"policy must have shape ({n_states}, A <= 4), got {pi.shape}")
    best = pi >= pi.max(axis=1, keepdims=True) - 1e-9
    best[list(terminal)] = False
    return best


def _draw_special_states(ax: Axes, ncols: int, jumps: dict, terminal: tuple[int, ...]) -> None:
    """Shade terminal states; label jumps A -> A', B -> B', ... with an arrow and reward."""
    for s in terminal:
        r, c = divmod(s, ncols)
        ax.add_patch(
            Rectangle((c - 0.5, r - 0.5), 1, 1, facecolor="0.6", edgecolor="none", zorder=1.5)
        )
    for letter, (source, (target, reward)) in zip(_LETTERS, sorted(jumps.items()), strict=False):
        (r0, c0), (r1, c1) = source, target
        ax.text(
            c0 - 0.42,
            r0 - 0.42,
            letter,
            ha="left",
            va="top",
            fontsize=9,
            fontweight="bold",
            zorder=3,
        )
        ax.text(
            c1 - 0.42,
            r1 - 0.42,
            letter + "'",
            ha="left",
            va="top",
            fontsize=9,
            fontweight="bold",
            zorder=3,
        )
        ax.add_patch(
            FancyArrowPatch(
                (c0 + 0.15, r0 + 0.3),
                (c1 + 0.15, r1 - 0.3),
                connectionstyle="arc3,rad=-0.3",
                arrowstyle="-|>",
                mutation_scale=10,
                color="tab:blue",
                alpha=0.8,
                lw=1.2,
                zorder=3,
            )
        )
        # In the source cell's corner, clear of the value printed in the middle.
        ax.text(
            c0 + 0.42,
            r0 - 0.42,
            f"{reward:+g}",
            ha="right",
            va="top",
            fontsize=8,
            color="tab:blue",
            fontweight="bold",
            zorder=3,
        )


def plot_values(
    V: ArrayLike,
    shape: Any,
    *,
    ax: Axes | None = None,
    fmt: str = "{:.1f}",
    cmap: str = "RdYlGn",
    title: str | None = None,
    special: bool = True,
    colorbar: bool = False,
) -> Axes:
    """Heatmap of state values on a grid, numbers printed (Figures 3.2, 3.5, 4.1).

    Parameters
    ----------
    V : array_like, shape (S,)
    shape : (nrows, ncols) or a grid-world environment
    ax, fmt, cmap, title, special, colorbar
        As in :func:`plot_gridworld`.

    Returns
    -------
    matplotlib.axes.Axes
    """
    return plot_gridworld(
        shape,
        ax=ax,
        values=V,
        special=special,
        fmt=fmt,
        cmap=cmap,
        title=title,
        colorbar=colorbar,
    )


def plot_policy(
    policy: ArrayLike,
    shape: Any,
    *,
    ax: Axes | None = None,
    title: str | None = None,
    special: bool = True,
) -> Axes:
    """Arrows of a policy on a grid, one per most probable action (Figure 3.5, right).

    Parameters
    ----------
    policy : array_like, shape (S, A)
    shape : (nrows, ncols) or a grid-world environment
    ax, title, special
        As in :func:`plot_gridworld`.

    Returns
    -------
    matplotlib.axes.Axes
    """
    return plot_gridworld(shape, ax=ax, policy=policy, special=special, title=title)


def _moving_average(y: np.ndarray, window: int) -> np.ndarray:
    """Trailing mean over up to ``window`` points (shorter at the start), same length as ``y``."""
    c = np.cumsum(np.insert(y, 0, 0.0, axis=-1), axis=-1)
    t = np.arange(1, y.shape[-1] + 1)
    lo = np.maximum(t - window, 0)
    return (c[..., t] - c[..., lo]) / (t - lo)


def plot_learning_curves(
    curves: Mapping[str, ArrayLike],
    *,
    ax: Axes | None = None,
    xlabel: str = "episode",
    ylabel: str = "return",
    smooth: int | None = None,
    log: bool = False,
    title: str | None = None,
    x: ArrayLike | None = None,
) -> Axes:
    """Learning curves, one line per entry of ``curves``.

    Parameters
    ----------
    curves : mapping of label to array_like, shape (T,) or (runs, T)
        With several runs the mean is drawn with a band of one standard error.
    ax : matplotlib.axes.Axes, optional
    xlabel, ylabel : str
    smooth : int, optional
        Window of a trailing moving average applied to each run before averaging.
    log : bool
        Logarithmic y axis.
    title : str, optional
    x : array_like, shape (T,), optional
        x coordinates (default 1..T).

    Returns
    -------
    matplotlib.axes.Axes
    """
    ax = _new_axes(ax, figsize=(6.0, 3.5))
    for label, data in curves.items():
        xs, mean, se = _curve_mean_se(data, smooth, x)
        (line,) = ax.plot(xs, mean, label=label, lw=1.2)
        if se is not None:
            ax.fill_between(xs, mean - se, mean + se, color=line.get_color(), alpha=0.2, lw=0)
    if log:
        ax.set_yscale("log")
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    if title is not None:
        ax.set_title(title)
    if curves:
        ax.legend(frameon=False)
    return ax


def update_learning_curves(
    ax: Axes,
    curves: Mapping[str, ArrayLike],
    *,
    smooth: int | None = None,
    x: ArrayLike | None = None,
) -> None:
    """Put new curves into the lines and bands :func:`plot_learning_curves` drew on ``ax``.

    For a figure redrawn in place (a slider's update hook,
    :data:`rlcourse.slider_parts.UPDATE_HOOK`): no artist is added or removed and the axes
    limits stay as they are, so ``curves`` must have the labels, run counts and lengths of the
    curves first drawn.

    Parameters
    ----------
    ax : matplotlib.axes.Axes
        Drawn by :func:`plot_learning_curves` (its first lines and bands are the curves').
    curves, smooth, x
        As for :func:`plot_learning_curves`.
    """
    bands = iter(ax.collections)
    for line, data in zip(ax.lines, curves.values(), strict=False):
        xs, mean, se = _curve_mean_se(data, smooth, x)
        line.set_data(xs, mean)
        if se is not None:
            next(bands).set_data(xs, mean - se, mean + se)


def _curve_mean_se(
    data: ArrayLike, smooth: int | None, x: ArrayLike | None
) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]:
    """x, mean over runs and its standard error (None for one run) of smoothed curves."""
    y = np.atleast_2d(np.asarray(data, dtype=float))
    if smooth is not None and smooth > 1:
        y = _moving_average(y, int(smooth))
    xs = np.arange(1, y.shape[1] + 1) if x is None else np.asarray(x)
    se = y.std(axis=0, ddof=1) / np.sqrt(y.shape[0]) if y.shape[0] > 1 else None
    return xs, y.mean(axis=0), se


def plot_bars(
    values: Mapping[str, float],
    *,
    errors: Mapping[str, float] | None = None,
    ax: Axes | None = None,
    ylabel: str = "",
    title: str | None = None,
) -> Axes:
    """Bar chart of named values, with optional error bars.

    Parameters
    ----------
    values : mapping of label to float
    errors : mapping of label to float, optional
        Half-widths of the error bars.
    ax : matplotlib.axes.Axes, optional
    ylabel : str
    title : str, optional

    Returns
    -------
    matplotlib.axes.Axes
    """
    ax = _new_axes(ax, figsize=(5.0, 3.5))
    labels = list(values)
    heights = [float(values[k]) for k in labels]
    yerr = None if errors is None else [float(errors.get(k, 0.0)) for k in labels]
    ax.bar(np.arange(len(labels)), heights, yerr=yerr, capsize=3 if yerr else 0, color="tab:blue")
    ax.set_xticks(np.arange(len(labels)), labels)
    ax.set_ylabel(ylabel)
    if title is not None:
        ax.set_title(title)
    return ax
