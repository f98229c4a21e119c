"""Figures of the function-approximation chapter: they draw at every slider value, warning-free."""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")

import numpy as np  # noqa: E402
import pytest  # noqa: E402
from matplotlib.figure import Figure  # noqa: E402

from rlcourse import baird, linear  # noqa: E402
from rlcourse.experiments import approximation as mcx  # noqa: E402
from rlcourse.features import TileCoder  # noqa: E402
from rlcourse.figures import approximation as fa  # noqa: E402

pytestmark = pytest.mark.usefixtures("strict_figures")


@pytest.fixture(scope="module")
def study() -> mcx.MountainCarStudy:
    return mcx.mountain_car_experiment((0.2, 0.5, 1.0), n_runs=2, n_episodes=3, seed=0)


def test_table_memory_counts_k_to_the_d_states() -> None:
    # 100 bins in each of CartPole's 4 dimensions, 2 actions, 8 bytes: 1.6e9 bytes.
    np.testing.assert_allclose(fa.table_memory([10, 100]), [10**4 * 16, 100**4 * 16])


def test_plot_tilings_shades_one_tile_per_tiling() -> None:
    fig = fa.plot_tilings(linear.mountain_car_coder(), [-0.5, 0.01], n_show=4)
    assert isinstance(fig, Figure) and len(fig.axes[0].patches) == 4 + 1
    with pytest.raises(ValueError):
        fa.plot_tilings(TileCoder((0, 0, 0), (1, 1, 1)), [0.5, 0.5, 0.5])


def test_plot_cost_to_go_one_panel_per_episode() -> None:
    ctg = mcx.mountain_car_cost_to_go((1, 2), seed=0, grid_size=9)
    fig = fa.plot_cost_to_go(ctg)
    assert len(fig.axes) == 2


def test_steps_and_alpha_slider_draw_every_value(study) -> None:
    ax = fa.plot_steps_per_episode(study)
    assert len(ax.get_lines()) == 3
    for alpha in study.alphas:
        fig = fa.alpha_figure(alpha, study)
        assert isinstance(fig, Figure)


def test_alpha_slider_redrawn_in_place_matches_new_figures(study) -> None:
    # The live slider keeps one figure and calls its update hook (rlcourse.widgets.LiveFigure):
    # each picture must be the one a new figure with the same layout gives, back and forth.
    import functools
    import io

    import matplotlib.pyplot as plt

    from rlcourse.widgets import FrozenLayout, LiveFigure, render_png

    fn = functools.partial(fa.alpha_figure, study=study)
    live, layout = LiveFigure(fn), FrozenLayout()
    low, middle, high = study.alphas
    for alpha in [middle, low, high, middle, low]:
        kept = plt.imread(io.BytesIO(live.png({"alpha": alpha})), format="png")
        new = plt.imread(io.BytesIO(render_png(fn, {"alpha": alpha}, layout=layout)), format="png")
        np.testing.assert_array_equal(kept, new)
    assert live.figure is not None, "alpha_figure has an update hook"


def test_plot_baird_draws_eight_weights_per_run() -> None:
    fig = fa.plot_baird([baird.semi_gradient_td(20), baird.semi_gradient_dp(20)])
    assert [len(ax.get_lines()) for ax in fig.axes] == [8, 8]
