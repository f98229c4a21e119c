r"""Figures of the exploration chapter: testbed curves, the ε and temperature sliders, softmax
probabilities, a drifting arm and the parameter study.

The experiments are those of :mod:`rlcourse.bandits`; the selection rules those of
:mod:`rlcourse.policies`. Slider figures only draw precomputed curves.

References
----------
Sutton & Barto (2018), *Reinforcement Learning: An Introduction*, 2nd ed., Chapter 2
(Figures 2.1–2.4 and 2.6).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from functools import lru_cache

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure
from numpy.typing import ArrayLike

from rlcourse.bandits import make_testbed, run_testbed
from rlcourse.policies import epsilon_greedy_probs, softmax_probs
from rlcourse.utils import SeedLike, as_generator

__all__ = [
    "EPSILONS",
    "EXAMPLE_Q",
    "TEMPERATURES",
    "drifting_arm",
    "drifting_arm_figure",
    "epsilon_figure",
    "epsilon_sweep",
    "parameter_study_figure",
    "softmax_probabilities_figure",
    "temperature_figure",
    "temperature_sweep",
    "testbed_figure",
    "testbed_problem_figure",
]

EPSILONS = (0.0, 0.01, 0.02, 0.05, 0.1, 0.2, 0.3, 0.5)
TEMPERATURES = (0.01, 0.03, 0.1, 0.2, 0.3, 0.5, 1.0, 2.0)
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
def epsilon_sweep(
    epsilons: Sequence[float] = EPSILONS,
    *,
    n_runs: int = 500,
    n_steps: int = 1000,
    seed: SeedLike = 0,
) -> dict[float, Curves]:
    r"""ε-greedy with sample averages on one testbed, for every ε in ``epsilons``.

    All ε share the same problems (common random numbers), so differences between curves are
    due to ε, not to the draw of the testbed (Sutton & Barto (2018), §2.3).

    Parameters
    ----------
    epsilons : sequence of float
    n_runs, n_steps : int
        Problems and steps, as in :func:`rlcourse.bandits.run_testbed`.
    seed : int, numpy.random.Generator or None

    Returns
    -------
    dict
        ``epsilon -> (avg_reward (n_steps,), frac_optimal (n_steps,))``.
    """
    rng = as_generator(seed)
    testbed = make_testbed(10, n_runs, rng)
    return {
        float(eps): run_testbed(epsilon=float(eps), testbed=testbed, n_steps=n_steps, seed=rng)
        for eps in epsilons
    }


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
    for value, (reward, optimal) in sweep.items():
        ys = (reward, 100 * optimal)
        for ax, y in zip(axes, ys, strict=True):
            x = np.arange(1, len(y) + 1)
            if value == chosen:
                ax.plot(x, y, color=colour, lw=1.6, label=f"{name} = {value:g}", zorder=3)
            elif baseline is not None and value == baseline:
                ax.plot(x, y, color="0.2", lw=1.0, ls="--", label=f"{name} = {value:g}", zorder=2)
            else:
                ax.plot(x, y, color="0.75", lw=0.6, zorder=1)


def epsilon_figure(epsilon: float, sweep: Mapping[float, Curves] | None = None) -> Figure:
    r"""The ε slider: the testbed curves of ε-greedy for one ε against greedy (ε = 0).

    Parameters
    ----------
    epsilon : float
        A key of ``sweep`` (the nearest one is used).
    sweep : mapping, optional
        From :func:`epsilon_sweep`; the default sweep over ``EPSILONS`` (500 runs) is computed
        once and cached when omitted.

    Returns
    -------
    matplotlib.figure.Figure
    """
    sweep = _default_epsilon_sweep() if sweep is None else sweep
    chosen = min(sweep, key=lambda e: abs(e - epsilon))
    baseline = min(sweep) if min(sweep) != chosen else None
    fig, axes = plt.subplots(1, 2, figsize=(10.4, 3.4), layout="constrained")
    _highlight(axes, sweep, chosen, baseline, r"$\varepsilon$", "tab:red")
    n_steps = len(next(iter(sweep.values()))[0])
    _curve_axes(axes, n_steps)
    k = 10
    # ε-greedy picks the best arm at most 1 - ε + ε/k of the time, even when it knows it.
    axes[1].axhline(100 * (1 - chosen + chosen / k), color="tab:red", lw=0.8, ls=":")
    axes[0].legend(frameon=False, fontsize=9, loc="lower right")
    fig.suptitle(
        rf"$\varepsilon$-greedy, sample averages, $\varepsilon = {chosen:g}$ "
        rf"(grey: the other $\varepsilon$; dotted: cap $1-\varepsilon+\varepsilon/k$)",
        fontsize=10,
    )
    return fig


# ---------------------------------------------------------------- temperature slider
def temperature_sweep(
    temperatures: Sequence[float] = TEMPERATURES,
    *,
    n_runs: int = 500,
    n_steps: int = 1000,
    seed: SeedLike = 0,
) -> dict[float, Curves]:
    r"""Softmax selection on sample averages, for every temperature, on one common testbed.

    Parameters
    ----------
    temperatures : sequence of float
        :math:`\tau > 0`.
    n_runs, n_steps : int
    seed : int, numpy.random.Generator or None

    Returns
    -------
    dict
        ``temperature -> (avg_reward, frac_optimal)``.
    """
    rng = as_generator(seed)
    testbed = make_testbed(10, n_runs, rng)
    return {
        float(tau): run_testbed(
            "softmax", temperature=float(tau), testbed=testbed, n_steps=n_steps, seed=rng
        )
        for tau in temperatures
    }


@lru_cache(maxsize=1)
def _default_temperature_sweep() -> dict[float, Curves]:
    return temperature_sweep(TEMPERATURES)


def temperature_figure(
    temperature: float,
    sweep: Mapping[float, Curves] | None = None,
    q: ArrayLike = EXAMPLE_Q,
) -> Figure:
    r"""The temperature slider: softmax probabilities for fixed ``q``, and the testbed curve.

    Left, :math:`\pi(a) = e^{q(a)/\tau} / \sum_b e^{q(b)/\tau}` for the chosen :math:`\tau`
    beside ε-greedy's probabilities (ε = 0.1) for the same values; right, % optimal action of
    softmax selection on the testbed at every temperature of ``sweep``, the chosen one in
    colour.

    Parameters
    ----------
    temperature : float
        A key of ``sweep`` (the nearest one is used).
    sweep : mapping, optional
        From :func:`temperature_sweep`; computed once and cached when omitted.
    q : array_like, shape (A,)
        Action values for the left panel.

    Returns
    -------
    matplotlib.figure.Figure
    """
    sweep = _default_temperature_sweep() if sweep is None else sweep
    chosen = min(sweep, key=lambda t: abs(t - temperature))
    q = np.asarray(q, dtype=float)
    fig, axes = plt.subplots(
        1, 3, figsize=(13.0, 3.4), layout="constrained", gridspec_kw={"width_ratios": [0.8, 1, 1]}
    )
    x = np.arange(q.size)
    axes[0].bar(
        x - 0.2,
        softmax_probs(q, chosen),
        width=0.4,
        color="tab:purple",
        label=rf"softmax, $\tau = {chosen:g}$",
    )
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
    axes[0].legend(frameon=False, fontsize=8, loc="upper right")
    axes[0].set_title("selection probabilities", fontsize=10)
    _highlight(axes[1:], sweep, chosen, None, r"$\tau$", "tab:purple")
    n_steps = len(next(iter(sweep.values()))[0])
    _curve_axes(axes[1:], n_steps)
    axes[1].legend(frameon=False, fontsize=9, loc="lower right")
    axes[1].set_title("softmax on the testbed (grey: other $\\tau$)", fontsize=10)
    return fig


def softmax_probabilities_figure(
    q: ArrayLike = EXAMPLE_Q, temperatures: ArrayLike | None = None
) -> Figure:
    r"""Softmax action probabilities as a function of the temperature :math:`\tau`.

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
    ax.set_xlabel(r"temperature $\tau$")
    ax.set_ylabel(r"$\pi(a)$")
    ax.set_ylim(0, 1.02)
    ax.set_title(r"Softmax selection: greedy as $\tau \to 0$, uniform as $\tau \to \infty$")
    ax.legend(frameon=False, fontsize=8, title="action", title_fontsize=8)
    return fig


# ---------------------------------------------------------------- nonstationarity
def drifting_arm(
    n_steps: int = 2000,
    *,
    alpha: float = 0.1,
    drift_std: float = 0.05,
    reward_std: float = 1.0,
    seed: SeedLike = 0,
) -> dict[str, np.ndarray]:
    r"""Estimate one arm whose true value drifts, by sample averages and by a constant α.

    Both estimators use the incremental rule (Sutton & Barto (2018), *Reinforcement Learning:
    An Introduction*, 2nd ed., §2.4–§2.5, eqs. 2.3 and 2.5)

    .. math::

        Q_{n+1} = Q_n + \alpha_n\,[R_n - Q_n], \qquad
        \alpha_n = 1/n \ \text{or}\ \alpha_n = \alpha,

    on the same rewards :math:`R_n \sim \mathcal N(q_n, \sigma^2)`, with the true value a
    Gaussian random walk :math:`q_{n+1} = q_n + \mathcal N(0, \text{drift\_std}^2)`, so the
    sample average weighs all past rewards equally and the constant step size weighs the
    reward of :math:`i` steps ago by :math:`\alpha(1-\alpha)^i`.

    Parameters
    ----------
    n_steps : int
    alpha : float
        The constant step size.
    drift_std : float
        Standard deviation of the random walk's step.
    reward_std : float
        Standard deviation of the reward noise.
    seed : int, numpy.random.Generator or None

    Returns
    -------
    dict of numpy.ndarray, each of shape (n_steps,)
        ``"true"``, ``"sample_average"``, ``"constant"``: the true value and both estimates
        after each reward; ``"alpha"``: the step size (a 0-d array), for the legend.
    """
    rng = as_generator(seed)
    true = np.cumsum(drift_std * rng.standard_normal(n_steps))
    rewards = true + reward_std * rng.standard_normal(n_steps)
    q_avg = np.empty(n_steps)
    q_const = np.empty(n_steps)
    avg = const = 0.0
    # The update is sequential by nature (each estimate needs the last); n_steps is small.
    for n, r in enumerate(rewards, start=1):
        avg += (r - avg) / n
        const += alpha * (r - const)
        q_avg[n - 1], q_const[n - 1] = avg, const
    return {"true": true, "sample_average": q_avg, "constant": q_const, "alpha": np.array(alpha)}


def drifting_arm_figure(result: Mapping[str, np.ndarray]) -> Figure:
    """Plot :func:`drifting_arm`'s true value and the two estimates.

    Parameters
    ----------
    result : mapping
        As returned by :func:`drifting_arm`.

    Returns
    -------
    matplotlib.figure.Figure
    """
    fig, ax = plt.subplots(figsize=(7.5, 3.4), layout="constrained")
    n = np.arange(1, len(result["true"]) + 1)
    ax.plot(n, result["true"], color="black", lw=1.8, label=r"true value $q_n$")
    ax.plot(
        n,
        result["sample_average"],
        color="tab:blue",
        lw=1.1,
        label=r"sample average, $\alpha_n = 1/n$",
    )
    ax.plot(
        n,
        result["constant"],
        color="tab:orange",
        lw=1.1,
        label=rf"constant $\alpha = {float(result['alpha']):g}$",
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
