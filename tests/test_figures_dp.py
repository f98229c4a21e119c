"""Figures of the dynamic-programming chapter draw what they are given, without warnings."""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")

import gymnasium  # noqa: E402
import numpy as np  # noqa: E402
import pytest  # noqa: E402
from matplotlib.figure import Figure  # noqa: E402

from rlcourse import planning  # noqa: E402
from rlcourse.envs.gridworld import GridWorld  # noqa: E402
from rlcourse.experiments import dp as experiments  # noqa: E402
from rlcourse.experiments.published import FIGURE_3_5, FIGURE_3_5_ARROWS  # noqa: E402
from rlcourse.figures import dp  # noqa: E402
from rlcourse.mdp import TabularMDP  # noqa: E402

pytestmark = pytest.mark.usefixtures("strict_figures")


@pytest.fixture(scope="module")
def frozenlake() -> tuple[gymnasium.Env, TabularMDP]:
    env = gymnasium.make("FrozenLake-v1")
    return env, TabularMDP.from_env(env, gamma=0.99)


def test_backup_diagrams_figure() -> None:
    fig = dp.backup_diagrams_figure()
    assert isinstance(fig, Figure)
    assert len(fig.axes) == 4


def test_iterates_figure_layout_of_figure_4_1() -> None:
    env = GridWorld.example_4_1()
    mdp = TabularMDP.from_env(env, gamma=1.0)
    history = planning.policy_evaluation_history(mdp, planning.uniform_policy(16, 4))
    V = history[-1]
    rows = [
        (f"k={k}", v, planning.greedy_policy(planning.q_from_v(mdp, v), ties="uniform"))
        for k, v in ((0, history[0]), (1, history[1]), ("inf", V))
    ]
    fig = dp.iterates_figure(env, rows)
    assert len(fig.axes) == 6
    # v_0 = 0 everywhere: the constant panel is moved off the colour map's dark end.
    assert fig.axes[0].images[0].get_clim() == (-1.0, 1.0)


def test_convergence_figure_draws_bounds() -> None:
    mdp = TabularMDP.from_env(GridWorld.example_3_5(), gamma=0.9)
    deltas = planning.value_iteration(mdp).deltas
    fig = dp.convergence_figure({"grid": deltas}, {"grid": 0.9}, tol=1e-10)
    # One curve and its dashed contraction bound.
    assert len(fig.axes[0].get_lines()) == 3


def test_policy_iteration_trace_ends_at_value_iterations_policy(frozenlake) -> None:
    _, mdp = frozenlake
    trace = experiments.policy_iteration_trace(mdp, policy0=np.zeros(16, dtype=int))
    assert isinstance(trace, experiments.PolicyIterationTrace)
    assert trace.n_improvements >= 1 and trace.n_evaluations == trace.n_improvements + 1
    np.testing.assert_array_equal(trace.policies[0], np.zeros(16, dtype=int))
    V_vi, _ = planning.value_iteration(mdp)
    np.testing.assert_allclose(trace.values[-1], V_vi, atol=1e-7)
    np.testing.assert_allclose(trace.values[-1], planning.solve_linear(mdp, trace.policies[-1]))
    assert trace.changed.shape == (trace.n_improvements,) and np.all(trace.changed > 0)
    # Policy improvement theorem (S&B §4.2): each policy is at least as good as the last.
    for before, after in zip(trace.values, trace.values[1:], strict=False):
        assert np.all(after >= before - 1e-10)
    with pytest.raises(AttributeError):
        trace.values = None  # frozen


def test_policy_iteration_trace_on_example_3_5() -> None:
    # S&B §4.3: policy iteration needs few improvements; from "always up" on Example 3.5 it
    # reaches pi* of Figure 3.5 (v*(A) = 10 / (1 - 0.9^5) = 24.419) after two.
    mdp = TabularMDP.from_env(GridWorld.example_3_5(), gamma=0.9)
    trace = experiments.policy_iteration_trace(mdp)
    assert trace.n_improvements == 2
    assert trace.values[-1][1] == pytest.approx(10 / (1 - 0.9**5), abs=1e-8)


def test_goal_gridworld_values_are_10_times_0_9_to_the_d_minus_1() -> None:
    # The TD lecture's 5 x 5 goal grid: +10 on entering the goal, gamma = 0.9, so a state d
    # moves away is worth v*(s) = 10 * 0.9^(d - 1); from the far corner d = 8: 10 * 0.9^7.
    env = experiments.goal_gridworld()
    mdp = TabularMDP.from_env(env, gamma=0.9)
    solution = experiments.optimal_solution(mdp)
    rows, cols = np.divmod(np.arange(25), 5)
    d = (4 - rows) + (4 - cols)
    expected = np.where(d > 0, 10 * 0.9 ** (d - 1.0), 0.0)
    np.testing.assert_allclose(solution.V, expected, atol=1e-8)
    np.testing.assert_allclose(experiments.goal_gridworld_values(), expected, atol=1e-12)
    assert solution.V[0] == pytest.approx(10 * 0.9**7, abs=1e-8)
    # Off the last row and column both "right" and "down" are optimal: ties everywhere.
    assert np.all(solution.n_optimal_actions.reshape(5, 5)[:4, :4] == 2)


def test_every_optimal_policy_has_v_star_example_3_5() -> None:
    # S&B §3.6: all optimal policies share v*. Figure 3.5's ties: the first tied action, the
    # last tied action and the uniform mixture over ties are all optimal, with v* as printed.
    mdp = TabularMDP.from_env(GridWorld.example_3_5(), gamma=0.9)
    solution = experiments.optimal_solution(mdp)
    arrows = [
        ["".join("urdl"[a] for a in np.flatnonzero(solution.policy[5 * r + c])) for c in range(5)]
        for r in range(5)
    ]
    assert arrows == [list(row) for row in FIGURE_3_5_ARROWS]
    np.testing.assert_allclose(solution.V.reshape(5, 5), FIGURE_3_5, atol=0.05 + 1e-9)
    tied = solution.policy > 0
    first = np.eye(4)[np.argmax(tied, axis=1)]
    last = np.eye(4)[3 - np.argmax(tied[:, ::-1], axis=1)]
    assert not np.array_equal(first, last)
    for policy in (first, last, solution.policy):
        np.testing.assert_allclose(planning.solve_linear(mdp, policy), solution.V, atol=1e-8)
    # A policy that puts any mass on a non-optimal action is worse somewhere.
    worse = solution.policy.copy()
    worse[0] = [0.5, 0.5, 0.0, 0.0]  # (0, 0): "up" bumps into the wall
    assert planning.solve_linear(mdp, worse)[0] < solution.V[0] - 1e-3


def test_frozenlake_figure(frozenlake) -> None:
    env, mdp = frozenlake
    V, _ = planning.value_iteration(mdp)
    policy = planning.greedy_policy(planning.q_from_v(mdp, V), atol=1e-6, ties="uniform")
    fig = dp.frozenlake_figure(env.unwrapped.desc, V, policy, title="FrozenLake")
    labels = [t.get_text() for t in fig.axes[0].texts]
    assert labels.count("hole") == 4
    assert "goal\n+1" in labels
    # Start state: FrozenLake's action 0 is "left", drawn as the left arrow only.
    assert dp.FROZENLAKE_TO_GRID[3] == 0


def test_gamma_sweep_matches_published_values_at_0_9() -> None:
    sweep = experiments.gamma_sweep((0.0, 0.9))
    # S&B Figure 3.5: v*(A) = 24.4 at gamma = 0.9; at gamma = 0, v*(A) is A's jump reward 10.
    assert sweep[0.9].V[1] == pytest.approx(10 / (1 - 0.9**5), abs=1e-8)
    assert sweep[0.0].V[1] == pytest.approx(10.0)


@pytest.mark.parametrize("gamma", [experiments.GAMMAS[0], experiments.GAMMAS[-1]])
def test_gamma_figure_slider_extremes(gamma: float) -> None:
    sweep = experiments.gamma_sweep((experiments.GAMMAS[0], experiments.GAMMAS[-1]))
    fig = dp.gamma_figure(gamma, sweep)
    assert isinstance(fig, Figure)
    assert len(fig.axes) == 3


def test_gamma_figure_redrawn_in_place_matches_a_new_figure() -> None:
    # The live slider keeps one figure and calls its update hook (rlcourse.widgets.LiveFigure);
    # every picture must be the one a new figure with the same layout would give.
    import functools
    import io

    import matplotlib.pyplot as plt

    from rlcourse.widgets import FrozenLayout, LiveFigure, render_png

    sweep = experiments.gamma_sweep(experiments.GAMMAS)
    fn = functools.partial(dp.gamma_figure, sweep=sweep)
    live, layout = LiveFigure(fn), FrozenLayout()
    for gamma in (experiments.GAMMAS[0], experiments.GAMMAS[-1], 0.9):
        kept = plt.imread(io.BytesIO(live.png({"gamma": gamma})), format="png")
        new = plt.imread(io.BytesIO(render_png(fn, {"gamma": gamma}, layout=layout)), format="png")
        np.testing.assert_array_equal(kept, new)
    assert live.figure is not None, "gamma_figure has an update hook"
    # The hook changes the grids' artists in place (no ax.clear(), which resets the axis):
    # the partial redraw then draws them over the background instead of both grid axes whole.
    assert live.redraw is not None and not any(
        ax in live.redraw.moving for ax in live.figure.axes[:2]
    )


def test_gamma_figure_default_sweep() -> None:
    assert isinstance(dp.gamma_figure(0.9), Figure)
