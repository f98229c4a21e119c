"""Helpers for the grading tests: fake students made from the solution and release."""

from __future__ import annotations

import copy
import re
from html.parser import HTMLParser
from pathlib import Path

import nbformat
from nbformat.notebooknode import NotebookNode

from tests.conftest import ROOT


def needs_bwrap() -> None:
    """Skip without a working bubblewrap, except under ``CI=true``, where that fails."""
    import os

    import pytest

    from rlcourse.grading.sandbox import choose_isolation

    try:
        choose_isolation("bwrap")
    except Exception as err:
        if os.environ.get("CI") == "true":
            raise
        pytest.skip(f"bubblewrap is not usable here: {err}")


def solution(assignment: str) -> NotebookNode:
    return nbformat.read(ROOT / "solutions" / assignment / f"{assignment}.ipynb", as_version=4)


def release(assignment: str) -> NotebookNode:
    return nbformat.read(ROOT / "exercises" / assignment / f"{assignment}.ipynb", as_version=4)


def cell(nb: NotebookNode, grade_id: str) -> NotebookNode:
    hits = [c for c in nb.cells if c.metadata.get("nbgrader", {}).get("grade_id") == grade_id]
    assert len(hits) == 1, f"expected one cell {grade_id!r}, found {len(hits)}"
    return hits[0]


def write_submission(
    folder: Path, assignment: str, student: str, nb: NotebookNode, *, claims: str | None = None
) -> Path:
    """Write ``nb`` as ``student``'s hand-in for ``assignment``; ``claims`` puts another
    assignment's name in its metadata (a notebook of the wrong exercise)."""
    nb = copy.deepcopy(nb)
    nb.metadata["rlcourse"] = {"assignment": claims or assignment, "student": student}
    path = folder / f"{assignment}--{student}.ipynb"
    nbformat.write(nb, path)
    return path


class _Text(HTMLParser):
    def __init__(self) -> None:
        super().__init__()
        self.parts: list[str] = []

    def handle_data(self, data: str) -> None:
        self.parts.append(data)


def html_text(path: Path) -> str:
    """The text of an HTML file with tags removed (code is split into spans by Pygments)."""
    parser = _Text()
    parser.feed(path.read_text(encoding="utf-8"))
    return "".join(parser.parts)


def hidden_lines(nb: NotebookNode) -> list[str]:
    """The distinctive lines of every hidden-test region of a source notebook."""
    lines = []
    for c in nb.cells:
        for block in re.findall(
            r"### BEGIN HIDDEN TESTS(.*?)### END HIDDEN TESTS", c.source, flags=re.S
        ):
            lines += [ln.strip() for ln in block.splitlines() if len(ln.strip()) > 12]
    return lines


def grade_id(c: NotebookNode) -> str | None:
    return c.metadata.get("nbgrader", {}).get("grade_id")


def only_up_to(nb: NotebookNode, reference: NotebookNode, targets: tuple[str, ...]) -> list[str]:
    """Put the release's stub back into every solution cell of ``nb`` that comes after the last
    of the test cells ``targets``; return the stubbed ids.

    A known-wrong case is about its targets: the test cells after them would only spend time
    (the integrative tasks train agents for seconds). With their functions stubbed
    (``raise NotImplementedError()``) they fail at once, while the targets, and every cell they
    build on, still run for real.
    """
    ids = [grade_id(c) for c in nb.cells]
    last = max(ids.index(t) for t in targets)
    stubbed = []
    for c in nb.cells[last + 1 :]:
        if c.metadata.get("nbgrader", {}).get("solution"):
            c.source = cell(reference, grade_id(c)).source
            stubbed.append(grade_id(c))
    return stubbed


def error_name(c: NotebookNode) -> str | None:
    """The exception name of an executed code cell's error output, if it has one."""
    for output in c.get("outputs", []):
        if output.output_type == "error":
            return output.ename
    return None
