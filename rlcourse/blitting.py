"""Redraw only what changed: a kept figure's still part drawn once, its changing artists over it.

A slider panel with an update hook (:data:`rlcourse.slider_parts.UPDATE_HOOK`) keeps one figure and
changes a few of its artists on each move: curves, a marker, a title. Drawing the whole figure
again costs mostly what did not change (axes, ticks and their labels: two thirds of chapter 5's
λ panel). :class:`PartialRedraw` is matplotlib's blitting, done for a PNG rather than a screen:
the artists a move changed are found by matplotlib's own ``stale`` flags, the figure is drawn
once without them (the *background*), and each later picture is that background with the
changing artists drawn over it.

The picture is the one a full draw gives:

- Everything drawn after the first changing artist of an axes (in matplotlib's drawing order:
  by ``zorder``, then by order of creation) is redrawn with it, so what lay on top stays on
  top: spines, texts, legends. An axis (its ticks, tick labels and grid) stays in the
  background: it is the expensive part, and only grid lines or inward ticks over the data
  could differ.
- An axes whose limits, scales, position, axis or background changed (a colour bar whose
  scale follows the slider, say) is redrawn whole.
- A figure whose own background changed, or a change that cannot be found, is drawn whole.
"""

from __future__ import annotations

from collections.abc import Iterator
from typing import Any

#: Backgrounds drawn after which a figure is drawn whole on every move: a hook that changes
#: different artists on each move (it adds new ones, say) would need a background each time.
MAX_BACKGROUNDS = 4
#: zlib level of the pictures' PNG (Pillow's default is 6).
PNG_COMPRESSION = 3


def _tree(artist: Any) -> Iterator[Any]:
    """``artist`` and its descendants; of an axis, only itself and its labels: its setters mark
    the axis itself stale, and walking its ticks would cost more than the rest together."""
    from matplotlib.axis import Axis

    yield artist
    if isinstance(artist, Axis):
        yield from (artist.label, artist.offsetText)
        return
    for child in artist.get_children():
        yield from _tree(child)


def _changed(artist: Any) -> bool:
    return any(a.stale for a in _tree(artist))


def _frame(ax: Any) -> tuple:
    """What, when it changes, makes ``ax`` be redrawn whole."""
    return (
        tuple(ax.viewLim.bounds),
        tuple(ax.get_position().bounds),
        ax.get_xscale(),
        ax.get_yscale(),
    )


class PartialRedraw:
    """PNG pictures of ``fig`` after in-place changes, redrawing only the changed artists.

    Call :meth:`before_change` before changing the figure and :meth:`png` after. The figure
    must not have a layout engine (positions fixed) and must have a canvas of its own (an Agg
    canvas); it is drawn at ``dpi``.
    """

    def __init__(self, fig: Any, dpi: float) -> None:
        self.fig = fig
        fig.set_dpi(dpi)
        self.moving: set[Any] = set()  # artists (or whole axes) kept out of the background
        self.background: Any = None
        self.frames: dict[Any, tuple] = {}  # each axes' frame when the background was drawn
        self.known: set[Any] = set()  # the artists present when the background was drawn
        self.backgrounds = 0

    def before_change(self) -> None:
        """Mark every artist as drawn, so that the next change marks exactly what it touched."""
        for artist in _tree(self.fig):
            artist.stale = False

    def png(self) -> bytes:
        """The figure as it is now, as PNG bytes."""
        changed = self._changed_artists()
        if changed is None or self.backgrounds >= MAX_BACKGROUNDS:
            return self._full_draw()
        self.moving &= self._present()  # forget artists removed since (a replaced legend)
        moving = self._closure(self.moving | changed)
        # Artists made since the background are not in it: they need only be drawn over it.
        if self.background is None or (moving - self.moving) & self.known:
            self.moving = moving
            self._draw_background()
        self.moving = moving
        canvas = self.fig.canvas
        canvas.restore_region(self.background)
        renderer = canvas.get_renderer()
        for artist in self._moving_in_order():
            artist.draw(renderer)
        return self._encode()

    def _changed_artists(self) -> set[Any] | None:
        """The changed children of each axes (or the axes itself), and of the figure; None
        when the figure must be drawn whole."""
        from matplotlib.axis import Axis

        if _changed(self.fig.patch):
            return None
        found: set[Any] = set()
        for ax in self.fig.axes:
            children = [a for a in ax.get_children() if _changed(a)]
            whole = (
                ax in self.moving
                or self.frames.get(ax, _frame(ax)) != _frame(ax)
                or any(a is ax.patch or isinstance(a, Axis) for a in children)
            )
            if whole:
                found.add(ax)
            else:
                found.update(children)
        found.update(a for a in self._figure_level() if _changed(a))
        return found or None

    def _figure_level(self) -> list[Any]:
        skip = {self.fig.patch, *self.fig.axes}
        return [a for a in self.fig.get_children() if a not in skip]

    def _present(self) -> set[Any]:
        present = set(self.fig.get_children())
        for ax in self.fig.axes:
            present.update(ax.get_children())
        return present

    def _closure(self, moving: set[Any]) -> set[Any]:
        """``moving`` with what is drawn over it; an axes drawn whole stands for its children."""
        from matplotlib.axes import Axes
        from matplotlib.axis import Axis

        moving = set(moving)
        for ax in self.fig.axes:
            if ax in moving:
                for child in ax.get_children():
                    if child in moving:
                        child.set_animated(False)  # Axes.draw would leave it out
                        moving.discard(child)
        for layer in self._layers(moving):
            first = next((i for i, a in enumerate(layer) if a in moving), None)
            if first is not None:
                moving |= {a for a in layer[first:] if not isinstance(a, Axis | Axes)}
        return moving

    def _layers(self, moving: set[Any]) -> list[list[Any]]:
        """The children of each axes not drawn whole, then the figure's own (its axes among
        them), each in matplotlib's drawing order (sorted by zorder, a stable sort)."""
        layers = [self._layer_of(ax) for ax in self.fig.axes if ax not in moving]
        layers.append(
            sorted(
                (a for a in self.fig.get_children() if a is not self.fig.patch),
                key=lambda a: a.get_zorder(),
            )
        )
        return layers

    @staticmethod
    def _layer_of(ax: Any) -> list[Any]:
        children = (a for a in ax.get_children() if a is not ax.patch)
        return sorted(children, key=lambda a: a.get_zorder())

    def _moving_in_order(self) -> Iterator[Any]:
        from matplotlib.axes import Axes

        for artist in self._layers(self.moving)[-1]:
            if artist in self.moving:
                yield artist
            elif isinstance(artist, Axes):
                yield from (a for a in self._layer_of(artist) if a in self.moving)

    def _draw_background(self) -> None:
        from matplotlib.image import AxesImage

        # A canvas draw leaves animated artists out; images it draws even then, so those are
        # hidden instead. (Hiding the others would not do: a hidden title, for one, is given
        # a position far above its axes.)
        hidden = {a: a.get_visible() for a in self.moving if isinstance(a, AxesImage)}
        for artist in self.moving:
            artist.set_animated(True)
        for artist in hidden:
            artist.set_visible(False)
        try:
            self.fig.canvas.draw()
            self.background = self.fig.canvas.copy_from_bbox(self.fig.bbox)
        finally:
            for artist, visible in hidden.items():
                artist.set_visible(visible)
        self.frames = {ax: _frame(ax) for ax in self.fig.axes}
        self.known = self._present()
        self.backgrounds += 1

    def _full_draw(self) -> bytes:
        for artist in self.moving:
            artist.set_animated(False)
        self.moving, self.background = set(), None  # the still part may have changed too
        self.frames, self.known = {}, set()
        self.fig.canvas.draw()
        return self._encode()

    def _encode(self) -> bytes:
        import io

        import matplotlib.image

        # What FigureCanvasAgg.print_png writes after drawing, compressed less: zlib's level 3
        # instead of 6 takes a third less time (46 ms against 32 for chapter 5's panel) for
        # a picture no larger (121 kB against 139).
        buf = io.BytesIO()
        canvas = self.fig.canvas
        matplotlib.image.imsave(
            buf,
            canvas.buffer_rgba(),
            format="png",
            origin="upper",
            dpi=self.fig.dpi,
            pil_kwargs={"compress_level": PNG_COMPRESSION},
        )
        return buf.getvalue()
