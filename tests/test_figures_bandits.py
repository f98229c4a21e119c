"""Figures of the exploration chapter draw what they are given, without warnings."""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")

import numpy as np  # noqa: E402
import pytest  # noqa: E402
from matplotlib.figure import Figure  # noqa: E402

from rlcourse import bandits  # noqa: E402
from rlcourse.figures import bandits as bf  # noqa: E402

pytestmark = pytest.mark.usefixtures("strict_figures")


@pytest.fixture(scope="module")
def eps_sweep() -> dict:
    return bf.epsilon_sweep((bf.EPSILONS[0], 0.1, bf.EPSILONS[-1]), n_runs=50, n_steps=100)


@pytest.fixture(scope="module")
def tau_sweep() -> dict:
    return bf.temperature_sweep((bf.TEMPERATURES[0], bf.TEMPERATURES[-1]), n_runs=50, n_steps=100)


def test_testbed_problem_figure() -> None:
    q_star = bandits.make_testbed(10, 1, seed=0).q_star[0]
    fig = bf.testbed_problem_figure(q_star, n_samples=100)
    assert isinstance(fig, Figure)


def test_testbed_figure_panels() -> None:
    curves = {"a": bandits.run_testbed(epsilon=0.1, n_runs=20, n_steps=30, seed=0)}
    fig = bf.testbed_figure(curves, best=1.5, title="t")
    assert len(fig.axes) == 2
    fig = bf.testbed_figure(curves, panels=("optimal",))
    assert len(fig.axes) == 1
    assert fig.axes[0].get_ylim() == (0.0, 100.0)


def test_epsilon_sweep_is_seeded(eps_sweep: dict) -> None:
    again = bf.epsilon_sweep((bf.EPSILONS[0], 0.1, bf.EPSILONS[-1]), n_runs=50, n_steps=100)
    for eps in eps_sweep:
        np.testing.assert_array_equal(eps_sweep[eps][0], again[eps][0])


@pytest.mark.parametrize("epsilon", [bf.EPSILONS[0], bf.EPSILONS[-1]])
def test_epsilon_figure_slider_extremes(epsilon: float, eps_sweep: dict) -> None:
    fig = bf.epsilon_figure(epsilon, eps_sweep)
    assert len(fig.axes) == 2
    # The dotted cap: epsilon-greedy selects the best of 10 arms at most 1 - eps + eps/10.
    cap = [ln for ln in fig.axes[1].get_lines() if ln.get_linestyle() == ":"][0]
    assert cap.get_ydata()[0] == pytest.approx(100 * (1 - 0.9 * epsilon))


@pytest.mark.parametrize("temperature", [bf.TEMPERATURES[0], bf.TEMPERATURES[-1]])
def test_temperature_figure_slider_extremes(temperature: float, tau_sweep: dict) -> None:
    fig = bf.temperature_figure(temperature, tau_sweep)
    assert len(fig.axes) == 3
    heights = [p.get_height() for p in fig.axes[0].patches]
    # Two bar groups, each a probability vector over the 5 example actions.
    assert sum(heights[:5]) == pytest.approx(1.0)
    assert sum(heights[5:]) == pytest.approx(1.0)


def test_softmax_probabilities_figure() -> None:
    fig = bf.softmax_probabilities_figure(temperatures=[0.01, 1.0, 100.0])
    assert len(fig.axes[0].get_lines()) == bf.EXAMPLE_Q.size + 1


def test_drifting_arm_constant_step_tracks_better() -> None:
    result = bf.drifting_arm(3000, alpha=0.1, drift_std=0.05, seed=1)
    late = slice(1000, None)
    err_avg = np.mean((result["sample_average"][late] - result["true"][late]) ** 2)
    err_const = np.mean((result["constant"][late] - result["true"][late]) ** 2)
    # S&B §2.5: on a nonstationary arm the recency-weighted average tracks, 1/n does not.
    assert err_const < err_avg
    assert isinstance(bf.drifting_arm_figure(result), Figure)


def test_drifting_arm_sample_average_is_running_mean() -> None:
    result = bf.drifting_arm(50, drift_std=0.0, reward_std=1.0, seed=3)
    rng = np.random.default_rng(3)
    true = np.cumsum(0.0 * rng.standard_normal(50))
    rewards = true + rng.standard_normal(50)
    np.testing.assert_allclose(
        result["sample_average"], np.cumsum(rewards) / np.arange(1, 51), atol=1e-12
    )


def test_parameter_study_figure() -> None:
    values = 2.0 ** np.arange(-3, 1)
    fig = bf.parameter_study_figure({"eps": (values, np.linspace(1, 1.3, 4))})
    assert fig.axes[0].get_xscale() == "log"
