"""Slider panels for ε, λ, γ and friends: one call, two renderings.

A chapter calls :func:`interactive_figure` with a function that draws a figure and the
parameters to vary. In JupyterLab it returns a live panel (:mod:`rlcourse.live_panel`): the
kernel draws the pictures, the page keeps them and swaps them as the sliders move. In the built
book no kernel runs, so (when ``RLCOURSE_STATIC_WIDGETS=1``, which the book build sets:
:func:`rlcourse.book_build.static_mode`) the figure is drawn at build time for every point of
a small grid and shown with the same HTML range inputs and a few lines of inline JavaScript
that swap the pictures: the slider works on the published page, offline.

Both renderings label each slider with the symbol the book uses for its parameter (λ for
``lam``, ε for ``epsilon``, ...; :data:`rlcourse.slider_parts.SYMBOLS`), not the Python
keyword, and take their grids, sliders and pictures from :mod:`rlcourse.slider_parts`, whose
names are importable from here too. A figure function may attach an update hook
(:data:`rlcourse.slider_parts.UPDATE_HOOK`) to its figure: the live rendering then redraws
that one figure in place for other values instead of building a new one.
"""

from __future__ import annotations

import base64
import itertools
import json
import uuid
from collections.abc import Callable
from typing import Any

import numpy as np

from rlcourse.book_build import STATIC_ENV, static_mode
from rlcourse.slider_parts import (
    SYMBOLS,
    TIMINGS_ENV,
    UPDATE_HOOK,
    FrozenLayout,
    LiveFigure,
    Param,
    grid_values,
    render_png,
    slider_rows,
    symbol,
)

__all__ = [
    "MAX_FRAMES",
    "STATIC_ENV",
    "SYMBOLS",
    "TIMINGS_ENV",
    "UPDATE_HOOK",
    "FrozenLayout",
    "LiveFigure",
    "Param",
    "StaticFigure",
    "grid_values",
    "interactive_figure",
    "render_png",
    "slider_rows",
    "static_html",
    "static_mode",
    "symbol",
]

MAX_FRAMES = 200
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
        ``fig.slider_update`` (:data:`~rlcourse.slider_parts.UPDATE_HOOK`) to a callable that
        takes the same keywords and puts their contents into that figure in place (new data,
        texts, limits; the axes stay where they are): the live rendering then builds one
        figure and redraws it through the hook on each move. The hook must leave the figure as
        ``fn`` would have drawn it for those values (the book still calls ``fn`` for each of
        its pictures); drawing the varying contents in ``fn`` through the hook itself keeps the
        two the same.
    static : bool, optional
        Force a rendering; by default static when ``RLCOURSE_STATIC_WIDGETS`` is set.
    dpi : int
        Resolution of the pictures.
    initial : dict, optional
        Starting value of some sliders, e.g. ``{"gamma": 0.9}`` (nearest grid value).
    labels : dict, optional
        Slider labels for some parameters, e.g. ``{"n": "n-step"}``; by default the book's
        symbol of the keyword (:data:`~rlcourse.slider_parts.SYMBOLS`: ``lam`` shows as λ),
        else the keyword.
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
