"""Plotting helpers draw what they are given, on the Agg backend, without warnings."""

from __future__ import annotations

import io

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pytest  # noqa: E402
from matplotlib.patches import FancyArrowPatch, Rectangle  # noqa: E402

from rlcourse import plotting  # noqa: E402
from rlcourse.envs.gridworld import GridWorld  # noqa: E402
from rlcourse.mdp import TabularMDP  # noqa: E402
from rlcourse.planning import greedy_policy, q_from_v, uniform_policy, value_iteration  # noqa: E402


def texts(ax) -> list[str]:
    return [t.get_text() for t in ax.texts]


def n_policy_arrows(ax) -> int:
    return sum(1 for child in ax.get_children() if type(child).__name__ == "Annotation")


def render(ax) -> None:
    ax.figure.savefig(io.BytesIO(), format="png")


pytestmark = pytest.mark.usefixtures("strict_figures")


def test_gridworld_example_3_5_with_values_and_policy() -> None:
    env = GridWorld.example_3_5()
    mdp = TabularMDP.from_env(env, gamma=0.9)
    V, _ = value_iteration(mdp)
    policy = greedy_policy(q_from_v(mdp, V), atol=1e-6, ties="uniform")
    ax = plotting.plot_gridworld(env, values=V, policy=policy, title="Figure 3.5")
    labels = texts(ax)
    # Special states of Example 3.5 and their jump rewards.
    for label in ("A", "B", "A'", "B'", "+10", "+5"):
        assert label in labels
    assert "24.4" in labels and "11.7" in labels  # S&B Figure 3.5 v*(A) and bottom-right
    assert sum(isinstance(p, FancyArrowPatch) for p in ax.patches) == 2  # A -> A', B -> B'
    # Figure 3.5 pi*: rows of 11, 7, 9, 9, 9 arrows (4 at A and B, 2 at each "ur"/"ul" cell).
    assert n_policy_arrows(ax) == int((policy > 0).sum()) == 45
    assert ax.get_title() == "Figure 3.5"
    assert len(ax.images) == 1
    render(ax)


def test_gridworld_terminal_shading_and_no_arrows_there() -> None:
    env = GridWorld.example_4_1()
    ax = plotting.plot_gridworld(env, policy=uniform_policy(16, 4))
    shaded = [p for p in ax.patches if isinstance(p, Rectangle) and p.get_facecolor()[0] < 0.9]
    assert len(shaded) == 2
    assert n_policy_arrows(ax) == 14 * 4  # every action ties; none drawn on terminal corners
    render(ax)


def test_plot_values_and_policy_on_shape() -> None:
    fig, (left, right) = plt.subplots(1, 2)
    n_open = len(plt.get_fignums())
    V = np.arange(12.0)
    ax = plotting.plot_values(V, (3, 4), ax=left, fmt="{:.0f}", colorbar=True)
    assert ax is left
    assert texts(ax) == [str(i) for i in range(12)]
    policy = np.eye(4)[np.arange(12) % 4]
    assert plotting.plot_policy(policy, (3, 4), ax=right) is right
    assert n_policy_arrows(right) == 12
    assert len(plt.get_fignums()) == n_open  # given an ax, no new figure
    render(ax)
    with pytest.raises(ValueError, match="policy"):
        plotting.plot_policy(np.ones((5, 4)) / 4, (3, 4))
    with pytest.raises(TypeError):
        plotting.plot_gridworld(object())


def test_plot_learning_curves() -> None:
    rng = np.random.default_rng(0)
    curves = {"one run": rng.normal(size=50), "five runs": rng.normal(size=(5, 50)).cumsum(1)}
    ax = plotting.plot_learning_curves(curves, xlabel="step", ylabel="reward", smooth=5)
    assert [line.get_label() for line in ax.lines] == ["one run", "five runs"]
    assert len(ax.collections) == 1  # standard-error band only for several runs
    assert ax.get_xlabel() == "step" and ax.get_ylabel() == "reward"
    # Smoothing is a trailing mean: the 10th point averages points 6..10 (1-based).
    expected = curves["one run"][5:10].mean()
    assert ax.lines[0].get_ydata()[9] == pytest.approx(expected)
    log_ax = plotting.plot_learning_curves({"x": np.arange(1.0, 20.0)}, log=True)
    assert log_ax.get_yscale() == "log"
    render(ax)


def test_update_learning_curves_draws_what_plot_learning_curves_draws() -> None:
    # A slider's hook puts other curves into the same artists: lines and bands must be those
    # a new plot of those curves has.
    rng = np.random.default_rng(1)

    def curves() -> dict[str, np.ndarray]:
        return {"one run": rng.normal(size=40), "four runs": rng.normal(size=(4, 40))}

    ax = plotting.plot_learning_curves(curves(), smooth=3)
    n_artists = len(ax.get_children())
    other = curves()
    plotting.update_learning_curves(ax, other, smooth=3)
    fresh = plotting.plot_learning_curves(other, smooth=3)
    assert len(ax.get_children()) == n_artists
    for line, expected in zip(ax.lines, fresh.lines, strict=True):
        np.testing.assert_array_equal(line.get_xydata(), expected.get_xydata())
    (band,), (expected,) = ax.collections, fresh.collections
    np.testing.assert_array_equal(band.get_paths()[0].vertices, expected.get_paths()[0].vertices)
    render(ax)


def test_plot_bars() -> None:
    ax = plotting.plot_bars({"MC": 0.3, "TD": 0.1}, errors={"MC": 0.05}, ylabel="RMS")
    assert [t.get_text() for t in ax.get_xticklabels()] == ["MC", "TD"]
    render(ax)


def test_value_colour_scale_can_be_fixed_and_constant_arrays_are_neutral() -> None:
    ax = plotting.plot_gridworld((2, 2), values=np.zeros(4))
    assert ax.images[0].get_clim() == (-1.0, 1.0), "a constant array sits mid-scale"
    ax = plotting.plot_gridworld((2, 2), values=np.arange(4.0), vmin=-10, vmax=10)
    assert ax.images[0].get_clim() == (-10.0, 10.0)
    plt.close("all")


def test_update_gridworld_draws_what_plot_gridworld_draws() -> None:
    # A slider's hook builds the panels once (every arrow, shown or hidden by the policy) and
    # puts each frame's values and policy into them: the pictures must be plot_gridworld's.
    env = GridWorld.example_3_5()
    solutions = []
    for gamma in (0.0, 0.9):
        mdp = TabularMDP.from_env(env, gamma=gamma)
        V, _ = value_iteration(mdp)
        solutions.append((V, greedy_policy(q_from_v(mdp, V), atol=1e-6, ties="uniform")))

    def pixels(fig) -> np.ndarray:
        buffer = io.BytesIO()
        fig.savefig(buffer, format="png", dpi=60)
        return plt.imread(io.BytesIO(buffer.getvalue()), format="png")

    fig, (ax_v, ax_pi) = plt.subplots(1, 2, figsize=(6.0, 3.0))
    grid_v = plotting.gridworld_panel(env, ax=ax_v, values=np.zeros(25))
    grid_pi = plotting.gridworld_panel(env, ax=ax_pi, arrows=np.ones((25, 4), dtype=bool))
    n_artists = [len(ax.get_children()) for ax in (ax_v, ax_pi)]
    limits = [(ax.get_xlim(), ax.get_ylim()) for ax in (ax_v, ax_pi)]
    for V, policy in (*solutions, solutions[0]):
        plotting.update_gridworld(grid_v, values=V, title="v")
        plotting.update_gridworld(grid_pi, policy=policy, title="pi")
        fresh, (new_v, new_pi) = plt.subplots(1, 2, figsize=(6.0, 3.0))
        plotting.plot_gridworld(env, ax=new_v, values=V, title="v")
        plotting.plot_gridworld(env, ax=new_pi, policy=policy, title="pi")
        np.testing.assert_array_equal(pixels(fig), pixels(fresh))
        assert sum(a.get_visible() for a in grid_pi.arrows.values()) == n_policy_arrows(new_pi)
        assert [len(ax.get_children()) for ax in (ax_v, ax_pi)] == n_artists
        assert [(ax.get_xlim(), ax.get_ylim()) for ax in (ax_v, ax_pi)] == limits
        plt.close(fresh)
    with pytest.raises(ValueError, match="without values"):
        plotting.update_gridworld(grid_pi, values=solutions[0][0])
    few = plotting.gridworld_panel(env, arrows=np.eye(4, dtype=bool)[np.zeros(25, dtype=int)])
    with pytest.raises(ValueError, match="no arrow"):
        plotting.update_gridworld(few, policy=solutions[1][1])
