"""Slider redraw time in a real JupyterLab, measured from the browser.

    .venv/bin/python benchmarks/jupyterlab_slider.py [--moves 6] [CHAPTER.md ...]

Starts JupyterLab on 127.0.0.1, opens each chapter (converted to a notebook with jupytext; all
chapters by default) in headless Chromium (Debian's, driven by Playwright; requests off
localhost are blocked), runs all its cells (through Lab's ``notebook:run-all-cells`` command,
not the menus, whose items can render too late on a loaded machine), then on every slider
panel presses the arrow key ``--moves`` times towards the farther end of the slider (values
not shown before, though the live rendering may have drawn them ahead while the kernel was
idle) and as many times back (values shown once already), and times each move
from the key press until the new picture is in the page. That is what a student waits for:
browser event, comm message to the kernel, figure, PNG, comm message back (the live rendering
of ``rlcourse.widgets.interactive_figure``). Each move is timed twice: by the clock of this
script (``median_s``, ...: includes Playwright's round trips to the browser) and inside the
page, from the key's event to the new picture decoded (``in_page_median_s``, ...).
"""

from __future__ import annotations

import argparse
import json
import os
import socket
import statistics
import subprocess
import sys
import tempfile
import time
import urllib.request
from pathlib import Path
from urllib.parse import urlparse

BIN = Path(sys.executable).parent
ROOT = Path(__file__).resolve().parents[1]


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _wait_for_server(lab: subprocess.Popen, port: int, token: str, timeout: float = 300) -> None:
    """Wait until Lab answers its REST API (a loaded machine can take a minute to start it)."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if lab.poll() is not None:
            raise RuntimeError(f"jupyter-lab exited with code {lab.returncode} before serving")
        try:
            url = f"http://127.0.0.1:{port}/api/status?token={token}"
            with urllib.request.urlopen(url, timeout=2) as response:
                if response.status == 200:
                    return
        except OSError:
            time.sleep(0.5)
    raise TimeoutError(f"jupyter-lab did not answer on port {port} within {timeout:.0f} s")


def _shut_down_kernels(port: int, token: str) -> None:
    """Stop every kernel, so that a chapter measured earlier (whose panels may still be drawing
    pictures ahead) does not share the machine with the next one."""
    base = f"http://127.0.0.1:{port}/api/kernels"
    with urllib.request.urlopen(f"{base}?token={token}", timeout=30) as response:
        kernels = json.load(response)
    for kernel in kernels:
        request = urllib.request.Request(f"{base}/{kernel['id']}?token={token}", method="DELETE")
        urllib.request.urlopen(request, timeout=60).close()


def _wait_idle(page) -> None:
    # The kernel must be connected (and done) before cells run or are measured.
    page.wait_for_function(
        "() => /ipykernel\\) \\| Idle/.test(document.body.innerText)", timeout=300_000
    )


# Times one move inside the page, from the key's event to the new picture decoded: what the
# student waits for, without Playwright's own round trips (each a message to the browser and
# back, on a loaded machine tens of milliseconds) that the wall-clock time includes.
_STOPWATCH = """img => {
  const watch = {pressed: null, shown: null};
  window.__rlwStopwatch = watch;
  const prev = img.src;
  document.addEventListener('keydown', e => { watch.pressed = e.timeStamp; },
                            {capture: true, once: true});
  const seen = new MutationObserver(() => {
    if (img.src === prev) return;
    seen.disconnect();
    img.decode().catch(() => null).then(() => { watch.shown = performance.now(); });
  });
  seen.observe(img, {attributes: true, attributeFilter: ['src']});
}"""


def measure_chapter(page, port: int, token: str, name: str, moves: int) -> dict:
    # A workspace of its own per chapter, so that Lab does not reopen the previous one.
    workspace = name.split(".")[0]
    page.goto(
        f"http://127.0.0.1:{port}/lab/workspaces/{workspace}/tree/{name}?reset&token={token}"
    )
    page.wait_for_selector(".jp-Notebook .jp-Cell", timeout=60_000)
    _wait_idle(page)
    # Run the cells through Lab's command registry (exposed by --LabApp.expose_app_in_browser)
    # rather than through the menu bar, whose items render late on a loaded machine.
    page.wait_for_function(
        "() => window.jupyterapp"
        " && window.jupyterapp.commands.isEnabled('notebook:run-all-cells')",
        timeout=120_000,
    )
    t0 = time.perf_counter()
    page.evaluate("() => window.jupyterapp.commands.execute('notebook:run-all-cells')")
    # Done when every code cell shows an execution count ("[12]:", not "[ ]:" or "[*]:").
    page.wait_for_function(
        "() => { const p = [...document.querySelectorAll('.jp-CodeCell .jp-InputPrompt')];"
        " return p.length > 0 && p.every(e => /\\[\\d+\\]/.test(e.textContent)); }",
        timeout=180_000,
    )
    run_all = time.perf_counter() - t0
    panels = page.locator(".jp-OutputArea-output .widget-vbox:has(.noUi-handle)")
    result = {"run_all_s": run_all, "sliders": []}
    for i in range(panels.count()):
        panel = panels.nth(i)
        panel.scroll_into_view_if_needed()
        img = panel.locator("img").first
        img.wait_for(state="attached", timeout=60_000)
        handle = panel.locator(".noUi-handle").first
        # Out towards the farther end (values never shown before), then back over the same
        # values (each shown once already, which the live rendering keeps).
        now = float(handle.get_attribute("aria-valuenow"))
        low = float(handle.get_attribute("aria-valuemin"))
        high = float(handle.get_attribute("aria-valuemax"))
        out, back = (
            ("ArrowRight", "ArrowLeft") if high - now >= now - low else ("ArrowLeft", "ArrowRight")
        )
        times: dict[str, list[float]] = {"new": [], "revisit": []}
        in_page: dict[str, list[float]] = {"new": [], "revisit": []}
        for kind, key in [("new", out)] * moves + [("revisit", back)] * moves:
            before = img.get_attribute("src")
            value = handle.get_attribute("aria-valuenow")
            handle.focus()
            page.evaluate(_STOPWATCH, img.element_handle())
            t0 = time.perf_counter()
            page.keyboard.press(key)
            if handle.get_attribute("aria-valuenow") == value:
                continue  # at the end of its range: nothing to redraw
            page.wait_for_function(
                "([el, prev]) => el.src !== prev && el.complete",
                arg=[img.element_handle(), before],
                timeout=60_000,
            )
            times[kind].append(time.perf_counter() - t0)
            page.wait_for_function("() => window.__rlwStopwatch.shown !== null", timeout=60_000)
            watch = page.evaluate("() => window.__rlwStopwatch")
            in_page[kind].append((watch["shown"] - watch["pressed"]) / 1000)
        every = times["new"] + times["revisit"]
        every_in_page = in_page["new"] + in_page["revisit"]
        result["sliders"].append(
            {
                "median_s": statistics.median(every),
                "new_value_median_s": statistics.median(times["new"]),
                "revisit_median_s": statistics.median(times["revisit"]),
                "max_s": max(every),
                "moves": len(every),
                "in_page_median_s": statistics.median(every_in_page),
                "in_page_new_value_median_s": statistics.median(in_page["new"]),
                "in_page_revisit_median_s": statistics.median(in_page["revisit"]),
            }
        )
    return result


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("chapters", nargs="*", type=Path)
    parser.add_argument("--moves", type=int, default=6)
    args = parser.parse_args()
    import jupytext
    from playwright.sync_api import sync_playwright

    chapters = args.chapters or sorted((ROOT / "book" / "chapters").glob("*.md"))
    work = Path(tempfile.mkdtemp(prefix="rlcourse-lab-"))
    names = []
    for chapter in chapters:
        nb = jupytext.read(chapter)
        if "interactive_figure(" not in chapter.read_text():
            continue
        jupytext.write(nb, work / f"{chapter.stem}.ipynb")
        names.append(f"{chapter.stem}.ipynb")
    port, token = _free_port(), "rlcourse-bench"
    env = dict(os.environ, PATH=f"{BIN}{os.pathsep}{os.environ.get('PATH', '')}")
    env.pop("MPLBACKEND", None)
    env.pop("RLCOURSE_STATIC_WIDGETS", None)
    lab = subprocess.Popen(
        [
            str(BIN / "jupyter-lab"),
            "--no-browser",
            "--allow-root",
            f"--port={port}",
            "--ip=127.0.0.1",
            f"--IdentityProvider.token={token}",
            f"--ServerApp.root_dir={work}",
            "--LabApp.news_url=",
            "--LabApp.expose_app_in_browser=True",
        ],
        env=env,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    blocked: list[str] = []
    results = {}
    try:
        _wait_for_server(lab, port, token)
        with sync_playwright() as pw:
            browser = pw.chromium.launch(
                executable_path="/usr/bin/chromium",
                headless=True,
                args=["--no-sandbox", "--disable-gpu", "--disable-background-networking"],
            )
            context = browser.new_context(viewport={"width": 1400, "height": 1000})

            def route(r):
                url = r.request.url
                if url.startswith(("data:", "blob:")) or urlparse(url).hostname == "127.0.0.1":
                    r.continue_()
                else:
                    blocked.append(url)
                    r.abort()

            context.route("**/*", route)
            for name in names:
                page = context.new_page()
                try:
                    results[name] = measure_chapter(page, port, token, name, args.moves)
                except Exception as err:
                    shot = work / f"{name}.png"
                    page.screenshot(path=str(shot))
                    results[name] = {
                        "error": f"{type(err).__name__}: {err}"[:300],
                        "screenshot": str(shot),
                    }
                print(name, json.dumps(results[name]), flush=True)
                page.close()
                _shut_down_kernels(port, token)
            browser.close()
    finally:
        lab.terminate()
        lab.wait(timeout=30)
    results["blocked_requests"] = blocked
    print(json.dumps(results, indent=2))


if __name__ == "__main__":
    main()
