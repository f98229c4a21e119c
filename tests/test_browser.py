"""The built site in headless Chromium (Debian's, driven by Playwright), with every request
that is not for the local server blocked and recorded: each page loads without a JavaScript
error (uncaught or on the console), math renders, figures load, the sliders move and change
their figure, and nothing leaves localhost."""

from __future__ import annotations

import functools
import http.server
import threading
from collections.abc import Iterator
from pathlib import Path

import pytest

from tests.test_book import toc_files
from tools.chromium import keep_on_localhost

pytestmark = pytest.mark.xdist_group("book")


class _Quiet(http.server.SimpleHTTPRequestHandler):
    def log_message(self, *args: object) -> None:
        pass


@pytest.fixture(scope="module")
def site(built_book: Path) -> Iterator[str]:
    handler = functools.partial(_Quiet, directory=str(built_book))
    server = http.server.ThreadingHTTPServer(("127.0.0.1", 0), handler)
    thread = threading.Thread(target=server.serve_forever, daemon=True)
    thread.start()
    yield f"http://127.0.0.1:{server.server_address[1]}"
    server.shutdown()


@pytest.fixture
def page(browser, site):
    context = browser.new_context()
    blocked = keep_on_localhost(context)
    failed: list[str] = []
    p = context.new_page()
    errors: list[str] = []
    p.on("response", lambda resp: failed.append(resp.url) if resp.status >= 400 else None)
    p.on("requestfailed", lambda req: None if req.url in blocked else failed.append(req.url))
    p.on("pageerror", lambda err: errors.append(f"page error: {err}"))
    p.on(
        "console",
        lambda msg: (
            errors.append(f"console {msg.type}: {msg.text}") if msg.type == "error" else None
        ),
    )
    p.blocked, p.failed, p.errors = blocked, failed, errors
    yield p
    context.close()


@pytest.mark.parametrize("name", toc_files())
def test_page_loads_offline_with_math_and_figures(page, site, name) -> None:
    response = page.goto(f"{site}/{name}.html", wait_until="networkidle")
    assert response is not None and response.status == 200
    if page.locator(".math").count():
        page.wait_for_selector("mjx-container", state="attached", timeout=20_000)
        assert page.locator("mjx-container").count() >= page.locator(".math").count() // 2
        assert page.locator("mjx-merror").count() == 0, "MathJax reported a TeX error"
    broken = page.evaluate(
        "Array.from(document.images).filter(i => !(i.complete && i.naturalWidth > 0))"
        ".map(i => i.src.slice(0, 80))"
    )
    assert broken == [], f"images that did not load: {broken}"
    assert page.blocked == [], f"requests that tried to leave localhost: {page.blocked}"
    assert page.failed == [], f"local requests that failed: {page.failed}"
    assert page.errors == [], f"JavaScript errors on {name}: {page.errors}"


def _slider_pages() -> list[str]:
    return [p for p in toc_files() if p.startswith("chapters/")]


@pytest.mark.parametrize("name", _slider_pages())
def test_sliders_move_and_change_the_figure(page, site, name) -> None:
    page.goto(f"{site}/{name}.html", wait_until="networkidle")
    panels = page.locator(".rlcourse-slider")
    for i in range(panels.count()):
        panel = panels.nth(i)
        panel.scroll_into_view_if_needed()
        slider = panel.locator("input.rlw-slider").first
        before_src = panel.locator("img").get_attribute("src")
        before_label = panel.locator("output").first.inner_text()
        value = int(slider.input_value())
        slider.focus()
        key = "ArrowLeft" if value == int(slider.get_attribute("max")) else "ArrowRight"
        page.keyboard.press(key)
        assert int(slider.input_value()) != value, "the slider moved"
        assert panel.locator("img").get_attribute("src") != before_src, "the figure changed"
        assert panel.locator("output").first.inner_text() != before_label, "the label changed"
        assert slider.get_attribute("aria-valuetext") == panel.locator("output").first.inner_text()
        assert page.evaluate(
            "el => el.complete && el.naturalWidth > 0", panel.locator("img").element_handle()
        )
    assert page.blocked == []
    assert page.errors == [], f"JavaScript errors while moving the sliders: {page.errors}"


def test_sliders_show_the_books_symbols(page, site) -> None:
    # book/notation.md: γ discount, λ trace decay, ε exploration; never the Python keyword.
    expected = {"02-mdp": "γ", "05-mc-td": "λ", "06-td-control": "ε"}
    for chapter, symbol in expected.items():
        page.goto(f"{site}/chapters/{chapter}.html", wait_until="networkidle")
        labels = page.locator(".rlcourse-slider label span").all_inner_texts()
        assert symbol in labels, f"{chapter}: slider labels {labels}, expected {symbol}"
        assert not {"gamma", "lam", "epsilon"} & set(labels), labels
