"""Shared fixtures: the repository root, tools that CI must have, and the built book."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import matplotlib
import pytest

matplotlib.use("Agg")

ROOT = Path(__file__).resolve().parents[1]
BIN = Path(sys.executable).parent
IN_CI = os.environ.get("CI", "").lower() == "true"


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


def book_env() -> dict[str, str]:
    """The book build's environment: static sliders, and the kernel's own inline matplotlib
    backend (an MPLBACKEND inherited from the tests would silently drop plt.show() figures)."""
    env = tool_env(RLCOURSE_STATIC_WIDGETS="1")
    env.pop("MPLBACKEND", None)
    return env


@pytest.fixture(scope="session")
def root() -> Path:
    return ROOT


@pytest.fixture(scope="session")
def built_book() -> Path:
    """Build the book as ``make book`` does (strict, executed, static sliders) and return the
    HTML folder. Execution is cached, so after ``make book`` this takes seconds."""
    vendor = ROOT / "book" / "_vendor"
    if not (vendor / "mathjax" / "tex-mml-chtml.js").is_file():
        subprocess.run([sys.executable, str(ROOT / "tools" / "vendor_assets.py")], check=True)
    proc = subprocess.run(
        [str(BIN / "jupyter-book"), "build", str(ROOT / "book"), "-W", "-n", "--keep-going"],
        env=book_env(),
        capture_output=True,
        text=True,
    )
    if proc.returncode != 0:
        tail = "\n".join((proc.stdout + proc.stderr).splitlines()[-60:])
        pytest.fail(f"the book build failed (exit {proc.returncode}):\n{tail}")
    return ROOT / "book" / "_build" / "html"
