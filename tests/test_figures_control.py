"""Figures of the TD-control chapter: right numbers, a Figure at every slider value."""

from __future__ import annotations

import io

import matplotlib

matplotlib.use("Agg")

import numpy as np  # noqa: E402
import pytest  # noqa: E402
from matplotlib.figure import Figure  # noqa: E402

from rlcourse.envs.windy import WindyGridWorld  # noqa: E402
from rlcourse.experiments import control as ctl  # noqa: E402
from rlcourse.figures import control as figs  # noqa: E402

# A short cliff run keeps the file fast; the chapter uses 500 episodes.
SHORT = 60


pytestmark = pytest.mark.usefixtures("strict_figures")


def test_q_learning_finds_the_optimal_cliff_path() -> None:
    # Example 6.6: Q-learning's greedy policy walks the edge of the cliff, 13 steps, -13.
    run = ctl.cliff_run("Q-learning", 0.1, 0)
    assert isinstance(run, ctl.CliffRun)
    returns, path, total = run.returns, run.path, run.path_return
    assert total == -13.0
    assert path[0] == 36 and path[-1] == 47 and len(path) == 14
    assert returns.shape == (500,)
    with pytest.raises(ValueError):
        returns[0] = 0.0
    # SARSA's online return over the second half is better than Q-learning's (same seed).
    sarsa_returns = ctl.cliff_run("SARSA", 0.1, 0).returns
    assert sarsa_returns[250:].mean() > returns[250:].mean()


def test_cliff_run_is_cached_and_seeded() -> None:
    a = ctl.cliff_run("SARSA", 0.05, 1, n_episodes=SHORT)
    assert ctl.cliff_run("SARSA", 0.05, 1, n_episodes=SHORT) is a
    b = ctl.cliff_run("SARSA", 0.05, 2, n_episodes=SHORT)
    assert not np.array_equal(a.returns, b.returns)


def test_cliff_study_stacks_runs() -> None:
    study = ctl.cliff_study(0.1, 2, n_episodes=SHORT, methods=("SARSA", "Expected SARSA"))
    assert set(study) == {"SARSA", "Expected SARSA"}
    assert study["SARSA"].returns.shape == (2, SHORT)
    assert len(study["SARSA"].paths) == 2 and study["SARSA"].path_returns.shape == (2,)
    late = study["SARSA"].returns[:, SHORT // 2 :].mean()
    assert study["SARSA"].late_return() == pytest.approx(late)


def test_plot_cliff_paths_counts_paths_that_reach_the_goal() -> None:
    good = np.array([36, 24, 25, 26, 27, 28, 29, 30, 31, 32, 33, 34, 35, 47])
    looping = np.array([36, 24, 24, 24])
    ax = figs.plot_cliff_paths({"SARSA": [good, looping]}, title="t")
    labels = [text.get_text() for text in ax.get_legend().get_texts()]
    assert labels == ["SARSA: 1/2 reach G"]
    ax.figure.savefig(io.BytesIO(), format="png")


@pytest.mark.parametrize("epsilon", [ctl.CLIFF_EPSILONS[0], ctl.CLIFF_EPSILONS[-1]])
def test_cliff_figure_at_slider_extremes(epsilon: float) -> None:
    fig = figs.cliff_figure(epsilon, n_runs=1, n_episodes=SHORT)
    assert isinstance(fig, Figure)
    assert len(fig.axes) == 3
    fig.savefig(io.BytesIO(), format="png")


def test_cliff_figure_redrawn_in_place_matches_new_figures() -> None:
    # The live slider keeps one figure and calls its update hook (rlcourse.widgets.LiveFigure):
    # each picture must be the one a new figure with the same layout gives, back and forth.
    # Two runs of SHORT episodes: SARSA's greedy paths reach G in 0 (ε = 0.05), 2 (ε = 0.3)
    # and 1 (ε = 0) runs, so the hook hides and shows path lines both ways.
    import functools

    import matplotlib.pyplot as plt

    from rlcourse.widgets import FrozenLayout, LiveFigure, render_png

    fn = functools.partial(figs.cliff_figure, n_runs=2, n_episodes=SHORT)
    live, layout = LiveFigure(fn), FrozenLayout()
    eps = ctl.CLIFF_EPSILONS
    for epsilon in [eps[2], eps[-1], eps[0], eps[2]]:
        kept = plt.imread(io.BytesIO(live.png({"epsilon": epsilon})), format="png")
        new = plt.imread(io.BytesIO(render_png(fn, {"epsilon": epsilon}, layout=layout)))
        np.testing.assert_array_equal(kept, new)
        assert live.figure is not None, "cliff_figure has an update hook"
        study = ctl.cliff_study(epsilon, 2, n_episodes=SHORT)
        reached = sum(int(p[-1]) == 47 for d in study.values() for p in d.paths)
        shown = [
            ln for ln in live.figure.axes[1].lines if ln.get_visible() and len(ln.get_xdata())
        ]
        assert len(shown) == reached


def test_cliff_figure_rejects_other_epsilons() -> None:
    with pytest.raises(ValueError, match="epsilon must be one of"):
        figs.cliff_figure(0.5, n_runs=1, n_episodes=SHORT)


def test_windy_runs_and_plot() -> None:
    runs = ctl.windy_runs(n_runs=2, n_episodes=30)
    assert len(runs) == 2
    run = runs[0]
    Q, stats, path, total = run.Q, run.stats, run.path, run.greedy_return
    assert run.loops == (total <= -100)
    assert Q.shape == (70, 4) and stats.lengths.shape == (30,)
    # Every reward is -1: an episode's return is minus its length.
    np.testing.assert_array_equal(stats.returns, -stats.lengths)
    assert path[0] == 30 and total <= -15  # nothing beats the 15-step optimum (Example 6.5)
    ax = figs.plot_windy(WindyGridWorld(), path, title="t")
    assert ax.get_title() == "t"
    ax.figure.savefig(io.BytesIO(), format="png")


def test_first_episode_q_one_step_against_traces() -> None:
    # With Q = 0, the first episode is the same random walk for every lambda (same seed):
    # SARSA(0) changes only the last pair, to alpha * 1; SARSA(0.9) changes every pair taken.
    q0 = ctl.first_episode_q(0.0, n=5, seed=3)
    q9 = ctl.first_episode_q(0.9, n=5, seed=3)
    assert np.count_nonzero(q0) == 1 and q0.max() == pytest.approx(0.5)
    assert np.count_nonzero(q9) > 1 and q9.max() == pytest.approx(0.5)
    ax = figs.plot_first_episode(q9, 5, title="t")
    assert "pairs changed" in ax.get_xlabel()
    ax.figure.savefig(io.BytesIO(), format="png")


def test_trace_speedup_shares_the_first_episode() -> None:
    speed = ctl.trace_speedup(n=5, n_runs=2, n_episodes=4)
    assert list(speed) == ["SARSA(0)", "SARSA(0.9)", "Watkins Q(0)", "Watkins Q(0.9)"]
    first = np.array([lengths[:, 0] for lengths in speed.values()])
    assert np.all(first == first[0])


def test_greedy_vs_optimal_never_beats_the_optimum() -> None:
    c = ctl.greedy_vs_optimal(
        "FrozenLake-v1", n_episodes=200, alpha=0.2, seeds=(0,), n_rollouts=20
    )
    assert isinstance(c, ctl.GreedyVsOptimal)
    assert c.horizon == 100
    assert c.v_learned[0] <= c.v_star + 1e-9
    # FrozenLake 4x4 slippery, gamma = 0.99: v*(start) = 0.542 (value iteration, chapter 3).
    assert c.v_star == pytest.approx(0.5420, abs=1e-4)
    assert 0.0 <= c.sim_learned[0] <= 1.0 and c.q_error[0] >= 0.0
    assert c.train_steps.shape == (1,) and c.train_steps[0] >= 200
