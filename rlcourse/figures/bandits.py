r"""Figures of the exploration chapter: testbed curves, the ε and temperature sliders, softmax
probabilities, a drifting arm and the parameter study.

The experiments are those of :mod:`rlcourse.experiments.bandits` over :mod:`rlcourse.bandits`;
the selection rules those of :mod:`rlcourse.policies`. Slider figures only draw precomputed
curves.

References
----------
Sutton & Barto (2018), *Reinforcement Learning: An Introduction*, 2nd ed., Chapter 2
(Figures 2.1–2.4 and 2.6).
"""

from __future__ import annotations

import functools
from collections.abc import Mapping, Sequence
from functools import lru_cache

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure
from numpy.typing import ArrayLike

from rlcourse.experiments.bandits import (
    EPSILONS,
    TEMPERATURES,
    AnnealingRun,
    DriftingArm,
    epsilon_sweep,
    temperature_sweep,
)
from rlcourse.policies import epsilon_greedy_probs, softmax_probs
from rlcourse.utils import SeedLike, as_generator

__all__ = [
    "EXAMPLE_Q",
    "annealing_figure",
    "drifting_arm_figure",
    "epsilon_figure",
    "parameter_study_figure",
    "softmax_probabilities_figure",
    "temperature_figure",
    "testbed_figure",
    "testbed_problem_figure",
]
# Action values for the probability panels: a clear best, a close second, a tie, a bad arm.
EXAMPLE_Q = np.array([1.0, 0.8, 0.3, 0.3, -0.5])

Curves = tuple[np.ndarray, np.ndarray]


def _curve_axes(axes: Sequence[Axes], n_steps: int) -> None:
    axes[0].set_ylabel("average reward")
    axes[1].set_ylabel("% optimal action")
    axes[1].set_ylim(0, 100)
    for ax in axes:
        ax.set_xlabel("steps")
        ax.set_xlim(0, n_steps)


def testbed_problem_figure(
    q_star: ArrayLike, *, n_samples: int = 2000, seed: SeedLike = 0
) -> Figure:
    r"""Reward distributions of one bandit problem, :math:`\mathcal N(q_*(a), 1)` per arm.

    Sutton & Barto (2018), *Reinforcement Learning: An Introduction*, 2nd ed., Figure 2.1.

    Parameters
    ----------
    q_star : array_like, shape (k,)
        True action values of the problem.
    n_samples : int
        Rewards drawn per arm for the violins.
    seed : int, numpy.random.Generator or None

    Returns
    -------
    matplotlib.figure.Figure
    """
    q_star = np.asarray(q_star, dtype=float)
    k = q_star.size
    samples = q_star[:, None] + as_generator(seed).standard_normal((k, n_samples))
    fig, ax = plt.subplots(figsize=(7.0, 3.4), layout="constrained")
    parts = ax.violinplot(list(samples), positions=np.arange(1, k + 1), showextrema=False)
    for body in parts["bodies"]:
        body.set_facecolor("0.7")
        body.set_alpha(0.8)
    ax.scatter(np.arange(1, k + 1), q_star, color="black", s=18, zorder=3)
    for a, q in enumerate(q_star, start=1):
        ax.text(a + 0.12, q, rf"$q_*({a})$", fontsize=8, va="center")
    ax.axhline(0, color="0.5", lw=0.6, ls="--")
    ax.set_xticks(np.arange(1, k + 1))
    ax.set_xlabel("action")
    ax.set_ylabel("reward distribution")
    ax.set_title(r"One problem of the 10-armed testbed: $R \sim \mathcal{N}(q_*(a), 1)$")
    return fig


def testbed_figure(
    curves: Mapping[str, Curves],
    *,
    title: str | None = None,
    best: float | None = None,
    panels: Sequence[str] = ("reward", "optimal"),
) -> Figure:
    r"""Average reward and % optimal action against steps, one line per method.

    The layout of Sutton & Barto (2018), *Reinforcement Learning: An Introduction*, 2nd ed.,
    Figures 2.2–2.4.

    Parameters
    ----------
    curves : mapping of label to (avg_reward, frac_optimal)
        As returned by :func:`rlcourse.bandits.run_testbed`.
    title : str, optional
    best : float, optional
        Average reward of always taking the best arm, drawn as a dotted line.
    panels : sequence of {"reward", "optimal"}
        Which panels to draw, in order.

    Returns
    -------
    matplotlib.figure.Figure
    """
    fig, axes = plt.subplots(
        1, len(panels), figsize=(5.2 * len(panels), 3.4), layout="constrained", squeeze=False
    )
    n_steps = 0
    for ax, panel in zip(axes[0], panels, strict=True):
        for label, (reward, optimal) in curves.items():
            y = reward if panel == "reward" else 100 * np.asarray(optimal)
            ax.plot(np.arange(1, len(y) + 1), y, lw=1.0, label=label)
            n_steps = max(n_steps, len(y))
        ax.set_xlabel("steps")
        if panel == "reward":
            ax.set_ylabel("average reward")
            if best is not None:
                ax.axhline(best, color="0.4", lw=0.8, ls=":")
                ax.text(
                    max(len(r) for r, _ in curves.values()),
                    best,
                    r"best possible, $\mathbb{E}[\max_a q_*(a)]$ ",
                    ha="right",
                    va="bottom",
                    fontsize=8,
                    color="0.3",
                )
                ax.set_ylim(top=max(ax.get_ylim()[1], best + 0.15))
        else:
            ax.set_ylabel("% optimal action")
            ax.set_ylim(0, 100)
        ax.set_xlim(0, n_steps)
    axes[0, 0].legend(frameon=False, fontsize=9)
    if title is not None:
        fig.suptitle(title)
    return fig


# ---------------------------------------------------------------- ε slider
@lru_cache(maxsize=1)
def _default_epsilon_sweep() -> dict[float, Curves]:
    return epsilon_sweep(EPSILONS)


def _highlight(
    axes: Sequence[Axes],
    sweep: Mapping[float, Curves],
    chosen: float,
    baseline: float | None,
    name: str,
    colour: str,
) -> None:
    """Style the sweep's curves (the first lines of each axes, in the sweep's order) for
    ``chosen``: in colour, ``baseline`` dashed, the others grey."""
    for ax in axes:
        for value, line in zip(sweep, ax.lines, strict=False):
            if value == chosen:
                line.set(color=colour, lw=1.6, ls="-", label=f"{name} = {value:g}", zorder=3)
            elif baseline is not None and value == baseline:
                line.set(color="0.2", lw=1.0, ls="--", label=f"{name} = {value:g}", zorder=2)
            else:
                line.set(color="0.75", lw=0.6, ls="-", label="_grey", zorder=1)


def _sweep_lines(axes: Sequence[Axes], sweep: Mapping[float, Curves]) -> None:
    """One line per value of the sweep in each axes: average reward, then % optimal."""
    for reward, optimal in sweep.values():
        for ax, y in zip(axes, (reward, 100 * optimal), strict=True):
            ax.plot(np.arange(1, len(y) + 1), y)


def epsilon_figure(epsilon: float, sweep: Mapping[float, Curves] | None = None) -> Figure:
    r"""The ε slider: the testbed curves of ε-greedy for one ε against greedy (ε = 0).

    Parameters
    ----------
    epsilon : float
        A key of ``sweep`` (the nearest one is used).
    sweep : mapping, optional
        From :func:`rlcourse.experiments.bandits.epsilon_sweep`; the default sweep over
        ``EPSILONS`` (500 runs) is computed once and cached when omitted.

    Returns
    -------
    matplotlib.figure.Figure
    """
    sweep = _default_epsilon_sweep() if sweep is None else sweep
    fig, axes = plt.subplots(1, 2, figsize=(10.4, 3.4), layout="constrained")
    _sweep_lines(axes, sweep)
    _curve_axes(axes, len(next(iter(sweep.values()))[0]))
    axes[1].axhline(100.0, color="tab:red", lw=0.8, ls=":")  # the cap, placed by _show_epsilon
    # The slider redraws this figure in place (rlcourse.widgets.UPDATE_HOOK).
    fig.slider_update = functools.partial(_show_epsilon, fig, sweep=sweep)
    _show_epsilon(fig, epsilon, sweep=sweep)
    return fig


def _show_epsilon(fig: Figure, epsilon: float, *, sweep: Mapping[float, Curves]) -> None:
    """Highlight ``epsilon`` in a figure made by :func:`epsilon_figure`."""
    chosen = min(sweep, key=lambda e: abs(e - epsilon))
    baseline = min(sweep) if min(sweep) != chosen else None
    axes = fig.axes
    _highlight(axes, sweep, chosen, baseline, r"$\varepsilon$", "tab:red")
    k = 10
    # ε-greedy picks the best arm at most 1 - ε + ε/k of the time, even when it knows it.
    cap = 100 * (1 - chosen + chosen / k)
    axes[1].lines[len(sweep)].set_ydata([cap, cap])
    axes[0].legend(frameon=False, fontsize=9, loc="lower right")
    fig.suptitle(
        rf"$\varepsilon$-greedy, sample averages, $\varepsilon = {chosen:g}$ "
        rf"(grey: the other $\varepsilon$; dotted: cap $1-\varepsilon+\varepsilon/k$)",
        fontsize=10,
    )


# ---------------------------------------------------------------- temperature slider
@lru_cache(maxsize=1)
def _default_temperature_sweep() -> dict[float, Curves]:
    return temperature_sweep(TEMPERATURES)


def temperature_figure(
    temperature: float,
    sweep: Mapping[float, Curves] | None = None,
    q: ArrayLike = EXAMPLE_Q,
) -> Figure:
    r"""The temperature slider: softmax probabilities for fixed ``q``, and the testbed curve.

    Left, :math:`\pi(a) = e^{q(a)/\kappa} / \sum_b e^{q(b)/\kappa}` for the chosen :math:`\kappa`
    beside ε-greedy's probabilities (ε = 0.1) for the same values; right, % optimal action of
    softmax selection on the testbed at every temperature of ``sweep``, the chosen one in
    colour.

    Parameters
    ----------
    temperature : float
        A key of ``sweep`` (the nearest one is used).
    sweep : mapping, optional
        From :func:`rlcourse.experiments.bandits.temperature_sweep`; computed once and
        cached when omitted.
    q : array_like, shape (A,)
        Action values for the left panel.

    Returns
    -------
    matplotlib.figure.Figure
    """
    sweep = _default_temperature_sweep() if sweep is None else sweep
    q = np.asarray(q, dtype=float)
    fig, axes = plt.subplots(
        1, 3, figsize=(13.0, 3.4), layout="constrained", gridspec_kw={"width_ratios": [0.8, 1, 1]}
    )
    x = np.arange(q.size)
    axes[0].bar(x - 0.2, np.zeros(q.size), width=0.4, color="tab:purple")  # see _show_temperature
    axes[0].bar(
        x + 0.2,
        epsilon_greedy_probs(q, 0.1),
        width=0.4,
        color="0.7",
        label=r"$\varepsilon$-greedy, $\varepsilon = 0.1$",
    )
    axes[0].set_xticks(x, [f"{v:+.1f}" for v in q])
    axes[0].set_xlabel("action value $q(a)$")
    axes[0].set_ylabel(r"$\pi(a)$")
    axes[0].set_ylim(0, 1)
    axes[0].set_title("selection probabilities", fontsize=10)
    _sweep_lines(axes[1:], sweep)
    _curve_axes(axes[1:], len(next(iter(sweep.values()))[0]))
    axes[1].set_title("softmax on the testbed (grey: other $\\kappa$)", fontsize=10)
    # The slider redraws this figure in place (rlcourse.widgets.UPDATE_HOOK).
    fig.slider_update = functools.partial(_show_temperature, fig, sweep=sweep, q=q)
    _show_temperature(fig, temperature, sweep=sweep, q=q)
    return fig


def _show_temperature(
    fig: Figure, temperature: float, *, sweep: Mapping[float, Curves], q: np.ndarray
) -> None:
    """Highlight ``temperature`` in a figure made by :func:`temperature_figure`."""
    chosen = min(sweep, key=lambda t: abs(t - temperature))
    axes = fig.axes
    softmax_bars = axes[0].containers[0]
    for bar, p in zip(softmax_bars, softmax_probs(q, chosen), strict=True):
        bar.set_height(p)
    softmax_bars.set_label(rf"softmax, $\kappa = {chosen:g}$")
    axes[0].legend(frameon=False, fontsize=8, loc="upper right")
    _highlight(axes[1:], sweep, chosen, None, r"$\kappa$", "tab:purple")
    axes[1].legend(frameon=False, fontsize=9, loc="lower right")


def softmax_probabilities_figure(
    q: ArrayLike = EXAMPLE_Q, temperatures: ArrayLike | None = None
) -> Figure:
    r"""Softmax action probabilities as a function of the temperature :math:`\kappa`.

    Parameters
    ----------
    q : array_like, shape (A,)
    temperatures : array_like, optional
        Default: 200 values from 0.01 to 100, log-spaced.

    Returns
    -------
    matplotlib.figure.Figure
    """
    q = np.asarray(q, dtype=float)
    taus = np.logspace(-2, 2, 200) if temperatures is None else np.asarray(temperatures)
    probs = np.array([softmax_probs(q, tau) for tau in taus])
    fig, ax = plt.subplots(figsize=(6.5, 3.5), layout="constrained")
    styles = ["-", "--", "-.", ":", "-"]
    for a in range(q.size):
        ax.semilogx(
            taus, probs[:, a], lw=1.5, ls=styles[a % len(styles)], label=f"$q = {q[a]:+.1f}$"
        )
    ax.axhline(1 / q.size, color="0.5", lw=0.7, ls=":")
    ax.text(taus[-1], 1 / q.size, "uniform ", ha="right", va="bottom", fontsize=8, color="0.4")
    ax.set_xlabel(r"temperature $\kappa$")
    ax.set_ylabel(r"$\pi(a)$")
    ax.set_ylim(0, 1.02)
    ax.set_title(r"Softmax selection: greedy as $\kappa \to 0$, uniform as $\kappa \to \infty$")
    ax.legend(frameon=False, fontsize=8, title="action", title_fontsize=8)
    return fig


# ---------------------------------------------------------------- nonstationarity
def drifting_arm_figure(result: DriftingArm) -> Figure:
    """Plot a drifting arm's true value and the two estimates.

    Parameters
    ----------
    result : rlcourse.experiments.bandits.DriftingArm
        As returned by :func:`rlcourse.experiments.bandits.drifting_arm`.

    Returns
    -------
    matplotlib.figure.Figure
    """
    fig, ax = plt.subplots(figsize=(7.5, 3.4), layout="constrained")
    n = np.arange(1, len(result.true) + 1)
    ax.plot(n, result.true, color="black", lw=1.8, label=r"true value $q_n$")
    ax.plot(
        n,
        result.sample_average,
        color="tab:blue",
        lw=1.1,
        label=r"sample average, $\alpha_n = 1/n$",
    )
    ax.plot(
        n,
        result.constant,
        color="tab:orange",
        lw=1.1,
        label=rf"constant $\alpha = {result.alpha:g}$",
    )
    ax.set_xlabel("reward $n$")
    ax.set_ylabel("value")
    ax.set_title("One drifting arm: a constant step size tracks it, sample averages freeze")
    ax.legend(frameon=False, fontsize=9)
    return fig


# ---------------------------------------------------------------- parameter study
def parameter_study_figure(
    studies: Mapping[str, tuple[ArrayLike, ArrayLike]], *, n_steps: int = 1000
) -> Figure:
    r"""Average reward over the first ``n_steps`` steps against each method's parameter.

    Sutton & Barto (2018), *Reinforcement Learning: An Introduction*, 2nd ed., Figure 2.6: the
    x axis is logarithmic (powers of two) and shared by ε, α, c and :math:`Q_0`.

    Parameters
    ----------
    studies : mapping of label to (values, average rewards)
        E.g. from :func:`rlcourse.bandits.parameter_study`.
    n_steps : int
        Only for the axis label.

    Returns
    -------
    matplotlib.figure.Figure
    """
    fig, ax = plt.subplots(figsize=(7.0, 3.8), layout="constrained")
    lo, hi = np.inf, -np.inf
    for label, (values, scores) in studies.items():
        values = np.asarray(values, dtype=float)
        ax.plot(values, scores, marker="o", ms=4, lw=1.4, label=label)
        lo, hi = min(lo, values.min()), max(hi, values.max())
    ax.set_xscale("log", base=2)
    ticks = 2.0 ** np.arange(np.floor(np.log2(lo)), np.ceil(np.log2(hi)) + 1)
    ax.set_xticks(ticks, [f"1/{int(round(1 / t))}" if t < 1 else f"{t:g}" for t in ticks])
    ax.set_xlabel(r"$\varepsilon$   $\alpha$   $c$   $Q_0$")
    ax.set_ylabel(f"average reward over first {n_steps} steps")
    ax.set_title("Parameter study of the bandit methods")
    ax.legend(frameon=False, fontsize=9)
    return fig


# ---------------------------------------------------------------- annealing
def annealing_figure(runs: Mapping[str, AnnealingRun], *, smooth: int = 20) -> Figure:
    """Schedules (left) and the % optimal action they reach on the testbed (right).

    Parameters
    ----------
    runs : mapping of label to rlcourse.experiments.bandits.AnnealingRun
        As returned by :func:`rlcourse.experiments.bandits.annealing_study`; ε-greedy runs
        and softmax runs get one schedule panel each.
    smooth : int
        Moving-average window of the % optimal curves.

    Returns
    -------
    matplotlib.figure.Figure
    """
    fig, axes = plt.subplots(
        1, 3, figsize=(14.0, 3.5), layout="constrained", gridspec_kw={"width_ratios": [1, 1, 1.5]}
    )
    panels = {"epsilon_greedy": axes[0], "softmax": axes[1]}
    kernel = np.ones(smooth) / smooth
    for label, run in runs.items():
        t = np.arange(1, len(run.parameter) + 1)
        (line,) = panels[run.method].plot(t, run.parameter, lw=1.5, label=label)
        y = 100 * np.convolve(run.frac_optimal, kernel, mode="valid")
        axes[2].plot(
            t[smooth - 1 :], y, lw=1.3, color=line.get_color(), label=label,
            ls="-" if run.method == "epsilon_greedy" else "--",
        )  # fmt: skip
    axes[0].set_ylabel(r"$\varepsilon_t$")
    axes[0].set_title(r"$\varepsilon$-greedy: $\varepsilon$ over time", fontsize=10)
    axes[1].set_ylabel(r"$\kappa_t$")
    axes[1].set_yscale("log")
    axes[1].set_title(r"softmax: temperature $\kappa$ over time", fontsize=10)
    for ax in axes[:2]:
        ax.set_xlabel("step $t$")
        ax.legend(frameon=False, fontsize=8)
    axes[2].set_xlabel("step $t$")
    axes[2].set_ylabel(f"% optimal action ({smooth}-step average)")
    axes[2].set_ylim(0, 100)
    axes[2].set_title("on the testbed (solid: ε-greedy, dashed: softmax)", fontsize=10)
    axes[2].legend(frameon=False, fontsize=7, loc="lower right")
    return fig
