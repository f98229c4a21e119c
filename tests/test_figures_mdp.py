"""Figures of the RL-problem and MDP chapters: right numbers, a Figure at every slider value."""

from __future__ import annotations

import io

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pytest  # noqa: E402
from matplotlib.figure import Figure  # noqa: E402

from rlcourse.experiments import mdp as mdpx  # noqa: E402
from rlcourse.experiments.published import FIGURE_3_2  # noqa: E402
from rlcourse.figures import mdp as figs  # noqa: E402

pytestmark = pytest.mark.usefixtures("strict_figures")


def test_random_policy_values_reproduce_figure_3_2() -> None:
    # Sutton & Barto (2018), Figure 3.2 (right), one decimal: the exact values round to it.
    V = mdpx.random_policy_values(0.9)
    np.testing.assert_allclose(V.reshape(5, 5), FIGURE_3_2, atol=0.05 + 1e-9)


def test_random_policy_values_gamma_zero_is_expected_reward() -> None:
    # With gamma = 0, v(s) = r_pi(s): A earns 10, B 5, a corner loses 2 of 4 moves (-0.5).
    V = mdpx.random_policy_values(0.0).reshape(5, 5)
    assert V[0, 1] == pytest.approx(10.0)
    assert V[0, 3] == pytest.approx(5.0)
    assert V[4, 4] == pytest.approx(-0.5)
    assert V[2, 2] == pytest.approx(0.0)


def test_random_policy_values_is_read_only_and_rejects_gamma_one() -> None:
    with pytest.raises(ValueError):
        mdpx.random_policy_values(0.9)[0] = 1.0
    with pytest.raises(ValueError, match="continuing"):
        mdpx.random_policy_values(1.0)


def test_effective_horizon_and_weights() -> None:
    assert mdpx.effective_horizon(0.0) == 1.0
    assert mdpx.effective_horizon(0.9) == pytest.approx(10.0)
    assert mdpx.effective_horizon(1.0) == np.inf
    np.testing.assert_allclose(mdpx.discount_weights(0.5, 4), [1, 0.5, 0.25, 0.125])
    np.testing.assert_array_equal(mdpx.discount_weights(0.0, 3), [1, 0, 0])
    # The weights sum to the horizon (a geometric series).
    assert mdpx.discount_weights(0.9, 2000).sum() == pytest.approx(10.0)


@pytest.mark.parametrize("gamma", [0.0, 0.9, 0.99])
def test_gamma_figure_returns_a_figure_at_slider_values(gamma: float) -> None:
    fig = figs.gamma_figure(gamma)
    assert isinstance(fig, Figure)
    fig.savefig(io.BytesIO(), format="png")
    texts = [t.get_text() for t in fig.axes[0].texts]
    # The value of A is printed in its cell.
    assert f"{mdpx.random_policy_values(gamma)[1]:.2f}" in texts


def test_gamma_figure_redrawn_in_place_matches_a_new_figure() -> None:
    # The live slider keeps one figure and calls its update hook (rlcourse.widgets.LiveFigure);
    # every picture must be the one a new figure with the same layout would give.
    from rlcourse.widgets import FrozenLayout, LiveFigure, render_png

    live, layout = LiveFigure(figs.gamma_figure), FrozenLayout()
    for gamma in (0.9, 0.0, 0.5, 0.99):  # the chapter starts at 0.9
        kept = plt.imread(io.BytesIO(live.png({"gamma": gamma})), format="png")
        new = render_png(figs.gamma_figure, {"gamma": gamma}, layout=layout)
        np.testing.assert_array_equal(kept, plt.imread(io.BytesIO(new), format="png"))
    assert live.figure is not None, "gamma_figure has an update hook"


@pytest.mark.parametrize("action", [None, 0, 1])
def test_draw_cartpole(action: int | None) -> None:
    ax = figs.draw_cartpole([0.5, 0.0, 0.1, 0.0], action=action, title="a state")
    assert ax.get_title() == "a state"
    ax.figure.savefig(io.BytesIO(), format="png")
