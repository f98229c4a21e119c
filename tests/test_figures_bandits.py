"""Figures of the exploration chapter draw what they are given, without warnings."""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")

import numpy as np  # noqa: E402
import pytest  # noqa: E402
from matplotlib.figure import Figure  # noqa: E402

from rlcourse import bandits  # noqa: E402
from rlcourse.experiments import bandits as bx  # noqa: E402
from rlcourse.figures import bandits as bf  # noqa: E402
from rlcourse.policies import exponential_schedule, linear_schedule  # noqa: E402

pytestmark = pytest.mark.usefixtures("strict_figures")


@pytest.fixture(scope="module")
def eps_sweep() -> dict:
    return bx.epsilon_sweep((bx.EPSILONS[0], 0.1, bx.EPSILONS[-1]), n_runs=50, n_steps=100)


@pytest.fixture(scope="module")
def tau_sweep() -> dict:
    return bx.temperature_sweep((bx.TEMPERATURES[0], bx.TEMPERATURES[-1]), n_runs=50, n_steps=100)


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
    again = bx.epsilon_sweep((bx.EPSILONS[0], 0.1, bx.EPSILONS[-1]), n_runs=50, n_steps=100)
    for eps in eps_sweep:
        np.testing.assert_array_equal(eps_sweep[eps][0], again[eps][0])


@pytest.mark.parametrize("epsilon", [bx.EPSILONS[0], bx.EPSILONS[-1]])
def test_epsilon_figure_slider_extremes(epsilon: float, eps_sweep: dict) -> None:
    fig = bf.epsilon_figure(epsilon, eps_sweep)
    assert len(fig.axes) == 2
    # The dotted cap: epsilon-greedy selects the best of 10 arms at most 1 - eps + eps/10.
    cap = [ln for ln in fig.axes[1].get_lines() if ln.get_linestyle() == ":"][0]
    assert cap.get_ydata()[0] == pytest.approx(100 * (1 - 0.9 * epsilon))


@pytest.mark.parametrize("temperature", [bx.TEMPERATURES[0], bx.TEMPERATURES[-1]])
def test_temperature_figure_slider_extremes(temperature: float, tau_sweep: dict) -> None:
    fig = bf.temperature_figure(temperature, tau_sweep)
    assert len(fig.axes) == 3
    heights = [p.get_height() for p in fig.axes[0].patches]
    # Two bar groups, each a probability vector over the 5 example actions.
    assert sum(heights[:5]) == pytest.approx(1.0)
    assert sum(heights[5:]) == pytest.approx(1.0)


@pytest.mark.parametrize(
    ("figure", "key", "sweep_fixture"),
    [
        (bf.epsilon_figure, "epsilon", "eps_sweep"),
        (bf.temperature_figure, "temperature", "tau_sweep"),
    ],
)
def test_slider_figures_redrawn_in_place_match_new_figures(
    figure, key: str, sweep_fixture: str, request: pytest.FixtureRequest
) -> None:
    # The live slider keeps one figure and calls its update hook (rlcourse.widgets.LiveFigure):
    # each picture must be the one a new figure with the same layout gives, back and forth.
    import functools
    import io

    import matplotlib.pyplot as plt

    from rlcourse.widgets import FrozenLayout, LiveFigure, render_png

    sweep = request.getfixturevalue(sweep_fixture)
    fn = functools.partial(figure, sweep=sweep)
    live, layout = LiveFigure(fn), FrozenLayout()
    values = list(sweep)
    for value in [values[1], values[0], values[-1], values[1]]:
        kept = plt.imread(io.BytesIO(live.png({key: value})), format="png")
        new = plt.imread(io.BytesIO(render_png(fn, {key: value}, layout=layout)), format="png")
        np.testing.assert_array_equal(kept, new)
    assert live.figure is not None, f"{figure.__name__} has an update hook"


def test_softmax_probabilities_figure() -> None:
    fig = bf.softmax_probabilities_figure(temperatures=[0.01, 1.0, 100.0])
    assert len(fig.axes[0].get_lines()) == bf.EXAMPLE_Q.size + 1


def test_drifting_arm_constant_step_tracks_better() -> None:
    result = bx.drifting_arm(3000, alpha=0.1, drift_std=0.05, seed=1)
    late = slice(1000, None)
    err_avg = np.mean((result.sample_average[late] - result.true[late]) ** 2)
    err_const = np.mean((result.constant[late] - result.true[late]) ** 2)
    # S&B §2.5: on a nonstationary arm the recency-weighted average tracks, 1/n does not.
    assert err_const < err_avg
    assert result.rms_error("constant", 1000) == pytest.approx(np.sqrt(err_const))
    assert result.alpha == 0.1
    assert isinstance(bf.drifting_arm_figure(result), Figure)


def test_drifting_arm_sample_average_is_running_mean() -> None:
    result = bx.drifting_arm(50, drift_std=0.0, reward_std=1.0, seed=3)
    rng = np.random.default_rng(3)
    true = np.cumsum(0.0 * rng.standard_normal(50))
    rewards = true + rng.standard_normal(50)
    np.testing.assert_allclose(
        result.sample_average, np.cumsum(rewards) / np.arange(1, 51), atol=1e-12
    )


def test_parameter_study_figure() -> None:
    values = 2.0 ** np.arange(-3, 1)
    fig = bf.parameter_study_figure({"eps": (values, np.linspace(1, 1.3, 4))})
    assert fig.axes[0].get_xscale() == "log"


@pytest.fixture(scope="module")
def testbed() -> bandits.Testbed:
    return bandits.make_testbed(10, 400, seed=11)


def test_annealed_greedy_finds_the_best_arm_about_a_third_of_the_time(testbed) -> None:
    # S&B §2.3, Figure 2.2: the greedy method "found the optimal action in only approximately
    # one-third of the tasks"; 400 problems give a standard error of about 0.024.
    run = bx.annealed_testbed(0.0, testbed=testbed, n_steps=500, seed=0)
    assert 0.22 < run.frac_optimal[-100:].mean() < 0.45
    np.testing.assert_array_equal(run.parameter, np.zeros(500))


def test_annealed_constant_epsilon_is_run_testbed(testbed) -> None:
    # A constant schedule is run_testbed's constant ε, draw for draw (the peer implementation
    # of both is tested in test_bandits); the optimal fraction is capped by
    # 1 - ε + ε/k = 0.91 (S&B §2.3).
    ours = bx.annealed_testbed(0.1, testbed=testbed, n_steps=500, seed=1)
    reward, optimal = bandits.run_testbed(epsilon=0.1, testbed=testbed, n_steps=500, seed=1)
    np.testing.assert_array_equal(ours.avg_reward, reward)
    np.testing.assert_array_equal(ours.frac_optimal, optimal)
    assert ours.frac_optimal[-200:].mean() < 0.91 + 0.03


def test_annealing_epsilon_to_zero_ends_above_constant_epsilon(testbed) -> None:
    # Exploring hard early and little late (GLIE, S&B §5.4): after the ramp the agent acts
    # almost greedily on well-explored estimates and picks the best arm more often than
    # ε = 0.1 does (S&B Figure 2.2: about 80% after 1000 steps), but it pays early on.
    schedule = linear_schedule(1.0, 0.0, 400)
    run = bx.annealed_testbed(schedule, testbed=testbed, n_steps=800, seed=2)
    constant = bx.annealed_testbed(0.1, testbed=testbed, n_steps=800, seed=2)
    assert run.parameter[0] == 1.0 and run.parameter[-1] == 0.0
    assert run.frac_optimal[-200:].mean() > constant.frac_optimal[-200:].mean() + 0.05
    assert run.avg_reward[:100].mean() < constant.avg_reward[:100].mean() - 0.3


def test_annealing_study_and_figure() -> None:
    runs = bx.annealing_study(
        {
            "eps": ("epsilon_greedy", exponential_schedule(0.5, 0.0, 0.99)),
            "kappa": ("softmax", exponential_schedule(1.0, 0.01, 0.99)),
            "eps 0.1": ("epsilon_greedy", 0.1),
        },
        n_runs=30,
        n_steps=60,
        seed=3,
    )
    assert list(runs) == ["eps", "kappa", "eps 0.1"]  # the caller's order, methods mixed
    assert runs["kappa"].method == "softmax" and runs["kappa"].avg_reward.shape == (60,)
    np.testing.assert_allclose(runs["eps"].parameter, exponential_schedule(0.5, 0.0, 0.99)(
        np.arange(60)))  # fmt: skip
    np.testing.assert_array_equal(runs["eps 0.1"].parameter, np.full(60, 0.1))
    fig = bf.annealing_figure(runs, smooth=5)
    assert len(fig.axes) == 3 and len(fig.axes[2].get_lines()) == 3
    with pytest.raises(ValueError, match="method"):
        bx.annealed_testbed(0.1, method="ucb", testbed=bandits.make_testbed(10, 2, seed=0))
