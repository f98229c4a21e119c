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
    V, history = planning.policy_evaluation(
        mdp, planning.uniform_policy(16, 4), return_history=True
    )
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
    _, _, deltas = planning.value_iteration(mdp, return_history=True)
    fig = dp.convergence_figure({"grid": deltas}, {"grid": 0.9}, tol=1e-10)
    # One curve and its dashed contraction bound.
    assert len(fig.axes[0].get_lines()) == 3


def test_policy_iteration_trace_ends_at_value_iterations_policy(frozenlake) -> None:
    _, mdp = frozenlake
    trace = dp.policy_iteration_trace(mdp, policy0=np.zeros(16, dtype=int))
    assert len(trace) >= 2
    V_vi, _ = planning.value_iteration(mdp)
    V_last = planning.solve_linear(mdp, trace[-1])
    np.testing.assert_allclose(V_last, V_vi, atol=1e-7)
    # Policy improvement theorem (S&B §4.2): each policy is at least as good as the last.
    values = [planning.solve_linear(mdp, actions) for actions in trace]
    for before, after in zip(values, values[1:], strict=False):
        assert np.all(after >= before - 1e-10)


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
    sweep = dp.gamma_sweep((0.0, 0.9))
    # S&B Figure 3.5: v*(A) = 24.4 at gamma = 0.9; at gamma = 0, v*(A) is A's jump reward 10.
    assert sweep[0.9][0][1] == pytest.approx(10 / (1 - 0.9**5), abs=1e-8)
    assert sweep[0.0][0][1] == pytest.approx(10.0)


@pytest.mark.parametrize("gamma", [dp.GAMMAS[0], dp.GAMMAS[-1]])
def test_gamma_figure_slider_extremes(gamma: float) -> None:
    fig = dp.gamma_figure(gamma, dp.gamma_sweep((dp.GAMMAS[0], dp.GAMMAS[-1])))
    assert isinstance(fig, Figure)
    assert len(fig.axes) == 3


def test_gamma_figure_default_sweep() -> None:
    assert isinstance(dp.gamma_figure(0.9), Figure)
