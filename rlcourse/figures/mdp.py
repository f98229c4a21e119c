r"""Figures for the chapters on the RL problem and on Markov decision processes.

The slider figure :func:`gamma_figure` shows how the discount :math:`\gamma` shapes the value
function of the equiprobable random policy on Sutton & Barto's Example 3.5 gridworld, next to
the discount weights :math:`\gamma^k` and the effective horizon :math:`1/(1-\gamma)` (computed
by :mod:`rlcourse.experiments.mdp`).
:func:`draw_agent_environment_loop` draws the interaction loop of Figure 3.1 and
:func:`draw_cartpole` is a schematic of a CartPole-v1 state, for pages that cannot use
gymnasium's pygame renderer.

References
----------
Sutton & Barto (2018), *Reinforcement Learning: An Introduction*, 2nd ed., §3.3 (discounting,
eq. 3.8), §3.5 (Example 3.5, Figure 3.2) and Example 3.4 (pole balancing).
"""

from __future__ import annotations

import functools

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure
from matplotlib.patches import FancyBboxPatch, Rectangle
from numpy.typing import ArrayLike

from rlcourse.envs.gridworld import GridWorld
from rlcourse.experiments.mdp import discount_weights, effective_horizon, random_policy_values
from rlcourse.plotting import GridPanel, gridworld_panel, update_gridworld

__all__ = [
    "draw_agent_environment_loop",
    "draw_cartpole",
    "gamma_figure",
]

# CartPole-v1's geometry and failure limits (gymnasium.envs.classic_control.cartpole).
_CART_X_LIMIT = 2.4
_POLE_ANGLE_LIMIT = 12 * np.pi / 180
_POLE_LENGTH = 1.0  # gymnasium's `length` is half the pole, 0.5
_VALUE_FMT = "{:.2f}"


def gamma_figure(gamma: float, *, n_weights: int = 120) -> Figure:
    r"""Slider figure: random-policy values and discount weights for one :math:`\gamma`.

    Left, the Example 3.5 gridworld with :math:`v_\pi(s)` of the equiprobable random policy
    printed in each cell (Sutton & Barto, Figure 3.2, at :math:`\gamma = 0.9`). Right, the weight
    :math:`\gamma^k` of the reward :math:`k` steps ahead, with the effective horizon
    :math:`1/(1-\gamma)` marked.

    Parameters
    ----------
    gamma : float
        Discount in [0, 1).
    n_weights : int
        Number of discount weights drawn.

    Returns
    -------
    matplotlib.figure.Figure
    """
    env = GridWorld.example_3_5()
    V = random_policy_values(float(gamma))
    fig, (ax_grid, ax_w) = plt.subplots(
        1, 2, figsize=(9.0, 3.9), layout="constrained", gridspec_kw={"width_ratios": [1, 1.25]}
    )
    grid = gridworld_panel(
        env, ax=ax_grid, values=V, vmin=float(V.min()), vmax=float(V.max()), colorbar=True
    )
    fig.axes[-1].set_ylabel(r"$v_\pi(s)$")
    # One filled staircase instead of n_weights bars: the same picture, ten times faster.
    ax_w.stairs(
        np.zeros(n_weights), np.arange(n_weights + 1) - 0.5, fill=True, color="tab:blue", alpha=0.6
    )
    ax_w.axvline(0.0, color="tab:red", lw=1.5, ls="--")
    ax_w.text(0.0, 0.9, "", color="tab:red", va="top")
    ax_w.set_xlim(-1, n_weights)
    ax_w.set_ylim(0, 1.05)
    ax_w.set_xlabel("steps ahead $k$")
    ax_w.set_ylabel(r"weight of $R_{t+k+1}$ in $G_t$")
    ax_w.set_title(r"discount weights $\gamma^k$: $\sum_k \gamma^k = 1/(1-\gamma)$")
    # The slider redraws this figure in place (rlcourse.widgets.UPDATE_HOOK).
    fig.slider_update = functools.partial(_show_gamma, fig, grid=grid, n_weights=n_weights)
    _show_gamma(fig, gamma, grid=grid, n_weights=n_weights)
    return fig


def _show_gamma(fig: Figure, gamma: float, *, grid: GridPanel, n_weights: int) -> None:
    """Put the values and weights of ``gamma`` into a figure made by :func:`gamma_figure`."""
    ax_w = fig.axes[1]
    V = random_policy_values(float(gamma))
    # Plain text where the numbers change: mathtext is parsed anew for each new string, and
    # that was a quarter of a redraw. The colorbar's label names the values v_pi(s).
    update_gridworld(
        grid,
        values=V,
        fmt=_VALUE_FMT,
        vmin=float(V.min()),
        vmax=float(V.max()),
        title=f"random-policy values, γ = {gamma:g}",
    )

    staircase, line, label = ax_w.patches[0], ax_w.lines[0], ax_w.texts[0]
    staircase.set_data(discount_weights(gamma, n_weights))
    horizon = effective_horizon(gamma)
    line.set_xdata([horizon, horizon])
    # Label beside the line, on whichever side has room.
    right = horizon < 0.6 * n_weights
    label.set_x(horizon + (2 if right else -2))
    label.set_horizontalalignment("left" if right else "right")
    label.set_text(f"1/(1 − γ) = {horizon:.3g}")


def draw_cartpole(
    state: ArrayLike,
    *,
    ax: Axes | None = None,
    action: int | None = None,
    title: str | None = None,
) -> Axes:
    r"""A schematic of a CartPole-v1 state :math:`(x, \dot x, \theta, \dot\theta)`.

    The cart sits at :math:`x` on a track whose failure limits :math:`\pm 2.4` are marked; the
    pole (length 1) leans by :math:`\theta` from the vertical, positive to the right; dashed
    lines show the :math:`\pm 12^\circ` angle limits. An optional arrow shows the push of
    ``action`` (0 left, 1 right). Drawn with matplotlib because gymnasium's renderer needs
    pygame.

    Parameters
    ----------
    state : array_like, shape (4,)
        Cart position, cart velocity, pole angle (rad), pole angular velocity.
    ax : matplotlib.axes.Axes, optional
    action : {0, 1}, optional
    title : str, optional

    Returns
    -------
    matplotlib.axes.Axes
    """
    x, _, theta, _ = (float(v) for v in np.asarray(state, dtype=float))
    if ax is None:
        _, ax = plt.subplots(figsize=(5.0, 2.2), layout="constrained")
    cart_w, cart_h = 0.5, 0.3
    ax.axhline(0, color="0.4", lw=1)
    for edge in (-_CART_X_LIMIT, _CART_X_LIMIT):
        ax.axvline(edge, color="tab:red", lw=1, ls=":")
    ax.add_patch(
        Rectangle((x - cart_w / 2, 0), cart_w, cart_h, facecolor="0.25", edgecolor="black")
    )
    pivot = np.array([x, cart_h])
    for limit in (-_POLE_ANGLE_LIMIT, _POLE_ANGLE_LIMIT):
        tip = pivot + _POLE_LENGTH * np.array([np.sin(limit), np.cos(limit)])
        ax.plot(*np.c_[pivot, tip], color="tab:red", lw=0.8, ls="--", alpha=0.6)
    tip = pivot + _POLE_LENGTH * np.array([np.sin(theta), np.cos(theta)])
    ax.plot(*np.c_[pivot, tip], color="tab:orange", lw=5, solid_capstyle="round")
    ax.plot(*pivot, "o", color="black", ms=4)
    if action is not None:
        direction = 1.0 if int(action) == 1 else -1.0
        start = x - direction * (cart_w / 2 + 0.05)
        ax.annotate(
            "",
            xy=(start, cart_h / 2),
            xytext=(start - direction * 0.5, cart_h / 2),
            arrowprops={"arrowstyle": "-|>", "color": "tab:blue", "lw": 2},
        )
    ax.set_xlim(-_CART_X_LIMIT - 0.3, _CART_X_LIMIT + 0.3)
    ax.set_ylim(-0.1, cart_h + _POLE_LENGTH + 0.15)
    ax.set_aspect("equal")
    ax.set_yticks([])
    ax.set_xlabel("cart position $x$")
    ax.spines[["left", "right", "top"]].set_visible(False)
    if title is not None:
        ax.set_title(title)
    return ax


def draw_agent_environment_loop(*, ax: Axes | None = None) -> Axes:
    r"""The agent–environment interaction loop (Sutton & Barto, Figure 3.1).

    The agent, in state :math:`S_t`, sends an action :math:`A_t` to the environment, which
    answers with a reward :math:`R_{t+1}` and the next state :math:`S_{t+1}`.

    Parameters
    ----------
    ax : matplotlib.axes.Axes, optional

    Returns
    -------
    matplotlib.axes.Axes
    """
    if ax is None:
        _, ax = plt.subplots(figsize=(6.0, 3.2), layout="constrained")
    boxes = {"Agent": (5.0, 4.2, "tab:blue"), "Environment": (5.0, 1.0, "tab:green")}
    for label, (cx, cy, colour) in boxes.items():
        ax.add_patch(
            FancyBboxPatch(
                (cx - 1.6, cy - 0.5),
                3.2,
                1.0,
                boxstyle="round,pad=0.1",
                facecolor=colour,
                alpha=0.25,
                edgecolor=colour,
                lw=1.5,
            )
        )
        ax.text(cx, cy, label, ha="center", va="center", fontsize=13, fontweight="bold")
    line = {"color": "0.15", "lw": 1.6}
    arrow = {"arrowstyle": "-|>", "lw": 1.6, "color": "0.15", "shrinkA": 0, "shrinkB": 0}
    # Action: out of the agent's right side, round and into the environment's right side.
    ax.plot([6.7, 8.5, 8.5], [4.2, 4.2, 1.0], **line)
    ax.annotate("", xy=(6.7, 1.0), xytext=(8.5, 1.0), arrowprops=arrow)
    ax.text(8.65, 2.6, "action\n$A_t$", ha="left", va="center", fontsize=11)
    # State (outer path) and reward (inner path): out of the environment, up into the agent.
    for x, y_env, y_agent, label, side in (
        (1.0, 0.75, 4.4, "state\n$S_{t+1}$", "right"),
        (2.1, 1.25, 4.0, "reward\n$R_{t+1}$", "left"),
    ):
        ax.plot([3.3, x, x], [y_env, y_env, y_agent], **line)
        ax.annotate("", xy=(3.3, y_agent), xytext=(x, y_agent), arrowprops=arrow)
        dx = -0.15 if side == "right" else 0.15
        ax.text(x + dx, 2.6, label, ha=side, va="center", fontsize=11)
    ax.text(5.0, 2.6, "next step:\n$t \\to t + 1$", ha="center", va="center", color="0.35")
    ax.set_xlim(-0.9, 10.2)
    ax.set_ylim(0.1, 5.1)
    ax.set_aspect("equal")
    ax.axis("off")
    ax.set_title("The agent–environment interaction loop")
    return ax
