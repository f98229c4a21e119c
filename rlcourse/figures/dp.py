r"""Figures of the dynamic-programming chapter: backup diagrams, Figure 4.1, convergence,
FrozenLake and the γ slider.

The functions only draw (and, for the slider, look up precomputed results); the computations are
those of :mod:`rlcourse.experiments.dp` over :mod:`rlcourse.planning`.

References
----------
Sutton & Barto (2018), *Reinforcement Learning: An Introduction*, 2nd ed., §3.5–§3.6
(Figures 3.2, 3.4, 3.5) and Chapter 4 (Figure 4.1).
"""

from __future__ import annotations

import functools
from collections.abc import Mapping, Sequence
from functools import lru_cache
from types import SimpleNamespace
from typing import Any

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure
from matplotlib.patches import Arc, Circle, Rectangle
from numpy.typing import ArrayLike

from rlcourse.envs.gridworld import GridWorld
from rlcourse.experiments.dp import GAMMAS, OptimalSolution, gamma_sweep
from rlcourse.plotting import GridPanel, gridworld_panel, plot_gridworld, update_gridworld

__all__ = [
    "FROZENLAKE_TO_GRID",
    "backup_diagrams_figure",
    "convergence_figure",
    "frozenlake_figure",
    "gamma_figure",
    "iterates_figure",
]

# FrozenLake numbers its actions 0 left, 1 down, 2 right, 3 up; rlcourse's grid plots use
# 0 up, 1 right, 2 down, 3 left. Column j of a plotted policy is FrozenLake's action [j].
FROZENLAKE_TO_GRID = [3, 2, 1, 0]


# ---------------------------------------------------------------- backup diagrams
def _state(ax: Axes, x: float, y: float) -> None:
    ax.add_patch(Circle((x, y), 0.045, facecolor="white", edgecolor="black", lw=1.3, zorder=3))


def _action(ax: Axes, x: float, y: float) -> None:
    ax.add_patch(Circle((x, y), 0.022, facecolor="black", edgecolor="black", zorder=3))


def _max_arc(
    ax: Axes, root: tuple[float, float], left: tuple[float, float], right: tuple[float, float]
) -> None:
    """The arc across a node's branches that marks a maximum in a backup diagram."""
    (x0, y0), (xl, yl), (xr, yr) = root, left, right
    theta1 = np.degrees(np.arctan2(yl - y0, xl - x0))
    theta2 = np.degrees(np.arctan2(yr - y0, xr - x0))
    r = 0.12
    ax.add_patch(
        Arc((x0, y0), 2 * r, 2 * r, theta1=theta1, theta2=theta2, lw=1.3, color="tab:red")
    )


def _backup(ax: Axes, root_is_state: bool, optimal: bool, title: str) -> None:
    top, mid, bottom = 0.88, 0.52, 0.14
    xs_mid = (0.2, 0.5, 0.8)
    spread = 0.1
    ax.plot([0.5] * 3, [top] * 3, alpha=0)  # fixes the data limits before patches are added
    for x in xs_mid:
        ax.plot([0.5, x], [top, mid], color="black", lw=1.0, zorder=1)
        for dx in (-spread, spread):
            ax.plot([x, x + dx], [mid, bottom], color="black", lw=1.0, zorder=1)
    if root_is_state:
        _state(ax, 0.5, top)
        for x in xs_mid:
            _action(ax, x, mid)
            for dx in (-spread, spread):
                _state(ax, x + dx, bottom)
        ax.text(0.58, top, "$s$", va="center", fontsize=11)
        ax.text(
            0.05,
            (top + mid) / 2,
            r"$\pi(a\mid s)$" if not optimal else r"$\max_a$",
            fontsize=9,
            va="center",
            color="tab:red" if optimal else "black",
        )
        ax.text(0.535, mid + 0.02, "$a$", fontsize=10)
        ax.text(0.02, (mid + bottom) / 2, r"$p(s',r\mid s,a)$", fontsize=9, va="center")
        ax.text(0.44, bottom - 0.11, "$s'$", fontsize=11)
        ax.text(0.52, (mid + bottom) / 2 + 0.02, "$r$", fontsize=10)
        if optimal:
            _max_arc(ax, (0.5, top), (xs_mid[0], mid), (xs_mid[-1], mid))
    else:
        _action(ax, 0.5, top)
        for x in xs_mid:
            _state(ax, x, mid)
            for dx in (-spread, spread):
                _action(ax, x + dx, bottom)
            if optimal:
                _max_arc(ax, (x, mid), (x - spread, bottom), (x + spread, bottom))
        ax.text(0.56, top, "$s,a$", va="center", fontsize=11)
        ax.text(0.02, (top + mid) / 2, r"$p(s',r\mid s,a)$", fontsize=9, va="center")
        ax.text(0.52, (top + mid) / 2 + 0.02, "$r$", fontsize=10)
        ax.text(0.56, mid + 0.03, "$s'$", fontsize=11)
        ax.text(
            0.05,
            (mid + bottom) / 2,
            r"$\pi(a'\mid s')$" if not optimal else r"$\max_{a'}$",
            fontsize=9,
            va="center",
            color="tab:red" if optimal else "black",
        )
        ax.text(0.46, bottom - 0.11, "$a'$", fontsize=11)
    ax.set_xlim(0, 1)
    ax.set_ylim(-0.02, 1)
    ax.set_aspect("equal")
    ax.axis("off")
    ax.set_title(title, fontsize=11)


def backup_diagrams_figure() -> Figure:
    r"""Backup diagrams for :math:`v_\pi`, :math:`q_\pi`, :math:`v_*` and :math:`q_*`.

    Open circles are states, black dots state–action pairs; an arc marks a maximum over the
    branches beneath it (Sutton & Barto (2018), *Reinforcement Learning: An Introduction*,
    2nd ed., §3.5 and Figure 3.4).

    Returns
    -------
    matplotlib.figure.Figure
    """
    fig, axes = plt.subplots(1, 4, figsize=(11.0, 3.2), layout="constrained")
    _backup(axes[0], True, False, "$v_\\pi$\nexpectation over $a$ and $s'$")
    _backup(axes[1], False, False, "$q_\\pi$\nexpectation over $s'$ and $a'$")
    _backup(axes[2], True, True, "$v_*$\nmax over $a$, expectation over $s'$")
    _backup(axes[3], False, True, "$q_*$\nexpectation over $s'$, max over $a'$")
    return fig


# ---------------------------------------------------------------- Figure 4.1
def iterates_figure(
    env: Any,
    rows: Sequence[tuple[str, ArrayLike, ArrayLike]],
    *,
    fmt: str = "{:.1f}",
    panel: float = 2.1,
) -> Figure:
    r"""One row per iterate: its values (left) and the greedy policy for them (right).

    The layout of Sutton & Barto (2018), *Reinforcement Learning: An Introduction*, 2nd ed.,
    Figure 4.1.

    Parameters
    ----------
    env : GridWorld
        The grid (its terminal states are shaded and get no arrows).
    rows : sequence of (label, V, policy)
        ``V`` of shape (S,), ``policy`` of shape (S, A).
    fmt : str
        Format of the printed values.
    panel : float
        Size of one panel in inches.

    Returns
    -------
    matplotlib.figure.Figure
    """
    fig, axes = plt.subplots(
        len(rows),
        2,
        figsize=(2 * panel + 0.6, len(rows) * panel),
        layout="constrained",
        squeeze=False,
    )
    for (label, V, policy), (ax_v, ax_p) in zip(rows, axes, strict=True):
        plot_gridworld(env, ax=ax_v, values=V, fmt=fmt, cmap="Blues_r")
        V = np.asarray(V, dtype=float)
        if np.ptp(V) == 0:
            # A constant v_k (k = 0) would take the darkest colour under its black numbers.
            ax_v.images[0].set_clim(V.min() - 1.0, V.max() + 1.0)
        plot_gridworld(env, ax=ax_p, policy=policy)
        ax_v.set_ylabel(label, rotation=0, ha="right", va="center", fontsize=11)
    axes[0, 0].set_title(r"$v_k$ of the random policy", fontsize=10)
    axes[0, 1].set_title(r"greedy policy w.r.t. $v_k$", fontsize=10)
    return fig


# ---------------------------------------------------------------- convergence
def convergence_figure(
    deltas: Mapping[str, ArrayLike],
    gammas: Mapping[str, float] | None = None,
    *,
    tol: float | None = None,
) -> Figure:
    r"""Value iteration's :math:`\max_s |v_{k+1}(s) - v_k(s)|` per sweep on a log scale.

    With ``gammas``, each curve gets the contraction bound
    :math:`\|v_{k+1} - v_k\|_\infty \le \gamma^k \|v_1 - v_0\|_\infty` as a dashed line
    (Sutton & Barto (2018), *Reinforcement Learning: An Introduction*, 2nd ed., §4.4).

    Parameters
    ----------
    deltas : mapping of label to array_like, shape (n_sweeps,)
        The ``deltas`` of :func:`rlcourse.planning.value_iteration`'s result.
    gammas : mapping of label to float, optional
        Discount of each MDP, for the bound.
    tol : float, optional
        The stopping threshold, drawn as a horizontal line.

    Returns
    -------
    matplotlib.figure.Figure
    """
    fig, ax = plt.subplots(figsize=(6.5, 3.8), layout="constrained")
    for label, d in deltas.items():
        d = np.asarray(d, dtype=float)
        k = np.arange(1, d.size + 1)
        # Short runs (gamma = 1 on Example 4.1) would be invisible without markers.
        marker = "o" if d.size < 20 else None
        (line,) = ax.semilogy(
            k,
            np.where(d > 0, d, np.nan),
            lw=1.6,
            marker=marker,
            label=f"{label} ({d.size} sweeps)",
        )
        if gammas is not None and label in gammas and gammas[label] < 1:
            bound = d[0] * gammas[label] ** (k - 1)
            ax.semilogy(k, bound, ls="--", lw=1.0, color=line.get_color(), alpha=0.8)
    if tol is not None:
        ax.axhline(tol, color="0.4", lw=0.8, ls=":")
        ax.text(ax.get_xlim()[1], tol, " tol", va="center", ha="left", fontsize=8, color="0.4")
    ax.set_xlabel("sweep $k$")
    ax.set_ylabel(r"$\max_s |v_{k}(s) - v_{k-1}(s)|$")
    ax.set_title(r"Value iteration: change per sweep (dashed: bound $\gamma^{k-1}\,\Delta_1$)")
    ax.legend(frameon=False, fontsize=9)
    return fig


# ---------------------------------------------------------------- FrozenLake
def frozenlake_figure(
    desc: ArrayLike,
    V: ArrayLike,
    policy: ArrayLike,
    *,
    title: str | None = None,
    fmt: str = "{:.3f}",
) -> Figure:
    r"""FrozenLake's map with state values and the arrows of a policy.

    Parameters
    ----------
    desc : array_like of bytes or str, shape (nrows, ncols)
        The map, ``env.unwrapped.desc`` (S start, F frozen, H hole, G goal).
    V : array_like, shape (S,)
    policy : array_like, shape (S, 4)
        In FrozenLake's action order (0 left, 1 down, 2 right, 3 up); every action with the
        row's maximum probability gets an arrow.
    title : str, optional
    fmt : str
        Format of the values.

    Returns
    -------
    matplotlib.figure.Figure
    """
    letters = np.array(
        [[c.decode() if isinstance(c, bytes) else str(c) for c in row] for row in np.asarray(desc)]
    )
    nrows, ncols = letters.shape
    flat = letters.ravel()
    terminal = tuple(int(s) for s in np.flatnonzero((flat == "H") | (flat == "G")))
    grid = SimpleNamespace(shape=(nrows, ncols), jumps={}, terminal_states=terminal)
    pi = np.asarray(policy, dtype=float)[:, FROZENLAKE_TO_GRID]
    fig, ax = plt.subplots(figsize=(1.1 * ncols + 1.2, 1.1 * nrows + 0.4), layout="constrained")
    plot_gridworld(grid, ax=ax, values=V, policy=pi, fmt=fmt, cmap="Blues", colorbar=True)
    for s in terminal:
        r, c = divmod(s, ncols)
        goal = flat[s] == "G"
        # Above the printed value (zorder 3): a terminal state's value is 0 by definition.
        ax.add_patch(
            Rectangle(
                (c - 0.5, r - 0.5),
                1,
                1,
                zorder=3.5,
                facecolor="gold" if goal else "0.25",
                edgecolor="none",
            )
        )
        ax.text(
            c,
            r,
            "goal\n+1" if goal else "hole",
            ha="center",
            va="center",
            zorder=5,
            color="black" if goal else "white",
            fontsize=9,
            fontweight="bold",
        )
    for s in np.flatnonzero(flat == "S"):
        r, c = divmod(int(s), ncols)
        ax.text(c - 0.45, r - 0.45, "start", ha="left", va="top", fontsize=7, zorder=5)
    if title is not None:
        ax.set_title(title)
    return fig


# ---------------------------------------------------------------- γ slider
@lru_cache(maxsize=1)
def _default_sweep() -> dict[float, OptimalSolution]:
    return gamma_sweep(GAMMAS)


def gamma_figure(gamma: float, sweep: Mapping[float, OptimalSolution] | None = None) -> Figure:
    r"""The γ slider: :math:`v_*` and :math:`\pi_*` of Example 3.5 for one discount, and
    :math:`(1-\gamma)\,v_*` of a few states across all discounts.

    Parameters
    ----------
    gamma : float
        A key of ``sweep``.
    sweep : mapping of float to OptimalSolution, optional
        From :func:`rlcourse.experiments.dp.gamma_sweep` (the default sweep over
        :data:`rlcourse.experiments.dp.GAMMAS` is computed once and cached when omitted).

    Returns
    -------
    matplotlib.figure.Figure
    """
    sweep = _default_sweep() if sweep is None else sweep
    env = GridWorld.example_3_5()
    fig, axes = plt.subplots(
        1, 3, figsize=(11.5, 3.7), layout="constrained", gridspec_kw={"width_ratios": [1, 1, 1.25]}
    )
    gs = np.array(sorted(sweep))
    ax = axes[2]
    for label, s in _TRACKED_STATES.items():
        per_step = np.array([(1 - g) * sweep[g].V[s] for g in gs])
        (line,) = ax.plot(gs, per_step, marker="o", ms=3, lw=1.2, label=label)
        ax.plot([], [], "o", ms=8, color=line.get_color())  # this discount's, placed below
    ax.axvline(0.0, color="0.5", lw=0.8, ls=":")
    ax.set_xlabel(r"$\gamma$")
    ax.set_ylabel(r"$(1-\gamma)\,v_*(s)$")
    ax.set_title("value per step, all discounts")
    ax.set_ylim(-0.3, 10.5)
    ax.legend(frameon=False, fontsize=8)
    # The grids are built once, with an arrow for every state and action: the number of
    # optimal actions changes with γ, and the slider only shows or hides them.
    S, A = env.n_states, int(env.action_space.n)
    grids = (
        gridworld_panel(env, ax=axes[0], values=np.zeros(S)),
        gridworld_panel(env, ax=axes[1], arrows=np.ones((S, A), dtype=bool)),
    )
    axes[1].set_title(r"$\pi_*$ (all optimal actions)")
    # The slider redraws this figure in place (rlcourse.widgets.UPDATE_HOOK).
    fig.slider_update = functools.partial(_show_gamma, fig, sweep=sweep, grids=grids)
    _show_gamma(fig, gamma, sweep=sweep, grids=grids)
    return fig


_TRACKED_STATES = {"A (0, 1)": 1, "B (0, 3)": 3, "corner (4, 4)": 24}


def _show_gamma(
    fig: Figure,
    gamma: float,
    *,
    sweep: Mapping[float, OptimalSolution],
    grids: tuple[GridPanel, GridPanel],
) -> None:
    """Show the solution for ``gamma`` in a figure made by :func:`gamma_figure`."""
    gamma = min(sweep, key=lambda g: abs(g - gamma))
    V, policy = sweep[gamma].V, sweep[gamma].policy
    grid_v, grid_pi = grids
    ax = fig.axes[2]
    # Existing artists only, and the same limits for every γ: the live panel redraws just
    # these over its background (rlcourse.blitting), not both grid axes whole.
    fmt = "{:.1f}" if V.max() < 100 else "{:.0f}"
    update_gridworld(grid_v, values=V, fmt=fmt, title=rf"$v_*$, $\gamma = {gamma:g}$")
    update_gridworld(grid_pi, policy=policy)
    markers = ax.lines[1 : 2 * len(_TRACKED_STATES) : 2]
    for marker, s in zip(markers, _TRACKED_STATES.values(), strict=True):
        marker.set_data([gamma], [(1 - gamma) * V[s]])
    ax.lines[-1].set_xdata([gamma, gamma])
