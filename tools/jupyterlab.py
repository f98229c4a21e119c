"""A JupyterLab of its own on 127.0.0.1, for what must be seen in the real thing: the live
slider panels, measured by ``benchmarks/jupyterlab_slider.py`` and checked by
``tests/test_live_panel_lab.py``.

    with Lab(folder) as lab:
        page.goto(lab.url("tree/notebook.ipynb"))
        run_all_cells(page)

The server runs this venv's ``jupyter-lab`` without a browser, a token of its own, no news
feed and the application object exposed to the page (``window.jupyterapp``), so that cells
are run through Lab's commands rather than through menus that render late on a loaded
machine. The static-slider switch of the book build is removed from its environment.
"""

from __future__ import annotations

import json
import os
import socket
import subprocess
import sys
import time
import urllib.request
from pathlib import Path
from types import TracebackType

BIN = Path(sys.executable).parent


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


class Lab:
    """A running ``jupyter-lab`` serving ``root`` (stopped on leaving the ``with`` block)."""

    def __init__(self, root: Path, token: str = "rlcourse-lab", timeout: float = 300) -> None:
        self.root, self.token, self.timeout = root, token, timeout
        self.port = _free_port()
        self.process: subprocess.Popen | None = None

    def __enter__(self) -> Lab:
        env = dict(os.environ, PATH=f"{BIN}{os.pathsep}{os.environ.get('PATH', '')}")
        env.pop("MPLBACKEND", None)
        env.pop("RLCOURSE_STATIC_WIDGETS", None)
        self.process = subprocess.Popen(
            [
                str(BIN / "jupyter-lab"),
                "--no-browser",
                "--allow-root",
                f"--port={self.port}",
                "--ip=127.0.0.1",
                f"--IdentityProvider.token={self.token}",
                f"--ServerApp.root_dir={self.root}",
                "--LabApp.news_url=",
                "--LabApp.expose_app_in_browser=True",
            ],
            env=env,
            stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
        )
        try:
            self._wait_for_server()
        except BaseException:
            self.__exit__(None, None, None)
            raise
        return self

    def __exit__(
        self,
        kind: type[BaseException] | None,
        error: BaseException | None,
        trace: TracebackType | None,
    ) -> None:
        if self.process is not None:
            self.process.terminate()
            try:
                self.process.wait(timeout=30)
            except subprocess.TimeoutExpired:
                self.process.kill()
                self.process.wait()

    def url(self, path: str) -> str:
        """The address of ``path`` under ``/lab/`` (e.g. ``tree/x.ipynb``), token included."""
        sep = "&" if "?" in path else "?"
        return f"http://127.0.0.1:{self.port}/lab/{path}{sep}token={self.token}"

    def _api(self, path: str, method: str = "GET") -> bytes:
        url = f"http://127.0.0.1:{self.port}/api/{path}?token={self.token}"
        request = urllib.request.Request(url, method=method)
        with urllib.request.urlopen(request, timeout=60) as response:
            return response.read()

    def _wait_for_server(self) -> None:
        """Wait until Lab answers its REST API (a loaded machine can take a minute)."""
        deadline = time.monotonic() + self.timeout
        while time.monotonic() < deadline:
            if self.process.poll() is not None:
                raise RuntimeError(
                    f"jupyter-lab exited with code {self.process.returncode} before serving"
                )
            try:
                self._api("status")
                return
            except OSError:
                time.sleep(0.5)
        raise TimeoutError(f"jupyter-lab did not answer within {self.timeout:.0f} s")

    def shut_down_kernels(self) -> None:
        """Stop every kernel, so that one whose panels may still be drawing pictures ahead
        does not share the machine with the next notebook."""
        for kernel in json.loads(self._api("kernels")):
            self._api(f"kernels/{kernel['id']}", method="DELETE")


def run_all_cells(page, timeout_ms: int = 180_000) -> None:
    """Wait for the notebook open in ``page`` to have an idle kernel, run all its cells, and
    wait until every code cell shows an execution count."""
    page.wait_for_selector(".jp-Notebook .jp-Cell", timeout=60_000)
    # The kernel must be connected (and done) before cells run.
    page.wait_for_function(
        "() => /ipykernel\\) \\| Idle/.test(document.body.innerText)", timeout=300_000
    )
    page.wait_for_function(
        "() => window.jupyterapp"
        " && window.jupyterapp.commands.isEnabled('notebook:run-all-cells')",
        timeout=120_000,
    )
    page.evaluate("() => window.jupyterapp.commands.execute('notebook:run-all-cells')")
    # Done when every code cell shows an execution count ("[12]:", not "[ ]:" or "[*]:").
    page.wait_for_function(
        "() => { const p = [...document.querySelectorAll('.jp-CodeCell .jp-InputPrompt')];"
        " return p.length > 0 && p.every(e => /\\[\\d+\\]/.test(e.textContent)); }",
        timeout=timeout_ms,
    )
