"""Shared fixtures: the repository root, tools that CI must have, and the built book."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import warnings
from collections.abc import Callable, Iterator
from pathlib import Path

import matplotlib
import pytest

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
BIN = Path(sys.executable).parent
IN_CI = os.environ.get("CI", "").lower() == "true"


#: Markers that follow from a fixture a test uses (the fixture is what makes it that kind of
#: test): building the book takes minutes without its execution cache.
FIXTURE_MARKERS: dict[str, tuple[str, ...]] = {
    "browser": ("browser",),
    "built_book": ("book", "slow"),
}


@pytest.hookimpl(tryfirst=True)  # before `-m` deselects by marker
def pytest_collection_modifyitems(items: list[pytest.Item]) -> None:
    for item in items:
        names = getattr(item, "fixturenames", ())
        marks = [m for f, ms in FIXTURE_MARKERS.items() if f in names for m in ms]
        for mark in dict.fromkeys(marks):
            item.add_marker(mark)


def require_tool(path_or_name: str) -> str:
    """Return the tool's path; without it, fail under CI=true and skip elsewhere."""
    found = shutil.which(path_or_name)
    if found is None:
        message = f"{path_or_name} is not installed (make test installs it)"
        if IN_CI:
            pytest.fail(message)
        pytest.skip(message)
    return found


def tool_env(**extra: str) -> dict[str, str]:
    """The environment for a subprocess: this venv's bin first on PATH."""
    env = dict(os.environ, **extra)
    env["PATH"] = f"{BIN}{os.pathsep}{env.get('PATH', '')}"
    return env


@pytest.fixture(scope="module")
def browser():
    """Headless Chromium (``tools/chromium.py``), one per test module."""
    from tools import chromium

    executable = require_tool(chromium.EXECUTABLE)
    from playwright.sync_api import sync_playwright

    with sync_playwright() as pw:
        b = chromium.launch(pw, executable)
        yield b
        b.close()


@pytest.fixture(autouse=True)
def close_own_figures() -> Iterator[None]:
    """Close the figures each test opened: an xdist worker runs many tests in one process,
    and a figure one test leaves open would otherwise count against the next."""
    before = set(plt.get_fignums())
    yield
    for num in set(plt.get_fignums()) - before:
        plt.close(num)


@pytest.fixture
def strict_figures() -> Iterator[None]:
    """Turn warnings into errors (nbgrader zeroes a test cell that writes to stderr, and a
    chapter's warnings show on the page) and close the figures a test left open."""
    before = set(plt.get_fignums())
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        yield
    for num in set(plt.get_fignums()) - before:
        plt.close(num)


@pytest.fixture(scope="session")
def root() -> Path:
    return ROOT


@pytest.fixture(scope="session")
def built_book() -> Path:
    """Build the book as ``make book`` does (tools/build_book.py: strict, executed, static
    sliders) and return the HTML folder. Execution is cached: after ``make book`` this takes
    seconds."""
    proc = subprocess.run(
        [sys.executable, str(ROOT / "tools" / "build_book.py")],
        env=tool_env(),
        capture_output=True,
        text=True,
    )
    if proc.returncode != 0:
        tail = "\n".join((proc.stdout + proc.stderr).splitlines()[-60:])
        pytest.fail(f"the book build failed (exit {proc.returncode}):\n{tail}")
    return ROOT / "book" / "_build" / "html"


@pytest.fixture
def blas_threads() -> Iterator[Callable[[], int]]:
    """Give numpy's OpenBLAS two threads for one test (as a plain JupyterLab kernel on a
    multi-core machine has: ``make test`` itself runs with one) and yield a function that
    reads the current count; the count is put back afterwards."""
    from rlcourse.fast_stepping import openblas

    lib = openblas()
    if lib is None:
        pytest.skip("numpy does not use the OpenBLAS of its wheels here")
    before = lib.scipy_openblas_get_num_threads64_()
    lib.scipy_openblas_set_num_threads64_(2)
    try:
        yield lib.scipy_openblas_get_num_threads64_
    finally:
        lib.scipy_openblas_set_num_threads64_(before)
