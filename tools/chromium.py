"""Headless Chromium (Debian's, driven by Playwright) that never leaves this machine: what the
browser tests and the slider benchmark open pages in.

:func:`launch` starts it with the flags a container needs and without its background traffic;
:func:`keep_on_localhost` makes a browser context abort, and record, every request that is not
for 127.0.0.1 (``data:`` and ``blob:`` URLs stay local too), so that a page that would fetch a
script or a font from a CDN shows up as a list of addresses rather than a silent success.
"""

from __future__ import annotations

from urllib.parse import urlparse

EXECUTABLE = "/usr/bin/chromium"
ARGS = [
    "--no-sandbox",
    "--disable-gpu",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--no-first-run",
]


def launch(playwright, executable: str = EXECUTABLE):
    """A headless Chromium browser from ``playwright`` (``sync_playwright()``'s object)."""
    return playwright.chromium.launch(executable_path=executable, headless=True, args=ARGS)


def keep_on_localhost(context) -> list[str]:
    """Abort every request of ``context`` that is not for 127.0.0.1; return the list that
    records their addresses."""
    blocked: list[str] = []

    def route(r) -> None:
        url = r.request.url
        if url.startswith(("data:", "blob:")) or urlparse(url).hostname == "127.0.0.1":
            r.continue_()
        else:
            blocked.append(url)
            r.abort()

    context.route("**/*", route)
    return blocked
