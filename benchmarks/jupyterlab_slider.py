"""Slider redraw time in a real JupyterLab, measured from the browser.

    .venv/bin/python benchmarks/jupyterlab_slider.py [--moves 6] [CHAPTER.md ...]

Starts JupyterLab on 127.0.0.1, opens each chapter (converted to a notebook with jupytext; all
chapters by default) in headless Chromium (Debian's, driven by Playwright; requests off
localhost are blocked), runs all its cells, then on every slider panel presses the arrow key
repeatedly and times each move from the key press until the new picture is in the page. That
is what a student waits for: browser event, comm message to the kernel, figure, PNG, comm
message back (the live rendering of ``rlcourse.widgets.interactive_figure``).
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
from pathlib import Path
from urllib.parse import urlparse

BIN = Path(sys.executable).parent
ROOT = Path(__file__).resolve().parents[1]


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _wait_idle(page) -> None:
    # The kernel must be connected (and done) before cells run or are measured.
    page.wait_for_function(
        "() => /ipykernel\\) \\| Idle/.test(document.body.innerText)", timeout=300_000
    )


def measure_chapter(page, port: int, token: str, name: str, moves: int) -> dict:
    # A workspace of its own per chapter, so that Lab does not reopen the previous one.
    workspace = name.split(".")[0]
    page.goto(
        f"http://127.0.0.1:{port}/lab/workspaces/{workspace}/tree/{name}?reset&token={token}"
    )
    page.wait_for_selector(".jp-Notebook .jp-Cell", timeout=60_000)
    _wait_idle(page)
    page.locator(".jp-Notebook").first.click(position={"x": 5, "y": 5})
    t0 = time.perf_counter()
    page.get_by_role("menuitem", name="Run", exact=True).click()
    page.get_by_role("menuitem", name="Run All Cells", exact=True).click()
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
        times = []
        for k in range(moves):
            before = img.get_attribute("src")
            handle.focus()
            t0 = time.perf_counter()
            page.keyboard.press("ArrowRight" if k % 2 == 0 else "ArrowLeft")
            img.element_handle().wait_for_element_state("stable")
            page.wait_for_function(
                "([el, prev]) => el.src !== prev && el.complete",
                arg=[img.element_handle(), before],
                timeout=60_000,
            )
            times.append(time.perf_counter() - t0)
        result["sliders"].append(
            {"median_s": statistics.median(times), "max_s": max(times), "moves": len(times)}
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
        ],
        env=env,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    blocked: list[str] = []
    results = {}
    try:
        for _ in range(200):
            try:
                socket.create_connection(("127.0.0.1", port), timeout=0.2).close()
                break
            except OSError:
                time.sleep(0.2)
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
            browser.close()
    finally:
        lab.terminate()
        lab.wait(timeout=30)
    results["blocked_requests"] = blocked
    print(json.dumps(results, indent=2))


if __name__ == "__main__":
    main()
