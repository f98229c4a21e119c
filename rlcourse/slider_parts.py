"""What both renderings of a slider panel share: the sliders' grids and HTML, and the pictures.

:func:`rlcourse.widgets.interactive_figure` shows a figure function with sliders in two ways:
precomputed in the built book (:func:`rlcourse.widgets.static_html`) and drawn by the kernel in
JupyterLab (:mod:`rlcourse.live_panel`). Both take their grids (:func:`grid_values`), the HTML
of their range inputs (:func:`slider_rows`, labelled with the book's :data:`SYMBOLS`) and
their pictures (:func:`render_png`, :class:`LiveFigure`) from here, so that neither rendering
imports the other.

The live pictures (:class:`LiveFigure`) are laid out once (later pictures reuse the first
one's axes positions, with no layout pass at all), and figures that have a layout engine are
saved without a second "tight" pass. A figure function may also attach an update hook
(:data:`UPDATE_HOOK`) to its figure: the live rendering then keeps that one figure and redraws
it in place for other values instead of building a new one, drawing only the artists the hook
changed over the rest (:mod:`rlcourse.blitting`).
"""

from __future__ import annotations

import html
import io
import json
import os
import time
from collections.abc import Callable, Sequence
from typing import Any

from rlcourse.blitting import PartialRedraw

__all__ = [
    "SYMBOLS",
    "TIMINGS_ENV",
    "UPDATE_HOOK",
    "FrozenLayout",
    "LiveFigure",
    "Param",
    "grid_values",
    "render_png",
    "slider_rows",
    "symbol",
]

# benchmarks/ sets this to a file path to collect how long each figure takes to redraw.
TIMINGS_ENV = "RLCOURSE_WIDGET_TIMINGS"
#: Attribute of a figure holding ``update(**values)``, which redraws that figure in place for
#: other slider values (see :func:`rlcourse.widgets.interactive_figure`).
UPDATE_HOOK = "slider_update"
#: The book's symbol for a keyword argument (book/notation.md); other names show as they are.
SYMBOLS: dict[str, str] = {
    "alpha": "α",
    "beta": "β",
    "c": "c",
    "delta": "δ",
    "epsilon": "ε",
    "eps": "ε",
    "gamma": "γ",
    "kappa": "κ",
    "lam": "λ",
    "lambda_": "λ",
    "lmbda": "λ",
    "sigma": "σ",
    "tau": "τ",
    "temperature": "κ",
    "theta": "θ",
}

Param = tuple[float, float, float] | tuple[float, float, float, float] | Sequence[Any]


def _pick(values: list[Any], wanted: Any) -> Any:
    """The value of ``values`` nearest to ``wanted`` (equal, for non-numbers)."""
    if wanted in values:
        return wanted
    try:
        return min(values, key=lambda v: abs(v - wanted))
    except TypeError:
        raise ValueError(f"initial value {wanted!r} is not one of {values!r}") from None


def grid_values(spec: Param, initial: Any = None) -> tuple[list[Any], Any]:
    """The values a slider takes and its initial value.

    ``(start, stop, step)`` gives ``start, start + step, ..., stop`` (``stop`` included) and
    starts in the middle; ``(start, stop, step, initial)`` starts at ``initial`` (rounded to the
    grid); a list gives its own values and starts at the first.
    """
    if (
        isinstance(spec, tuple)
        and len(spec) in (3, 4)
        and all(isinstance(x, int | float) for x in spec)
    ):
        start, stop, step = spec[:3]
        if step <= 0 or stop < start:
            raise ValueError(f"slider range {spec!r}: need start <= stop and step > 0")
        n = int(round((stop - start) / step)) + 1
        values = [start + i * step for i in range(n)]
        if all(isinstance(x, int) for x in spec):
            values = [int(v) for v in values]
        else:
            values = [float(round(v, 10)) for v in values]
        if initial is None:
            initial = spec[3] if len(spec) == 4 else values[len(values) // 2]
        return values, _pick(values, initial)
    values = list(spec)
    if not values:
        raise ValueError("a slider needs at least one value")
    return values, values[0] if initial is None else _pick(values, initial)


def symbol(name: str, labels: dict[str, str] | None = None) -> str:
    """The label of the slider for keyword ``name``: ``labels[name]``, else :data:`SYMBOLS`."""
    if labels and name in labels:
        return labels[name]
    return SYMBOLS.get(name, name)


class FrozenLayout:
    """A panel's layout, computed once by the figure's layout engine and then reused.

    Every picture of a slider panel has the same axes; only their contents change. The
    constrained layout of the first picture is kept, and later pictures with as many axes
    take those positions with their layout engine removed, which skips the layout pass
    (about 60% of drawing a chapter figure) and the measuring draw that ``savefig`` makes
    before saving any figure that has an engine (even a placeholder). Used by the live
    rendering only; the book's precomputed pictures are each laid out exactly.
    """

    def __init__(self) -> None:
        self.positions: list[Any] | None = None

    def apply(self, fig: Any) -> None:
        """Give ``fig`` the remembered positions, if it matches them."""
        if self.positions is None or fig.get_layout_engine() is None:
            return
        if len(fig.axes) != len(self.positions):
            return
        import matplotlib as mpl

        # None means "the rcParams' engine" when they name one; "none" leaves a placeholder.
        rc = mpl.rcParams
        default = rc["figure.autolayout"] or rc["figure.constrained_layout.use"]
        fig.set_layout_engine("none" if default else None)
        for ax, position in zip(fig.axes, self.positions, strict=True):
            ax.set_position(position)

    def remember(self, fig: Any) -> None:
        """Keep the positions of a figure its layout engine has just laid out."""
        if self.positions is None and fig.get_layout_engine() is not None:
            self.positions = [ax.get_position().frozen() for ax in fig.axes]


def render_png(
    fn: Callable[..., Any],
    kwargs: dict[str, Any],
    dpi: int = 90,
    layout: FrozenLayout | None = None,
) -> bytes:
    """Call ``fn(**kwargs)`` for a matplotlib figure and return it as PNG bytes (closing it).

    A figure with a layout engine (constrained or tight layout) already fits its canvas; it
    is saved as it is, since ``bbox_inches="tight"`` would draw it a second time to measure
    it. Others are cropped tight. With ``layout``, the figure reuses (or, the first time,
    records) the panel's layout (:class:`FrozenLayout`).
    """
    import matplotlib.pyplot as plt

    start = time.perf_counter()
    fig = _new_figure(fn, kwargs)
    try:
        png = _save_png(fig, dpi, layout)
    finally:
        plt.close(fig)
    _record_timing(fn, kwargs, time.perf_counter() - start)
    return png


def _new_figure(fn: Callable[..., Any], kwargs: dict[str, Any]) -> Any:
    fig = fn(**kwargs)
    if fig is None:
        raise TypeError(f"{getattr(fn, '__name__', fn)} must return a matplotlib Figure")
    return fig


def _save_png(fig: Any, dpi: int, layout: FrozenLayout | None, crop: bool | None = None) -> bytes:
    buf = io.BytesIO()
    if crop is None:
        crop = fig.get_layout_engine() is None
    tight = {"bbox_inches": "tight"} if crop else {}
    if layout is not None:
        layout.apply(fig)
    fig.savefig(buf, format="png", dpi=dpi, **tight)
    if layout is not None:
        layout.remember(fig)
    return buf.getvalue()


class LiveFigure:
    """The pictures of one live panel: ``fn``'s figure for each set of slider values.

    If ``fn``'s figure carries an update hook (:data:`UPDATE_HOOK`), that figure is kept
    (closed to pyplot, so that no notebook shows it) and each later picture is the same
    figure redrawn by its hook, with the first picture's layout; only the artists the hook
    changed are drawn again (:class:`rlcourse.blitting.PartialRedraw`), unless the picture is
    cropped to its contents, which are then measured and drawn whole. Otherwise each picture
    is a new figure, laid out like the first (:class:`FrozenLayout`).
    """

    def __init__(self, fn: Callable[..., Any], dpi: int = 90) -> None:
        self.fn, self.dpi = fn, dpi
        self.layout = FrozenLayout()
        self.figure: Any = None
        self.crop = False  # the kept figure is saved as its first picture was
        self.redraw: PartialRedraw | None = None  # draws only what the hook changed

    def png(self, kwargs: dict[str, Any]) -> bytes:
        """The picture for ``kwargs`` as PNG bytes."""
        if self.figure is None:
            return self._draw_new(kwargs)
        start = time.perf_counter()
        if self.redraw is not None:
            self.redraw.before_change()
        getattr(self.figure, UPDATE_HOOK)(**kwargs)
        if self.redraw is not None:
            png = self.redraw.png()
        else:
            png = _save_png(self.figure, self.dpi, None, crop=self.crop)
        _record_timing(self.fn, kwargs, time.perf_counter() - start)
        return png

    def _draw_new(self, kwargs: dict[str, Any]) -> bytes:
        import matplotlib.pyplot as plt

        start = time.perf_counter()
        fig = _new_figure(self.fn, kwargs)
        try:
            png = _save_png(fig, self.dpi, self.layout)
        finally:
            plt.close(fig)
        if callable(getattr(fig, UPDATE_HOOK, None)):
            from matplotlib.backends.backend_agg import FigureCanvasAgg

            self.crop = fig.get_layout_engine() is None
            self.layout.apply(fig)  # laid out once: later pictures keep these positions
            # Closing left the figure a bare canvas, which would make savefig build a new Agg
            # canvas, renderer and mathtext cache for every picture; one of its own is reused.
            FigureCanvasAgg(fig)
            self.figure = fig
            if not self.crop:  # a cropped picture is measured anew each time: drawn whole
                self.redraw = PartialRedraw(fig, self.dpi)
        _record_timing(self.fn, kwargs, time.perf_counter() - start)
        return png


def _record_timing(fn: Callable[..., Any], kwargs: dict[str, Any], seconds: float) -> None:
    path = os.environ.get(TIMINGS_ENV)
    if not path:
        return
    base = getattr(fn, "func", fn)  # a functools.partial names its function
    name = f"{getattr(base, '__module__', '?')}.{getattr(base, '__qualname__', '?')}"
    record = {"figure": name, "params": {k: repr(v) for k, v in kwargs.items()}, "s": seconds}
    with open(path, "a", encoding="utf-8") as handle:
        handle.write(json.dumps(record) + "\n")


def _label(value: Any) -> str:
    if isinstance(value, float):
        return f"{value:.3g}"
    return str(value)


def slider_rows(
    grids: dict[str, list[Any]], start: list[int], labels: dict[str, str] | None = None
) -> str:
    """The sliders of a panel as HTML, the same in both renderings: one range input per
    parameter over the positions of its grid, at ``start``, with its symbol and value (shown,
    and given to screen readers as ``aria-valuetext``: the position is only an index)."""
    rows = []
    for k, (n, values) in enumerate(grids.items()):
        value_labels = html.escape(json.dumps([_label(v) for v in values]), quote=True)
        name = html.escape(symbol(n, labels))
        rows.append(
            f'<label style="display:flex;align-items:center;gap:.6em;margin:.2em 0">'
            f'<span class="rlw-name" style="min-width:4em">{name}</span>'
            f'<input type="range" class="rlw-slider" data-k="{k}" '
            f'data-labels="{value_labels}" '
            f'min="0" max="{len(values) - 1}" step="1" value="{start[k]}" '
            f'aria-label="{name}" aria-valuetext="{html.escape(_label(values[start[k]]))}" '
            f'style="flex:1;max-width:22em">'
            f'<output class="rlw-value">{html.escape(_label(values[start[k]]))}</output>'
            f"</label>"
        )
    return "".join(rows)
