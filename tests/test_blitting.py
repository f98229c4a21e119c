"""Redrawing only what a slider changed gives the picture a whole new figure gives."""

from __future__ import annotations

import functools
import io

import matplotlib.pyplot as plt
import numpy as np

from rlcourse.widgets import FrozenLayout, LiveFigure, render_png

X = np.linspace(0.0, 1.0, 50)


def _panel(k: int, *, new_legend: bool = False):
    """Two axes: fixed limits on the left (bars under curves, a text and a legend over them,
    a title), limits that follow ``k`` on the right; a figure title over both."""
    fig, (left, right) = plt.subplots(1, 2, figsize=(5, 2), layout="constrained")
    for j in range(4):
        left.plot(X, X**j, label=f"curve {j}")
    left.bar([0.2, 0.5, 0.8], [0.2, 0.4, 0.6], width=0.1, color="0.8")
    left.text(0.5, 0.5, "", ha="center", fontsize=14)
    left.set(xlim=(0, 1), ylim=(0, 1))
    right.plot(X, X, "k-")
    fig.suptitle("")

    def show(k: int) -> None:
        for j, line in enumerate(left.lines):  # (new styles would need a new legend)
            line.set_ydata(X ** (j + k % 3))
        for bar, h in zip(left.patches, [0.2 * k, 0.1, 0.3], strict=True):
            bar.set_height(h % 1)
        left.texts[0].set_text(f"k = {k}")
        left.set_title(f"curves, k = {k}")
        if new_legend or left.get_legend() is None:
            left.legend(loc="upper left", fontsize=6)  # a new legend on each move
        right.lines[0].set_data(X, (k + 1) * X)
        right.relim()
        right.autoscale_view()
        fig.suptitle(f"panel {k}")

    fig.slider_update = show
    show(k)
    return fig


def _pixels(png: bytes) -> np.ndarray:
    return plt.imread(io.BytesIO(png), format="png")


def _compare(fn, values) -> LiveFigure:
    live, layout = LiveFigure(fn), FrozenLayout()
    for k in values:
        kept = live.png({"k": k})
        new = render_png(fn, {"k": k}, layout=layout)
        np.testing.assert_array_equal(_pixels(kept), _pixels(new), err_msg=f"k = {k}")
    return live


def test_partial_redraw_matches_a_new_figure_and_redraws_only_what_changed() -> None:
    live = _compare(_panel, [0, 1, 2, 5, 1, 3])
    redraw = live.redraw
    assert redraw is not None, "a figure with a layout engine is redrawn in part"
    left, right = live.figure.axes
    assert right in redraw.moving, "the axes whose limits follow the slider is redrawn whole"
    assert left not in redraw.moving, "the other is not"
    assert not any(a in redraw.moving for a in (left.xaxis, left.yaxis)), "its axes stay"
    assert left.lines[0] in redraw.moving and left.get_legend() in redraw.moving
    assert redraw.backgrounds <= 2, "the still part is drawn once (once more after the first)"


def test_new_artists_on_each_move_are_drawn_over_the_background() -> None:
    live = _compare(functools.partial(_panel, new_legend=True), [0, 1, 2, 3, 4, 5])
    assert live.redraw is not None and live.redraw.backgrounds <= 2
    legends = [a for a in live.redraw.moving if isinstance(a, type(live.figure.axes[0].legend_))]
    assert len(legends) == 1, "replaced legends are forgotten"


def test_a_figure_whose_background_changes_is_drawn_whole() -> None:
    def fn(k: int):
        fig = _panel(k)
        inner = fig.slider_update

        def show(k: int) -> None:
            inner(k)
            fig.set_facecolor((1.0, 1.0 - 0.1 * k, 1.0))

        fig.slider_update = show
        show(k)
        return fig

    live = _compare(fn, [0, 1, 2])
    assert live.redraw is not None and live.redraw.backgrounds == 0
