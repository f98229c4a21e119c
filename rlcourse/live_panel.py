"""The live rendering of a slider panel: pictures drawn by the kernel, swapped by the page.

:func:`rlcourse.widgets.interactive_figure` returns a :class:`LivePanel` in a running kernel.
The panel is one widget (an `anywidget`_) with the same sliders as the book's precomputed
panels (HTML range inputs, labelled with the book's symbols). Its few lines of JavaScript keep
every picture the kernel has sent, decoded, and show the one of the sliders' positions as soon
as a slider moves, with no message to the kernel and back; a picture that has not arrived yet
is asked of the kernel, and until it comes the last one stays in view.

The kernel draws the picture asked for at once, and the others ahead while it is idle, nearest
first (those one step away first, the rest once the slider has rested), and sends each to the
page when drawn. So a move usually shows at once, and otherwise waits at most for the one
picture being drawn when it came. A panel redraws a figure with an update hook in place
(:class:`rlcourse.slider_parts.LiveFigure`).

.. _anywidget: https://anywidget.dev
"""

from __future__ import annotations

import asyncio
import itertools
import time
from collections import OrderedDict
from collections.abc import Callable
from typing import Any

import anywidget
import traitlets

from rlcourse.slider_parts import LiveFigure, Param, grid_values, slider_rows

#: Pictures the kernel keeps per panel (the page keeps all it was sent).
LIVE_CACHE_SIZE = 256
#: Pictures the kernel draws ahead of the student, nearest positions first.
PREFETCH_AHEAD = 32
#: Seconds the kernel waits after each picture drawn ahead before the next one.
PREFETCH_PAUSE = 0.05
#: Seconds without a move before the kernel draws ahead more than one step away: a picture
#: cannot be interrupted, so one begun while the slider is still moving would hold up the next
#: move (the positions one step away are drawn at once: the next move may want one).
PREFETCH_AFTER_MOVE = 0.4

# The page's side. Pictures come as custom messages {"frame": "i,j"} with the PNG as a buffer
# and are decoded before they are kept, so that showing one is a swap of elements. A move
# shows the kept picture at once ("input", also while dragging) and tells the kernel where the
# sliders rest ("change"); a page (re)drawn asks for every picture the kernel still has.
_ESM = """
function render({ model, el }) {
  el.classList.add("rlcourse-slider", "rlw-live");
  el.innerHTML = model.get("markup");
  const sliders = [...el.querySelectorAll("input.rlw-slider")];
  const holder = el.querySelector(".rlw-picture");
  const status = el.querySelector(".rlw-status");
  const frames = new Map();
  const key = () => sliders.map((s) => s.value).join(",");
  const readout = (s) => {
    const text = JSON.parse(s.dataset.labels)[+s.value];
    s.parentNode.querySelector("output").textContent = text;
    s.setAttribute("aria-valuetext", text);
  };
  const show = () => {
    const img = frames.get(key());
    if (img !== undefined && holder.firstChild !== img) holder.replaceChildren(img);
    el.dataset.key = key();
    el.dataset.shown = holder.firstChild ? holder.firstChild.dataset.key : "";
  };
  model.get("index").forEach((i, k) => { sliders[k].value = i; readout(sliders[k]); });
  const onFrame = (msg, buffers) => {
    if (msg.frame === undefined) return;
    const img = new Image();
    img.alt = "figure for the slider values";
    img.style.maxWidth = "100%";
    img.dataset.key = msg.frame;
    img.src = URL.createObjectURL(new Blob([buffers[0]], { type: "image/png" }));
    img.decode().catch(() => null).then(() => {
      const old = frames.get(msg.frame);
      frames.set(msg.frame, img);
      if (msg.frame === key() || holder.firstChild === old) show();
      if (old !== undefined && old !== holder.firstChild) URL.revokeObjectURL(old.src);
    });
  };
  const onStatus = () => { status.innerHTML = model.get("status"); };
  model.on("msg:custom", onFrame);
  model.on("change:status", onStatus);
  onStatus();
  const moveKeys = /^(Arrow(Left|Right|Up|Down)|Home|End|PageUp|PageDown)$/;
  sliders.forEach((s) => {
    // A focused slider's keys move the slider, not the notebook's selection of cells.
    s.addEventListener("keydown", (e) => { if (moveKeys.test(e.key)) e.stopPropagation(); });
    s.addEventListener("input", () => { readout(s); show(); });
    s.addEventListener("change", () => {
      model.set("index", sliders.map((x) => +x.value));
      model.save_changes();
    });
  });
  model.send({ want: "all" });
  return () => {
    model.off("msg:custom", onFrame);
    model.off("change:status", onStatus);
    frames.forEach((img) => URL.revokeObjectURL(img.src));
  };
}
export default { render };
"""


class LivePanel(anywidget.AnyWidget):
    """A slider panel in a running kernel (see the module's description).

    ``index`` holds each slider's position (set by the page when a slider comes to rest);
    :attr:`values` the parameter values there. Setting ``index`` from Python moves the panel.
    """

    _esm = traitlets.Unicode(_ESM).tag(sync=True)
    markup = traitlets.Unicode().tag(sync=True)
    index = traitlets.List(traitlets.Int()).tag(sync=True)
    status = traitlets.Unicode().tag(sync=True)

    def __init__(self, grids: dict[str, list[Any]], **kwargs: Any) -> None:
        super().__init__(**kwargs)
        self.grids = grids

    @property
    def values(self) -> dict[str, Any]:
        """The parameter values at the sliders' positions."""
        return {n: g[i] for (n, g), i in zip(self.grids.items(), self.index, strict=True)}


def live_widget(
    fn: Callable[..., Any],
    params: dict[str, Param],
    *,
    dpi: int = 90,
    initial: dict[str, Any] | None = None,
    labels: dict[str, str] | None = None,
) -> LivePanel:
    """The live rendering of ``fn`` over the grids of ``params`` (a :class:`LivePanel`).

    Each picture is kept (up to :data:`LIVE_CACHE_SIZE`) and sent to the page once, so a
    move back to a position costs no drawing and no message; new pictures reuse the first
    one's layout, or its very figure when that has an update hook (:class:`LiveFigure`). In a
    running kernel, the pictures of the other positions (up to :data:`PREFETCH_AHEAD`) are
    drawn while the student looks (those one step away at once, the others from
    :data:`PREFETCH_AFTER_MOVE` after the last move), one at a time with a pause between
    them (:data:`PREFETCH_PAUSE`) in which the kernel handles its messages, the panel moved
    last first.
    """
    initial = initial or {}
    grids, start = {}, []
    for name, spec in params.items():
        values, first = grid_values(spec, initial.get(name))
        grids[name] = values
        start.append(values.index(first))
    markup = (
        slider_rows(grids, start, labels)
        + '<div class="rlw-picture"></div><div class="rlw-status"></div>'
    )
    panel = LivePanel(grids, markup=markup, index=start)
    pictures = LiveFigure(fn, dpi=dpi)
    cache: OrderedDict[tuple[int, ...], bytes] = OrderedDict()
    sent: set[tuple[int, ...]] = set()  # the pictures the page holds
    pending: list[tuple[int, tuple[int, ...]]] = []  # (steps away, position), nearest first
    moved = [time.monotonic()]  # when a slider last moved (or the panel was shown)

    def send(position: tuple[int, ...]) -> None:
        if position not in sent:
            panel.send({"frame": ",".join(map(str, position))}, buffers=[cache[position]])
            sent.add(position)

    def draw(position: tuple[int, ...]) -> None:
        if position not in cache:
            kwargs = {n: g[i] for (n, g), i in zip(grids.items(), position, strict=True)}
            cache[position] = pictures.png(kwargs)
            if len(cache) > LIVE_CACHE_SIZE:
                cache.popitem(last=False)
        cache.move_to_end(position)
        send(position)

    def ahead() -> float | None:
        """Draw one picture ahead (0.0); or the seconds until the next is due; or None when
        there are none left. The pictures one step away are due at once (the next move is
        likely to want one), the others once the sliders have rested."""
        while pending:
            steps, position = pending[0]
            if position in cache:
                pending.pop(0)
                send(position)
                continue
            rest = PREFETCH_AFTER_MOVE - (time.monotonic() - moved[0])
            if steps > 1 and rest > 0:
                return rest
            pending.pop(0)
            try:
                draw(position)
            except Exception:  # noqa: BLE001 - a failing value shows when moved to
                pass
            return 0.0
        return None

    def redraw(_change: Any = None) -> None:
        t0 = time.perf_counter()
        position = tuple(panel.index)
        how = "shown again" if position in cache else "redrawn"
        draw(position)
        panel.status = f"<small>{how} in {time.perf_counter() - t0:.2f} s</small>"
        pending[:] = _nearest_first([len(g) for g in grids.values()], position)
        moved[0] = time.monotonic()
        _draw_ahead_soon(ahead)

    def on_message(_widget: Any, content: Any, _buffers: Any) -> None:
        if isinstance(content, dict) and content.get("want") == "all":
            sent.clear()  # a new page holds nothing yet
            for position in list(cache):
                send(position)

    panel.observe(redraw, names="index")
    panel.on_msg(on_message)
    redraw()
    return panel


# The panels with pictures to draw ahead, the one moved (or shown) last first, and the one
# pending turn of drawing: one chain for all the panels of a kernel, so that a move waits at
# most for one picture, whichever panel it is for, and the panel in use goes first.
_AHEAD: list[Callable[[], float | None]] = []
_AHEAD_TIMER: list[asyncio.TimerHandle] = []


def _draw_ahead_soon(panel: Callable[[], float | None]) -> None:
    """Put ``panel`` first in line and (re)start the chain after a pause
    (:data:`PREFETCH_PAUSE`). ``panel()`` draws one of its pictures ahead and returns 0.0,
    or returns the seconds until its next picture is due, or None when it has none left."""
    if panel in _AHEAD:
        _AHEAD.remove(panel)
    _AHEAD.insert(0, panel)
    for handle in _AHEAD_TIMER:
        handle.cancel()  # a move restarts the pause
    _AHEAD_TIMER.clear()
    try:
        loop = asyncio.get_running_loop()
    except RuntimeError:  # not in a kernel's event loop: draw on demand only
        return
    # Not call_soon: a kernel takes several turns of its loop to handle one message, and a
    # picture drawn at each turn would make a move wait for several. After a pause a message
    # that has arrived meanwhile is handled whole before the next picture, so a move waits at
    # most for the one being drawn when it came.
    _AHEAD_TIMER.append(loop.call_later(PREFETCH_PAUSE, _draw_one_ahead))


def _draw_one_ahead() -> None:
    _AHEAD_TIMER.clear()
    while _AHEAD:
        due = _AHEAD[0]()
        if due is None:
            _AHEAD.pop(0)  # that panel has drawn all its pictures ahead
            continue
        # The panel in use waits for its slider to rest; the others wait behind it.
        delay = max(due, PREFETCH_PAUSE)
        _AHEAD_TIMER.append(asyncio.get_running_loop().call_later(delay, _draw_one_ahead))
        return


def _nearest_first(
    sizes: list[int], position: tuple[int, ...]
) -> list[tuple[int, tuple[int, ...]]]:
    """Up to :data:`PREFETCH_AHEAD` other positions of sliders with ``sizes`` positions each,
    with their steps from ``position``, nearest first (one step up before one step down)."""
    offsets = []
    for size, i in zip(sizes, position, strict=True):
        steps = sorted(range(size), key=lambda j: (abs(j - i), j < i))
        offsets.append([(abs(j - i), j) for j in steps[: PREFETCH_AHEAD + 1]])
    combos = sorted(itertools.product(*offsets), key=lambda c: sum(s for s, _ in c))
    return [
        (sum(s for s, _ in combo), tuple(j for _, j in combo))
        for combo in combos[1 : PREFETCH_AHEAD + 1]
    ]
