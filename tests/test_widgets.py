"""The slider call: a live panel in JupyterLab, precomputed HTML in the book."""

from __future__ import annotations

import base64
import io
import json
import re

import matplotlib.pyplot as plt
import numpy as np
import pytest

from rlcourse.live_panel import PREFETCH_AFTER_MOVE, PREFETCH_PAUSE, LivePanel
from rlcourse.widgets import FrozenLayout, grid_values, interactive_figure, static_mode


def _figure(gamma: float, n: int = 10):
    fig, ax = plt.subplots(figsize=(2, 1.5))
    ax.plot(gamma ** np.arange(n))
    ax.set_title(f"gamma={gamma}")
    return fig


class Page:
    """What the page of each live panel holds: the pictures the kernel sent it, by position
    ("i,j"), in the order they came (``LivePanel.send`` recorded instead of sent)."""

    def __init__(self) -> None:
        self.frames: dict[int, dict[str, bytes]] = {}
        self.sent: list[tuple[int, str]] = []

    def shown(self, panel: LivePanel) -> bytes:
        """The picture the page shows at the panel's position."""
        return self.frames[id(panel)][",".join(map(str, panel.index))]


@pytest.fixture
def page(monkeypatch: pytest.MonkeyPatch) -> Page:
    held = Page()

    def send(panel: LivePanel, content: dict, buffers: list | None = None) -> None:
        held.frames.setdefault(id(panel), {})[content["frame"]] = bytes(buffers[0])
        held.sent.append((id(panel), content["frame"]))

    monkeypatch.setattr(LivePanel, "send", send)
    return held


def _move(panel: LivePanel, **values) -> None:
    """Move sliders as the page does when they come to rest: it sets the panel's positions."""
    panel.index = [
        grid.index(values[name]) if name in values else i
        for (name, grid), i in zip(panel.grids.items(), panel.index, strict=True)
    ]


def test_grid_values_ranges_lists_and_initial() -> None:
    assert grid_values((0.0, 1.0, 0.25)) == ([0.0, 0.25, 0.5, 0.75, 1.0], 0.5)
    assert grid_values((0.0, 1.0, 0.25, 0.8))[1] == 0.75
    assert grid_values((1, 5, 2)) == ([1, 3, 5], 3)
    assert grid_values([0.9, 0.5]) == ([0.9, 0.5], 0.9)
    assert grid_values([0.0, 0.5, 0.9], 0.85) == ([0.0, 0.5, 0.9], 0.9)
    assert grid_values(["a", "b"], "b")[1] == "b"
    with pytest.raises(ValueError, match="not one of"):
        grid_values(["a", "b"], "c")
    with pytest.raises(ValueError, match="step > 0"):
        grid_values((0.0, 1.0, 0.0))
    with pytest.raises(ValueError):
        grid_values([])


def test_static_mode_follows_environment(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("RLCOURSE_STATIC_WIDGETS", "1")
    assert static_mode()
    monkeypatch.setenv("RLCOURSE_STATIC_WIDGETS", "")
    assert not static_mode()


def test_static_rendering_has_one_distinct_png_per_grid_point() -> None:
    before = set(plt.get_fignums())
    out = interactive_figure(_figure, static=True, gamma=[0.0, 0.5, 0.9], n=[5, 10])
    markup = out._repr_html_()
    frames = json.loads(re.search(r'<script type="application/json">(.*?)</script>', markup)[1])
    assert sorted(frames) == [f"{i},{j}" for i in range(3) for j in range(2)]
    pngs = {base64.b64decode(v)[:8] for v in frames.values()}
    assert pngs == {b"\x89PNG\r\n\x1a\n"}
    assert len(set(frames.values())) == 6, "each parameter combination draws its own figure"
    assert markup.count('type="range"') == 2
    assert "http" not in markup.replace('xmlns="http://www.w3.org/2000/svg"', "")
    assert set(plt.get_fignums()) <= before, "figures are closed after rendering"


def test_initial_values_start_both_renderings() -> None:
    out = interactive_figure(_figure, static=True, initial={"gamma": 0.9}, gamma=[0.0, 0.9])
    assert 'value="1"' in out._repr_html_()
    panel = interactive_figure(_figure, static=False, initial={"gamma": 0.9}, gamma=[0.0, 0.9])
    assert panel.index == [1] and panel.values == {"gamma": 0.9}
    assert 'value="1"' in panel.markup


def test_static_rendering_refuses_huge_grids() -> None:
    with pytest.raises(ValueError, match="too many"):
        interactive_figure(_figure, static=True, gamma=(0.0, 1.0, 0.01), n=(1, 10, 1))


def test_live_rendering_redraws_on_slider_move(page: Page) -> None:
    panel = interactive_figure(_figure, static=False, gamma=(0.0, 0.9, 0.3))
    before = page.shown(panel)
    assert before[:4] == b"\x89PNG"
    _move(panel, gamma=0.0)
    assert page.shown(panel) != before
    assert "redrawn in" in panel.status


def test_figure_function_must_return_a_figure() -> None:
    with pytest.raises(TypeError, match="must return a matplotlib Figure"):
        interactive_figure(lambda gamma: None, static=True, gamma=[0.5])
    with pytest.raises(ValueError, match="at least one parameter"):
        interactive_figure(_figure)


def _traces(lam: float, epsilon: float = 0.1):
    fig, ax = plt.subplots(figsize=(2, 1.5), layout="constrained")
    ax.plot((0.9 * lam) ** np.arange(10) * (1 - epsilon))
    return fig


def test_sliders_are_labelled_with_the_books_symbols() -> None:
    # book/notation.md: λ trace decay, ε exploration, γ discount, κ softmax temperature.
    markup = interactive_figure(_traces, static=True, lam=[0.0, 0.9], epsilon=[0.1])._repr_html_()
    names = re.findall(r'<span class="rlw-name"[^>]*>(.*?)</span>', markup)
    assert names == ["λ", "ε"]
    assert 'aria-label="λ"' in markup and ">lam<" not in markup
    panel = interactive_figure(_traces, static=False, lam=[0.0, 0.9], epsilon=[0.1])
    assert re.findall(r'<span class="rlw-name"[^>]*>(.*?)</span>', panel.markup) == ["λ", "ε"]
    sliders = panel.markup.split('<div class="rlw-picture">')[0]
    assert sliders.startswith("<label") and sliders in markup, "the live sliders are the book's"
    live = interactive_figure(_figure, static=False, gamma=[0.5], labels={"gamma": "discount"})
    assert ">discount<" in live.markup
    static = interactive_figure(
        lambda temperature: _figure(temperature), static=True, temperature=[0.5]
    )._repr_html_()
    assert re.findall(r'<span class="rlw-name"[^>]*>(.*?)</span>', static) == ["κ"]


def test_live_rendering_sends_each_picture_to_the_page_once(page: Page) -> None:
    calls = []

    def counted(gamma: float):
        calls.append(gamma)
        return _figure(gamma)

    panel = interactive_figure(counted, static=False, gamma=[0.0, 0.5, 0.9])
    first = page.shown(panel)
    _move(panel, gamma=0.9)
    _move(panel, gamma=0.0)
    assert page.shown(panel) == first and "shown again" in panel.status
    _move(panel, gamma=0.9)
    assert calls == [0.0, 0.9], "a value already shown is not drawn again"
    assert page.sent == [(id(panel), "0"), (id(panel), "2")], "nor sent again"
    # A page drawn anew (the notebook reopened) holds nothing and asks for every picture.
    panel._handle_custom_msg({"want": "all"}, [])
    assert page.sent[2:] == [(id(panel), "0"), (id(panel), "2")] and calls == [0.0, 0.9]


def test_a_panel_of_several_sliders_keys_its_pictures_by_both_positions(page: Page) -> None:
    panel = interactive_figure(_traces, static=False, lam=[0.0, 0.9], epsilon=[0.1, 0.3])
    assert panel.index == [0, 0] and panel.markup.count('type="range"') == 2
    first = page.shown(panel)
    _move(panel, epsilon=0.3)
    assert panel.values == {"lam": 0.0, "epsilon": 0.3}
    assert page.shown(panel) != first and sorted(page.frames[id(panel)]) == ["0,0", "0,1"]


def test_live_rendering_draws_the_other_values_ahead_nearest_first_in_a_running_loop(
    page: Page,
) -> None:
    import asyncio

    calls = []
    # Other tests in the same worker may have left figures open: judge only this test's own.
    before = set(plt.get_fignums())

    def counted(gamma: float):
        calls.append(gamma)
        return _figure(gamma)

    async def session() -> None:
        panel = interactive_figure(
            counted, static=False, initial={"gamma": 0.5}, gamma=[0.0, 0.25, 0.5, 0.75, 1.0]
        )
        assert calls == [0.5], "the first picture is drawn at once, the others later"
        await asyncio.sleep(0)
        assert calls == [0.5], "the kernel's other work first: a pause before drawing ahead"
        # Each picture ahead comes PREFETCH_PAUSE after the previous one ends, those one step
        # away at once, the others once the slider has rested PREFETCH_AFTER_MOVE: waits just
        # longer than those see exactly one more picture each (next value up first).
        wait, rest = 1.2 * PREFETCH_PAUSE, PREFETCH_AFTER_MOVE + 0.2 * PREFETCH_PAUSE
        await asyncio.sleep(wait)
        assert calls == [0.5, 0.75]
        await asyncio.sleep(wait)
        assert calls == [0.5, 0.75, 0.25]
        _move(panel, gamma=0.0)  # a move is handled before the next picture ahead
        assert "redrawn" in panel.status and calls[-1] == 0.0
        await asyncio.sleep(wait)
        assert calls[-1] == 0.0, "nothing far is drawn ahead while the slider may still move"
        await asyncio.sleep(rest)
        assert calls == [0.5, 0.75, 0.25, 0.0, 1.0], "each value is drawn once"
        _move(panel, gamma=1.0)
        assert "shown again" in panel.status
        assert sorted(page.frames[id(panel)]) == ["0", "1", "2", "3", "4"], "all in the page"

    asyncio.run(session())
    assert set(plt.get_fignums()) <= before, "the drawn pictures' figures are closed"


def test_quick_moves_leave_one_chain_of_pictures_ahead() -> None:
    import asyncio

    calls = []

    def counted(gamma: float):
        calls.append(gamma)
        return _figure(gamma)

    async def session() -> None:
        panel = interactive_figure(counted, static=False, initial={"gamma": 3}, gamma=(0, 6, 1))
        for value in (4, 2, 3):  # three moves before the kernel is idle again
            _move(panel, gamma=value)
        assert calls == [3, 4, 2]
        await asyncio.sleep(PREFETCH_AFTER_MOVE + 0.2 * PREFETCH_PAUSE)
        assert calls == [3, 4, 2, 5], "one picture ahead per pause, not one per move"

    asyncio.run(session())


def test_panels_share_one_chain_of_pictures_ahead_the_last_moved_first() -> None:
    import asyncio

    calls: list[tuple[str, float]] = []

    def counted(gamma: float, panel: str):
        calls.append((panel, gamma))
        return _figure(gamma)

    async def session() -> None:
        first = interactive_figure(
            lambda gamma: counted(gamma, "a"), static=False, initial={"gamma": 2}, gamma=(0, 4, 1)
        )
        interactive_figure(
            lambda gamma: counted(gamma, "b"), static=False, initial={"gamma": 2}, gamma=(0, 4, 1)
        )
        calls.clear()
        wait = 1.2 * PREFETCH_PAUSE
        await asyncio.sleep(wait)
        assert calls == [("b", 3)], "one picture per pause for all panels, the newest first"
        _move(first, gamma=3)  # panel a has drawn nothing ahead yet: drawn now
        assert calls[-1] == ("a", 3)
        await asyncio.sleep(wait)
        assert calls[-1] == ("a", 4), "the panel moved last goes first"
        for _ in range(100):
            if len(calls) == 8:
                break
            await asyncio.sleep(wait)
        assert sorted(calls) == [("a", v) for v in range(5) if v != 2] + [
            ("b", v) for v in range(5) if v != 2
        ], "then the other panel's pictures, each once"

    asyncio.run(session())


def _png_pixels(png: bytes) -> np.ndarray:
    return plt.imread(io.BytesIO(png), format="png")


def _hooked(lam: float, calls: list[str]):
    """_traces with an update hook, recording which of the two draws a picture."""
    calls.append("new")
    fig = _traces(lam)
    line = fig.axes[0].lines[0]

    def update(lam: float) -> None:
        calls.append("update")
        line.set_ydata((0.9 * lam) ** np.arange(10) * 0.9)
        line.axes.relim()
        line.axes.autoscale_view()

    fig.slider_update = update
    return fig


def test_live_figure_with_an_update_hook_is_built_once_and_draws_as_a_new_one() -> None:
    import functools

    from rlcourse.widgets import LiveFigure, render_png

    before = set(plt.get_fignums())
    calls: list[str] = []
    live = LiveFigure(functools.partial(_hooked, calls=calls))
    fresh = FrozenLayout()
    for lam in (0.0, 0.9, 0.5):
        kept = live.png({"lam": lam})
        new = render_png(_traces, {"lam": lam}, layout=fresh)
        np.testing.assert_array_equal(_png_pixels(kept), _png_pixels(new))
    assert calls == ["new", "update", "update"]
    assert live.figure is not None and live.figure.get_layout_engine() is None
    assert set(plt.get_fignums()) <= before, "the kept figure is not left to pyplot"
    # Without a hook, each picture is a new figure.
    calls.clear()
    plain = LiveFigure(lambda lam: _traces(lam))
    plain.png({"lam": 0.0}), plain.png({"lam": 0.9})
    assert plain.figure is None


def test_live_rendering_reuses_a_hooked_figure_between_moves(page: Page) -> None:
    import functools

    calls: list[str] = []
    panel = interactive_figure(
        functools.partial(_hooked, calls=calls), static=False, lam=[0.0, 0.5, 0.9]
    )
    first = page.shown(panel)
    _move(panel, lam=0.9)
    assert page.shown(panel) != first and calls == ["new", "update"]


def test_live_pictures_reuse_the_first_pictures_layout() -> None:
    from rlcourse.widgets import FrozenLayout, render_png

    figures = []

    def kept(lam: float):
        figures.append(_traces(lam))
        return figures[-1]

    layout = FrozenLayout()
    first = render_png(kept, {"lam": 0.0}, layout=layout)
    second = render_png(kept, {"lam": 0.9}, layout=layout)
    assert first[:4] == second[:4] == b"\x89PNG" and first != second
    bounds = figures[0].axes[0].get_position().bounds
    assert layout.positions is not None
    np.testing.assert_allclose(figures[1].axes[0].get_position().bounds, bounds)
    # The second figure was not laid out again: its engine was switched off.
    assert type(figures[1].get_layout_engine()).__name__ != "ConstrainedLayoutEngine"
