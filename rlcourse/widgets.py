"""Slider panels for ε, λ, γ and friends: one call, two renderings.

A chapter calls :func:`interactive_figure` with a function that draws a figure and the
parameters to vary. In JupyterLab it returns a live panel (:mod:`rlcourse.live_panel`): the
kernel draws the pictures, the page keeps them and swaps them as the sliders move. In the built
book no kernel runs, so (when ``RLCOURSE_STATIC_WIDGETS=1``, which the book build sets) the
figure is drawn at build time for every point of a small grid and shown with the same HTML
range inputs and a few lines of inline JavaScript that swap the pictures: the slider works on
the published page, offline.

Both renderings label each slider with the symbol the book uses for its parameter (λ for
``lam``, ε for ``epsilon``, ...; :data:`SYMBOLS`), not the Python keyword. The live pictures
(:class:`LiveFigure`) are laid out once (later pictures reuse the first one's axes positions,
with no layout pass at all), and figures that have a layout engine are saved without a second
"tight" pass. A figure function may also attach an update hook (:data:`UPDATE_HOOK`) to its
figure: the live rendering then keeps that one figure and redraws it in place for other values
instead of building a new one, drawing only the artists the hook changed over the rest
(:mod:`rlcourse.blitting`).
"""

from __future__ import annotations

import base64
import html
import io
import itertools
import json
import os
import time
import uuid
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

from rlcourse.blitting import PartialRedraw

STATIC_ENV = "RLCOURSE_STATIC_WIDGETS"
# benchmarks/ sets this to a file path to collect how long each figure takes to redraw.
TIMINGS_ENV = "RLCOURSE_WIDGET_TIMINGS"
MAX_FRAMES = 200
#: Attribute of a figure holding ``update(**values)``, which redraws that figure in place for
#: other slider values (see :func:`interactive_figure`).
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
# Swaps the precomputed picture when a range input moves; no library, no network.
_SCRIPT = (
    "(function(){var root=document.getElementById('__UID__');"
    "var data=root.querySelector('script[type=\"application/json\"]');"
    "var frames=JSON.parse(data.textContent);"
    "var sliders=root.querySelectorAll('input.rlw-slider');"
    "var img=root.querySelector('img');"
    "function update(){var key=[];sliders.forEach(function(s){key.push(s.value);"
    "var labels=JSON.parse(s.dataset.labels);"
    "var text=labels[+s.value];s.parentNode.querySelector('output').textContent=text;"
    "s.setAttribute('aria-valuetext',text);});"
    "img.src='data:image/png;base64,'+frames[key.join(',')];"
    "root.dataset.key=key.join(',');}"
    "sliders.forEach(function(s){s.addEventListener('input',update);});})();"
)

Param = tuple[float, float, float] | tuple[float, float, float, float] | Sequence[Any]


def static_mode() -> bool:
    """True when figures are precomputed (the book build sets ``RLCOURSE_STATIC_WIDGETS``)."""
    return os.environ.get(STATIC_ENV, "").strip().lower() in {"1", "true", "yes", "on"}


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


def static_html(
    fn: Callable[..., Any],
    params: dict[str, Param],
    *,
    dpi: int = 90,
    initial: dict[str, Any] | None = None,
    labels: dict[str, str] | None = None,
) -> str:
    """HTML (with inline JS) showing ``fn`` precomputed over the grid of ``params``."""
    names = list(params)
    initial = initial or {}
    grids = {name: grid_values(spec, initial.get(name)) for name, spec in params.items()}
    total = int(np.prod([len(grids[n][0]) for n in names]))
    if total > MAX_FRAMES:
        raise ValueError(
            f"{total} precomputed frames is too many for a page (limit {MAX_FRAMES}); "
            "use coarser steps"
        )
    frames = {}
    for combo in itertools.product(*(range(len(grids[n][0])) for n in names)):
        kwargs = {n: grids[n][0][i] for n, i in zip(names, combo, strict=True)}
        png = render_png(fn, kwargs, dpi=dpi)
        frames[",".join(map(str, combo))] = base64.b64encode(png).decode("ascii")
    uid = "rlw-" + uuid.uuid4().hex[:8]
    start = [grids[n][0].index(grids[n][1]) for n in names]
    key = ",".join(map(str, start))
    script = _SCRIPT.replace("__UID__", uid)
    return (
        f'<div id="{uid}" class="rlcourse-slider" data-key="{key}">'
        + slider_rows({n: grids[n][0] for n in names}, start, labels)
        + f'<img alt="figure for the slider values" src="data:image/png;base64,{frames[key]}" '
        f'style="max-width:100%">'
        + f'<script type="application/json">{json.dumps(frames)}</script>'
        + f"<script>{script}</script></div>"
    )


class StaticFigure:
    """The static rendering: displays as HTML in a notebook output."""

    def __init__(self, markup: str) -> None:
        self.markup = markup

    def _repr_html_(self) -> str:
        return self.markup


def interactive_figure(
    fn: Callable[..., Any],
    *,
    static: bool | None = None,
    dpi: int = 90,
    initial: dict[str, Any] | None = None,
    labels: dict[str, str] | None = None,
    **params: Param,
):
    """Show ``fn(**params)`` with one slider per parameter.

    Parameters
    ----------
    fn : callable
        ``fn(**values) -> matplotlib.figure.Figure``; keep it fast (well under a second), since
        the live rendering calls it on every move and the book calls it once per grid point.
        Where building the figure is what costs the time, ``fn`` may set
        ``fig.slider_update`` (:data:`UPDATE_HOOK`) to a callable that takes the same keywords
        and puts their contents into that figure in place (new data, texts, limits; the axes
        stay where they are): the live rendering then builds one figure and redraws it through
        the hook on each move. The hook must leave the figure as ``fn`` would have drawn it
        for those values (the book still calls ``fn`` for each of its pictures); drawing the
        varying contents in ``fn`` through the hook itself keeps the two the same.
    static : bool, optional
        Force a rendering; by default static when ``RLCOURSE_STATIC_WIDGETS`` is set.
    dpi : int
        Resolution of the pictures.
    initial : dict, optional
        Starting value of some sliders, e.g. ``{"gamma": 0.9}`` (nearest grid value).
    labels : dict, optional
        Slider labels for some parameters, e.g. ``{"n": "n-step"}``; by default the book's
        symbol of the keyword (:data:`SYMBOLS`: ``lam`` shows as λ), else the keyword.
    **params
        Each parameter as ``(start, stop, step)``, ``(start, stop, step, initial)`` or a list of
        values. The static rendering draws every combination (at most 200).

    Returns
    -------
    rlcourse.live_panel.LivePanel or StaticFigure
        Displayed by the notebook when it is the cell's last expression.

    Examples
    --------
    >>> interactive_figure(plot_values_for, gamma=(0.0, 0.99, 0.09))  # doctest: +SKIP
    """
    if not params:
        raise ValueError("interactive_figure needs at least one parameter to vary")
    if static if static is not None else static_mode():
        return StaticFigure(static_html(fn, params, dpi=dpi, initial=initial, labels=labels))
    from rlcourse.live_panel import live_widget  # anywidget is imported only for a live panel

    return live_widget(fn, params, dpi=dpi, initial=initial, labels=labels)
