"""A live slider panel in a real JupyterLab (headless Chromium, nothing off localhost): it
draws, a key moves it, a picture the page holds shows without the kernel, and a reloaded page
gets its pictures back from the kernel."""

from __future__ import annotations

from pathlib import Path

import nbformat
import pytest

from tools.chromium import keep_on_localhost
from tools.jupyterlab import Lab, run_all_cells

# JupyterLab starts and runs a notebook: 20-55 s (its `browser` marker comes with the fixture).
pytestmark = pytest.mark.slow

_CELLS = [
    "import matplotlib.pyplot as plt\n"
    "import numpy as np\n"
    "from rlcourse.widgets import interactive_figure",
    "def decay(gamma):\n"
    "    fig, ax = plt.subplots(figsize=(3, 2))\n"
    "    ax.plot(gamma ** np.arange(20))\n"
    "    ax.set_title(f'gamma = {gamma}')\n"
    "    return fig\n"
    "interactive_figure(decay, gamma=[0.0, 0.5, 0.9])",
]
_SHOWN = (
    "() => { const i = document.querySelector('.rlw-live .rlw-picture img');"
    " return i ? i.dataset.key : null; }"
)


def test_a_live_panel_moves_in_jupyterlab(browser, tmp_path: Path) -> None:
    nb = nbformat.v4.new_notebook(cells=[nbformat.v4.new_code_cell(c) for c in _CELLS])
    nb.metadata["kernelspec"] = {
        "name": "python3",
        "display_name": "Python 3 (ipykernel)",
        "language": "python",
    }
    nbformat.write(nb, tmp_path / "panel.ipynb")
    with Lab(tmp_path) as lab:
        context = browser.new_context(viewport={"width": 1200, "height": 900})
        off_site = keep_on_localhost(context)
        page = context.new_page()
        page.goto(lab.url("workspaces/live/tree/panel.ipynb?reset"))
        run_all_cells(page)
        page.wait_for_function(f"() => ({_SHOWN})() === '0'", timeout=60_000)
        slider = page.locator(".rlw-live input.rlw-slider")
        assert page.locator(".rlw-live .rlw-name").text_content() == "γ"

        # A key moves the slider (not the notebook's cell selection); the kernel hears of it
        # and its picture comes (drawn ahead, or drawn now).
        slider.focus()
        page.keyboard.press("ArrowRight")
        assert slider.input_value() == "1"
        assert page.locator(".rlw-live output.rlw-value").text_content() == "0.5"
        page.wait_for_function(f"() => ({_SHOWN})() === '1'", timeout=60_000)
        page.wait_for_function(
            "() => /shown again|redrawn/.test("
            "document.querySelector('.rlw-live .rlw-status').textContent)"
        )
        # Back to a picture the page holds: shown in the key's own event.
        page.keyboard.press("ArrowLeft")
        assert page.evaluate(_SHOWN) == "0"

        # A page opened again (the notebook saved with its output) asks the kernel for the
        # pictures it keeps.
        page.evaluate("() => window.jupyterapp.commands.execute('docmanager:save')")
        page.wait_for_function(
            "() => !document.querySelector('.jp-mod-current.jp-mod-dirty')", timeout=60_000
        )
        saved = nbformat.read(tmp_path / "panel.ipynb", as_version=4)
        assert "application/vnd.jupyter.widget-view+json" in saved.cells[1].outputs[0]["data"]
        page.reload()
        page.wait_for_function(f"() => ({_SHOWN})() === '0'", timeout=120_000)
        context.close()
    assert off_site == []
