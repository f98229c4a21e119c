"""Slider redraw time in a real JupyterLab, measured from the browser.

    .venv/bin/python benchmarks/jupyterlab_slider.py [--moves 6] [--pause 0] [CHAPTER.md ...]

Starts JupyterLab on 127.0.0.1 (``tools/jupyterlab.py``), opens each chapter (converted to a
notebook with jupytext; all chapters by default) in headless Chromium (Debian's, driven by
Playwright; requests off localhost are blocked), runs all its cells, then on every slider panel
presses the arrow key ``--moves`` times towards the farther end of the slider (values not shown
before, though the kernel may have drawn them ahead while idle) and as many times back (values
shown once already, which the page keeps), each press ``--pause`` seconds after the previous
picture showed (0: at once, faster than a student clicks), and times each move from the key
press until the new picture is in the page. That is what a student waits for (the live panel of
``rlcourse.widgets.interactive_figure``): for a picture the page already holds, the page's own
swap; otherwise also the message to the kernel, the figure, the PNG and the message back. Each
move is timed twice: by the clock of this script (``median_s``, ...: includes Playwright's round
trips to the browser) and inside the page, from the key's event to the new picture decoded
(``in_page_median_s``, ...).
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from tools import chromium  # noqa: E402
from tools.chromium import keep_on_localhost  # noqa: E402
from tools.jupyterlab import Lab, run_all_cells  # noqa: E402

# Times one move inside the page, from the key's event to the new picture decoded: what the
# student waits for, without Playwright's own round trips (each a message to the browser and
# back, on a loaded machine tens of milliseconds) that the wall-clock time includes. The panel
# shows its picture as the one element in ``.rlw-picture``: a move puts another one there, at
# once when the page holds it, else when the kernel's picture has come.
_STOPWATCH = """panel => {
  const watch = {pressed: null, shown: null};
  window.__rlwStopwatch = watch;
  const holder = panel.querySelector('.rlw-picture');
  const prev = holder.firstChild;
  document.addEventListener('keydown', e => { watch.pressed = e.timeStamp; },
                            {capture: true, once: true});
  const seen = new MutationObserver(() => {
    const img = holder.firstChild;
    if (img === null || img === prev) return;
    seen.disconnect();
    img.decode().catch(() => null).then(() => { watch.shown = performance.now(); });
  });
  seen.observe(holder, {childList: true});
}"""


def measure_chapter(page, lab: Lab, name: str, moves: int, pause: float) -> dict:
    # A workspace of its own per chapter, so that Lab does not reopen the previous one.
    page.goto(lab.url(f"workspaces/{name.split('.')[0]}/tree/{name}?reset"))
    t0 = time.perf_counter()
    run_all_cells(page)
    run_all = time.perf_counter() - t0
    panels = page.locator(".jp-OutputArea-output .rlw-live")
    result = {"run_all_s": run_all, "sliders": []}
    for i in range(panels.count()):
        panel = panels.nth(i)
        panel.scroll_into_view_if_needed()
        panel.locator(".rlw-picture img").wait_for(state="attached", timeout=60_000)
        handle = panel.locator("input.rlw-slider").first
        # Out towards the farther end (values never shown before), then back over the same
        # values (each shown once already, which the page keeps).
        now = int(handle.input_value())
        low, high = int(handle.get_attribute("min")), int(handle.get_attribute("max"))
        out, back = (
            ("ArrowRight", "ArrowLeft") if high - now >= now - low else ("ArrowLeft", "ArrowRight")
        )
        times: dict[str, list[float]] = {"new": [], "revisit": []}
        in_page: dict[str, list[float]] = {"new": [], "revisit": []}
        for kind, key in [("new", out)] * moves + [("revisit", back)] * moves:
            page.wait_for_timeout(1000 * pause)
            value = handle.input_value()
            handle.focus()
            page.evaluate(_STOPWATCH, panel.element_handle())
            t0 = time.perf_counter()
            page.keyboard.press(key)
            if handle.input_value() == value:
                continue  # at the end of its range: nothing to redraw
            page.wait_for_function("() => window.__rlwStopwatch.shown !== null", timeout=60_000)
            times[kind].append(time.perf_counter() - t0)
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
    parser.add_argument(
        "--pause",
        type=float,
        default=0.0,
        help="seconds between a picture shown and the next key press (default 0: at once)",
    )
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
    results = {}
    with Lab(work) as lab, sync_playwright() as pw:
        browser = chromium.launch(pw)
        context = browser.new_context(viewport={"width": 1400, "height": 1000})
        blocked = keep_on_localhost(context)
        for name in names:
            page = context.new_page()
            try:
                results[name] = measure_chapter(page, lab, name, args.moves, args.pause)
            except Exception as err:
                shot = work / f"{name}.png"
                page.screenshot(path=str(shot))
                results[name] = {
                    "error": f"{type(err).__name__}: {err}"[:300],
                    "screenshot": str(shot),
                }
            print(name, json.dumps(results[name]), flush=True)
            page.close()
            lab.shut_down_kernels()
        browser.close()
    results["blocked_requests"] = blocked
    print(json.dumps(results, indent=2))


if __name__ == "__main__":
    main()
