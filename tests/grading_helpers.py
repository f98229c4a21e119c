"""Helpers for the grading tests: fake students made from the solution and release."""

from __future__ import annotations

import copy
import re
from html.parser import HTMLParser
from pathlib import Path

import nbformat
from nbformat.notebooknode import NotebookNode

from tests.conftest import ROOT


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
