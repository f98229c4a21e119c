"""The live panel's page side (its JavaScript) in headless Chromium, against a stand-in for the
widget's model: pictures kept and shown at once, moves told to the kernel when the slider
rests, a missing picture waited for with the old one in view, keys kept from the notebook."""

from __future__ import annotations

import base64

from rlcourse import live_panel
from rlcourse.widgets import render_png
from tests.test_widgets import _figure

# A model as anywidget hands it to render(): get/set/save_changes/on/off/send, recorded.
_HARNESS = """([markup, index]) => {
  const state = {markup, index, status: "<small>drawn</small>"};
  const listeners = {};
  const log = {sent: [], saved: [], keysBelow: []};
  const model = {
    get: (k) => state[k],
    set: (k, v) => { state[k] = v; },
    save_changes: () => log.saved.push([...state.index]),
    on: (e, f) => { (listeners[e] = listeners[e] || []).push(f); },
    off: (e, f) => { listeners[e] = (listeners[e] || []).filter((g) => g !== f); },
    send: (m) => log.sent.push(m),
  };
  const emit = (e, ...args) => (listeners[e] || []).forEach((f) => f(...args));
  const frame = (key, b64) => {
    const bytes = Uint8Array.from(atob(b64), (c) => c.charCodeAt(0));
    emit("msg:custom", {frame: key}, [new DataView(bytes.buffer)]);
  };
  document.addEventListener("keydown", (e) => log.keysBelow.push(e.key));
  const el = document.getElementById("root");
  window.t = {state, log, emit, frame, el, cleanup: window.panel.render({model, el})};
}"""


def _shown(page) -> str | None:
    return page.evaluate(
        "() => { const i = t.el.querySelector('.rlw-picture img');"
        " return i ? i.dataset.key : null; }"
    )


def test_the_page_keeps_the_pictures_and_swaps_them_itself(browser) -> None:
    values = [0.0, 0.5, 0.9]
    panel = live_panel.live_widget(_figure, {"gamma": values}, initial={"gamma": 0.5})
    pngs = [base64.b64encode(render_png(_figure, {"gamma": g})).decode("ascii") for g in values]
    page = browser.new_page()
    errors: list[str] = []
    page.on("pageerror", lambda err: errors.append(str(err)))
    page.set_content('<div id="root"></div>')
    module = live_panel._ESM.replace("export default { render };", "window.panel = { render };")
    page.add_script_tag(content=module, type="module")
    page.wait_for_function("() => window.panel !== undefined")
    page.evaluate(_HARNESS, [panel.markup, panel.index])

    # A page drawn anew asks the kernel for every picture it has; the sliders start at the
    # model's positions, with their values shown.
    assert page.evaluate("() => t.log.sent") == [{"want": "all"}]
    slider = page.locator("input.rlw-slider")
    assert slider.input_value() == "1"
    assert page.locator("output.rlw-value").text_content() == "0.5"
    assert page.locator(".rlw-status").inner_html() == "<small>drawn</small>"
    assert _shown(page) is None

    # The picture of the current position is shown once decoded; another one is kept.
    page.evaluate("([a, b]) => { t.frame('1', a); t.frame('0', b); }", [pngs[1], pngs[0]])
    page.wait_for_function("() => t.el.querySelector('.rlw-picture img') !== null")
    assert _shown(page) == "1"

    # A move to a kept picture shows it in the same event, before any word from the kernel,
    # and tells the kernel where the slider rests; the notebook never sees the arrow key.
    slider.focus()
    page.wait_for_timeout(100)  # let picture "0" finish decoding
    page.keyboard.press("ArrowLeft")
    assert _shown(page) == "0" and page.locator("output.rlw-value").text_content() == "0"
    assert slider.get_attribute("aria-valuetext") == "0", "a screen reader hears the value"
    assert page.evaluate("() => t.log.saved") == [[0]]
    page.keyboard.press("x")
    assert page.evaluate("() => t.log.keysBelow") == ["x"], "only the slider's keys are kept"

    # A move to a picture not yet sent keeps the last one in view until it comes.
    page.keyboard.press("End")
    assert page.evaluate("() => t.log.saved") == [[0], [2]]
    assert _shown(page) == "0" and page.locator("output.rlw-value").text_content() == "0.9"
    page.evaluate("(c) => t.frame('2', c)", pngs[2])
    page.wait_for_function("() => t.el.querySelector('.rlw-picture img').dataset.key === '2'")
    page.evaluate("() => { t.state.status = 'shown again'; t.emit('change:status'); }")
    assert page.locator(".rlw-status").inner_html() == "shown again"

    # Taken off the page, the panel listens no more.
    page.evaluate("() => { t.cleanup(); t.state.status = 'late'; t.emit('change:status'); }")
    assert page.locator(".rlw-status").inner_html() == "shown again"
    assert errors == []
    page.close()
