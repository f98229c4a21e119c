"""The slider call: live ipywidgets in JupyterLab, precomputed HTML in the book."""

from __future__ import annotations

import base64
import io
import json
import re

import matplotlib.pyplot as plt
import numpy as np
import pytest

from rlcourse.widgets import (
    PREFETCH_AFTER_MOVE,
    PREFETCH_PAUSE,
    FrozenLayout,
    grid_values,
    interactive_figure,
    static_mode,
)


def _figure(gamma: float, n: int = 10):
    fig, ax = plt.subplots(figsize=(2, 1.5))
    ax.plot(gamma ** np.arange(n))
    ax.set_title(f"gamma={gamma}")
    return fig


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
    box = interactive_figure(_figure, static=False, initial={"gamma": 0.9}, gamma=[0.0, 0.9])
    assert box.children[0].value == 0.9


def test_static_rendering_refuses_huge_grids() -> None:
    with pytest.raises(ValueError, match="too many"):
        interactive_figure(_figure, static=True, gamma=(0.0, 1.0, 0.01), n=(1, 10, 1))


def test_live_rendering_redraws_on_slider_move() -> None:
    box = interactive_figure(_figure, static=False, gamma=(0.0, 0.9, 0.3))
    slider, image, status = box.children
    before = image.value
    assert before[:4] == b"\x89PNG"
    slider.value = 0.0
    assert image.value != before
    assert "redrawn in" in status.value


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
    box = interactive_figure(_traces, static=False, lam=[0.0, 0.9], epsilon=[0.1])
    assert [s.description for s in box.children[:2]] == ["λ", "ε"]
    fig = interactive_figure(_figure, static=False, gamma=[0.5], labels={"gamma": "discount"})
    assert fig.children[0].description == "discount"
    static = interactive_figure(
        lambda temperature: _figure(temperature), static=True, temperature=[0.5]
    )._repr_html_()
    assert re.findall(r'<span class="rlw-name"[^>]*>(.*?)</span>', static) == ["κ"]


def test_live_rendering_keeps_each_picture_it_has_drawn() -> None:
    calls = []

    def counted(gamma: float):
        calls.append(gamma)
        return _figure(gamma)

    box = interactive_figure(counted, static=False, gamma=[0.0, 0.5, 0.9])
    slider, image, status = box.children
    first = image.value
    slider.value = 0.9
    slider.value = 0.0
    assert image.value == first and "shown again" in status.value
    slider.value = 0.9
    assert calls == [0.0, 0.9], "a value already shown is not drawn again"


def test_live_rendering_draws_the_other_values_ahead_nearest_first_in_a_running_loop() -> None:
    import asyncio

    calls = []
    # Other tests in the same worker may have left figures open: judge only this test's own.
    before = set(plt.get_fignums())

    def counted(gamma: float):
        calls.append(gamma)
        return _figure(gamma)

    async def session() -> None:
        box = interactive_figure(
            counted, static=False, initial={"gamma": 0.5}, gamma=[0.0, 0.25, 0.5, 0.75, 1.0]
        )
        slider, _, status = box.children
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
        slider.value = 0.0  # a move is handled before the next picture ahead
        assert "redrawn" in status.value and calls[-1] == 0.0
        await asyncio.sleep(wait)
        assert calls[-1] == 0.0, "nothing far is drawn ahead while the slider may still move"
        await asyncio.sleep(rest)
        assert calls == [0.5, 0.75, 0.25, 0.0, 1.0], "each value is drawn once"
        slider.value = 1.0
        assert "shown again" in status.value

    asyncio.run(session())
    assert set(plt.get_fignums()) <= before, "the drawn pictures' figures are closed"


def test_quick_moves_leave_one_chain_of_pictures_ahead() -> None:
    import asyncio

    calls = []

    def counted(gamma: float):
        calls.append(gamma)
        return _figure(gamma)

    async def session() -> None:
        box = interactive_figure(counted, static=False, initial={"gamma": 3}, gamma=(0, 6, 1))
        slider = box.children[0]
        for value in (4, 2, 3):  # three moves before the kernel is idle again
            slider.value = value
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
        first.children[0].value = 3  # panel a has drawn nothing ahead yet: drawn now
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


def test_live_rendering_reuses_a_hooked_figure_between_moves() -> None:
    import functools

    calls: list[str] = []
    box = interactive_figure(
        functools.partial(_hooked, calls=calls), static=False, lam=[0.0, 0.5, 0.9]
    )
    slider, image, _ = box.children
    first = image.value
    slider.value = 0.9
    assert image.value != first and calls == ["new", "update"]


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
