"""``rlcourse check``: a student's local run of the visible tests, with a points table."""

from __future__ import annotations

import logging
from dataclasses import dataclass
from pathlib import Path

from nbgrader.utils import determine_grade
from traitlets.config import Config

from rlcourse.grading.course import ensure_tools_on_path, find_root
from rlcourse.grading.notebooks import (
    read_notebook,
    release_notebook,
    repair,
    require_assignment_notebook,
    test_cells,
)
from rlcourse.grading.preprocessors import BoundedExecute, StderrNotCounted


@dataclass
class CellResult:
    """One test cell's outcome (``rlcourse check`` and ``rlcourse grade`` alike)."""

    grade_id: str
    score: float
    max_score: float
    message: str = ""


def first_failure(cell) -> str:
    """The first error of a code cell as one line: ``Name: message`` (first line)."""
    for output in cell.get("outputs", []):
        if output.output_type == "error":
            value = output.evalue.strip().splitlines()
            if output.ename in ("CellTimeoutError", "KeyboardInterrupt"):
                return "timed out (an infinite loop, or far too slow?)"
            if output.ename == "NotImplementedError" and not value:
                return "NotImplementedError (not answered yet)"
            return f"{output.ename}: {value[0]}" if value else output.ename
    return ""


def score_cells(nb) -> list[CellResult]:
    """Score each executed test cell as nbgrader does (any error: 0, else full points)."""
    results = []
    for cell in test_cells(nb):
        points, max_points = determine_grade(cell)
        results.append(
            CellResult(
                cell.metadata.nbgrader["grade_id"],
                float(points or 0.0),
                float(max_points),
                first_failure(cell),
            )
        )
    return results


def run_check(
    path: Path, *, cell_timeout: int = 30, notebook_timeout: int = 180
) -> tuple[str, list[CellResult], list[str]]:
    """Execute the notebook at ``path`` (a copy: the file is not changed) and score its tests.

    Returns the assignment name, one result per test cell, and notes (repaired cells,
    warnings written by test cells).
    """
    ensure_tools_on_path()
    root = find_root(path.parent)
    nb = read_notebook(path)
    assignment = require_assignment_notebook(nb, root, path, None)
    nb, notes = repair(nb, release_notebook(root, assignment))
    config = Config()
    config.BoundedExecute.timeout = cell_timeout
    config.BoundedExecute.notebook_timeout = notebook_timeout
    executor = BoundedExecute(config=config)
    executor.log.setLevel(logging.CRITICAL)
    resources = {"metadata": {"path": str(path.parent.resolve())}, "nbgrader": {}}
    try:
        nb, resources = executor.preprocess(nb, resources)
    except Exception as err:  # a kernel that died or stopped answering
        notes.append(f"the notebook stopped running: {type(err).__name__}: {err}".strip())
    nb, resources = StderrNotCounted().preprocess(nb, resources)
    for gid, line in resources.get("rlcourse_stderr", {}).items():
        notes.append(f"test cell {gid!r} wrote to stderr (not counted against you): {line}")
    return assignment, score_cells(nb), notes
