"""``rlcourse check``: a student's local run of the visible tests, with a points table.

What a student sees must match what grading will do, so the check runs the *release's* test
cells, not the student's copies of them: a test cell the student edited is put back (and the
notes say so), exactly as at grading. An answer cell that raised (a typo, an import of a
package that is not installed) is reported first, since every later failure follows from it.

It also runs as grading does: a fresh kernel with one BLAS thread (as in the grader's sandbox),
every saved output and prompt number cleared first, and a test cell that never ran scored 0.
Each test cell's result is passed on as soon as the cell has run (a trainer can take seconds);
an error raised inside the student's own code comes with the lines of their cells it went
through (:func:`short_traceback`).
"""

from __future__ import annotations

import copy
import logging
import os
import re
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from jupyter_core.utils import run_sync
from nbformat.notebooknode import NotebookNode
from nbgrader.utils import determine_grade
from traitlets.config import Config

from rlcourse.grading.course import (
    CELL_TIMEOUT,
    NOTEBOOK_TIMEOUT,
    ONE_THREAD_ENV,
    ensure_tools_on_path,
    find_root,
    release_problem,
)
from rlcourse.grading.notebooks import (
    grade_id,
    is_test_cell,
    read_notebook,
    release_notebook,
    repair,
    require_assignment_notebook,
    test_cells,
)
from rlcourse.grading.preprocessors import BoundedExecute, StderrNotCounted
from rlcourse.grading.results import CellResult

ANSI_RE = re.compile(r"\x1b\[[0-9;]*m")
#: Error names of a cell stopped for taking too long (the notebook's or the cell's limit).
TIMEOUT_NAMES = ("CellTimeoutError", "KeyboardInterrupt", "TimeoutError")
#: The message of a test whose answer still raises the release's ``NotImplementedError()``.
NOT_ANSWERED = "NotImplementedError (not answered yet)"
#: IPython's name for a frame in a notebook cell: ``Cell In[5], line 3, in f(x)``.
_CELL_FRAME_RE = re.compile(
    r"^Cell In\[(?P<count>\d+)\], line (?P<line>\d+)(?:, in (?P<func>[^\s(]+))?"
)
#: Any other frame: ``File /path/to/module.py:12, in f(x)``.
_FILE_FRAME_RE = re.compile(r"^File \S+?(?::(?P<line>\d+))?(?:, in (?P<func>[^\s(]+))?")
#: The line a frame stopped at, which IPython marks with an arrow: ``----> 3 x = f(y)``.
_ARROW_RE = re.compile(r"^-*> *\d+ ?(?P<code>.*)$")


def cell_error(cell) -> str:  # noqa: ANN001 -- a notebook cell
    """The first error of an executed code cell as ``Name: whole message``, else ''."""
    for output in cell.get("outputs", []):
        if output.output_type == "error":
            value = ANSI_RE.sub("", output.get("evalue", "")).strip()
            return f"{output.ename}: {value}" if value else output.ename
    return ""


def error_message(cell) -> str:  # noqa: ANN001 -- a notebook cell
    """What a failed test cell says to the student: its whole error message."""
    for output in cell.get("outputs", []):
        if output.output_type == "error":
            if output.ename in TIMEOUT_NAMES:
                return "timed out (an infinite loop, or far too slow?)"
            if output.ename == "NotImplementedError" and not output.get("evalue", "").strip():
                return NOT_ANSWERED
            return cell_error(cell)
    return ""


#: One name for the message of a cell, kept for older callers.
first_failure = error_message


@dataclass(frozen=True)
class Frame:
    """One frame of an IPython traceback: in a notebook cell (``count``, its ``In[...]``
    number) or in a file (``count`` None), with the line it stopped at."""

    count: int | None
    line: str
    func: str | None
    code: str


def error_frames(cell: NotebookNode) -> list[Frame]:
    """The frames of the first error of an executed code cell, outermost first (ANSI colours
    removed); [] when it has no error or its traceback names no frame."""
    error = next((o for o in cell.get("outputs", []) if o.output_type == "error"), None)
    if error is None:
        return []
    found: list[Frame] = []
    current: dict[str, Any] | None = None
    # One traceback entry is usually one frame, but only the text is IPython's contract.
    for line in ANSI_RE.sub("", "\n".join(error.get("traceback", []))).splitlines():
        in_cell, in_file = _CELL_FRAME_RE.match(line), _FILE_FRAME_RE.match(line)
        if in_cell or in_file:
            if current is not None:
                found.append(Frame(**current))
            m = in_cell or in_file
            count = int(in_cell["count"]) if in_cell else None
            current = dict(count=count, line=m["line"] or "", func=m["func"], code="")
        elif current is not None and not current["code"] and (arrow := _ARROW_RE.match(line)):
            current["code"] = arrow["code"].strip()
    if current is not None:
        found.append(Frame(**current))
    return found


def short_traceback(
    cell: NotebookNode,
    names: Mapping[int, str] | None = None,
    *,
    limit: int = 3,
    width: int = 160,
) -> str:
    """The last ``limit`` frames of a cell's error that are in the notebook's own cells.

    Each frame is two lines: where (``names`` maps a cell's ``In[...]`` number to what to call
    it, e.g. ``answer cell 'discounted_return'``; else IPython's ``Cell In[5]``), the line and
    function, then the source line it stopped at. Frames in library files are left out: they
    are not the student's, and the error message already says what the library objected to.
    Lines are cut at ``width`` characters; '' when no frame is in a cell.

    The source lines come from whatever cells the error passed through, so call this only
    on a cell whose traceback a student may see: with hidden tests stripped
    (:class:`~rlcourse.grading.preprocessors.HideHiddenTests`) when it comes from grading.
    """
    names = names or {}
    lines = []
    for frame in [f for f in error_frames(cell) if f.count is not None][-limit:]:
        where = f"{names.get(frame.count, f'Cell In[{frame.count}]')}, line {frame.line}"
        if frame.func and frame.func != "<module>":
            where += f", in {frame.func}"
        lines.append(_clip(where, width))
        if frame.code:
            lines.append(_clip(f"    {frame.code}", width))
    return "\n".join(lines)


def _clip(text: str, width: int) -> str:
    return text if len(text) <= width else text[: width - 3] + "..."


def raised_in_student_code(cell: NotebookNode) -> bool:
    """True when the cell's error went through code of another notebook cell (the student's
    function, say) rather than being the test's verdict: an ``AssertionError`` counts only
    when a notebook cell other than this one raised it (a check helper's, raised in its own
    file or in the test cell, is the verdict, and its message says all)."""
    own = cell.get("execution_count")
    stack = error_frames(cell)
    elsewhere = [f for f in stack if f.count is not None and f.count != own]
    if not elsewhere:
        return False
    if _error_name(cell) == "AssertionError":
        return stack[-1].count is not None and stack[-1].count != own
    return True


def _error_name(cell: NotebookNode) -> str:
    return next((o.ename for o in cell.get("outputs", []) if o.output_type == "error"), "")


def cell_labels(nb: NotebookNode) -> dict[int, str]:
    """What to call each cell that ran, by its ``In[...]`` number: the names a student knows
    (the check's own kernel numbers cells differently from their JupyterLab session)."""
    labels = {}
    for position, cell in enumerate(nb.cells, start=1):
        count = cell.get("execution_count")
        if cell.cell_type != "code" or count is None:
            continue
        meta = cell.get("metadata", {}).get("nbgrader", {})
        gid = grade_id(cell)
        if is_test_cell(cell):
            labels[count] = f"test cell {gid!r}"
        elif meta.get("solution"):
            labels[count] = f"answer cell {gid!r}"
        elif gid:
            labels[count] = f"cell {gid!r}"
        else:
            labels[count] = f"cell {position} of the notebook"
    return labels


def check_message(cell: NotebookNode, names: Mapping[int, str] | None = None) -> str:
    """What ``rlcourse check`` says about a failed test cell: its whole error message and,
    when the error was raised inside the student's code, where (:func:`short_traceback`)."""
    message = error_message(cell)
    if message in ("", NOT_ANSWERED) or _error_name(cell) in TIMEOUT_NAMES:
        return message
    where = short_traceback(cell, names) if raised_in_student_code(cell) else ""
    if not where:
        return message
    indented = "\n".join(f"  {line}" for line in where.splitlines())
    return f"{message}\nwhere it was raised (the last call last):\n{indented}"


def score_cell(
    cell: NotebookNode, names: Mapping[int, str] | None = None, *, finished: bool = True
) -> CellResult:
    """Score one executed test cell as nbgrader does (any error: 0, else full points).

    ``finished`` False (no reply came: the kernel died or stopped answering before the cell
    ended) scores 0, as at grading: an empty output would otherwise read as a pass.
    """
    gid = cell.metadata.nbgrader["grade_id"]
    points, max_points = determine_grade(cell)
    if not finished:
        return CellResult(gid, 0.0, float(max_points), "did not run to the end (see the notes)")
    return CellResult(gid, float(points or 0.0), float(max_points), check_message(cell, names))


def score_cells(nb: NotebookNode, finished: set[int] | None = None) -> list[CellResult]:
    """Score each test cell of ``nb`` (:func:`score_cell`); ``finished``, when given, holds
    the positions of the cells that ran to the end, and any other test cell scores 0."""
    names = cell_labels(nb)
    return [
        score_cell(cell, names, finished=finished is None or index in finished)
        for index, cell in enumerate(nb.cells)
        if is_test_cell(cell)
    ]


def restore_tests(nb, release) -> list[str]:  # noqa: ANN001 -- notebooks
    """Put the release's source back into every test cell of ``nb``; say which were edited."""
    shown = {grade_id(c): c.source for c in release.cells if is_test_cell(c)}
    notes = []
    for cell in test_cells(nb):
        gid = cell.metadata.nbgrader["grade_id"]
        if gid in shown and cell.source.strip() != shown[gid].strip():
            notes.append(
                f"test cell {gid!r} was edited; the exercise's version was run (as at grading)"
            )
            cell.source = shown[gid]
    return notes


def answer_errors(nb) -> list[str]:  # noqa: ANN001 -- a notebook
    """One note per answer cell whose own code raised, in notebook order."""
    notes = []
    for cell in nb.cells:
        meta = cell.get("metadata", {}).get("nbgrader", {})
        if cell.cell_type == "code" and meta.get("solution") and not meta.get("grade"):
            err = cell_error(cell)
            if err and not err.startswith("NotImplementedError"):
                notes.append(f"answer cell {meta.get('grade_id')!r} raised {err}")
    return notes


class CheckExecute(BoundedExecute):
    """:class:`BoundedExecute` as ``rlcourse check`` runs a notebook.

    Its kernel gets one BLAS thread (:data:`~rlcourse.grading.course.ONE_THREAD_ENV`) in its
    own environment, as each kernel of the grader's sandbox does, so a notebook's speed and
    its time limits are those of grading. ``on_test`` is given each test cell's result as
    soon as the cell has run, scored as the final table scores it; ``finished`` holds the
    positions of the cells that ran to the end.
    """

    def __init__(self, *, on_test: Callable[[CellResult], None] | None = None, **kwargs: Any):
        super().__init__(**kwargs)
        self.on_test = on_test
        self.finished: set[int] = set()
        self._stderr = StderrNotCounted()

    async def async_start_new_kernel(self, **kwargs: Any) -> None:
        """nbclient's start of the kernel, with one BLAS thread in the kernel's environment
        (this process's own environment stays as it is)."""
        kwargs["env"] = {**kwargs.get("env", os.environ), **ONE_THREAD_ENV}
        await super().async_start_new_kernel(**kwargs)

    # nbclient's blocking form is bound to its own coroutine, not to an override: nbconvert's
    # preprocess starts the kernel through it, so it is bound again here, as nbclient does.
    start_new_kernel = run_sync(async_start_new_kernel)

    def on_cell_executed(self, **kwargs: Any) -> None:
        """nbclient's hook after each cell; nbgrader's own first (it records a timeout's
        error as an output), then the cell's result to ``on_test``."""
        super().on_cell_executed(**kwargs)
        cell = kwargs["cell"]
        self.finished.add(kwargs["cell_index"])
        if self.on_test is None or not is_test_cell(cell):
            return
        # Scored on a copy with stderr relabelled, as after the run: the notebook itself is
        # relabelled once, at the end, where the stderr notes are collected.
        scored, _ = self._stderr.preprocess_cell(
            copy.deepcopy(cell), {"rlcourse_stderr": {}}, kwargs["cell_index"]
        )
        self.on_test(score_cell(scored, cell_labels(self.nb)))


def clear_outputs(nb: NotebookNode) -> None:
    """Remove the outputs and prompt numbers a notebook was saved with: only this run's count
    (a saved error, or a saved pass of a cell that does not run now, must not)."""
    for cell in nb.cells:
        if cell.cell_type == "code":
            cell.outputs = []
            cell.execution_count = None


def run_check(
    path: Path,
    *,
    cell_timeout: int = CELL_TIMEOUT,
    notebook_timeout: int = NOTEBOOK_TIMEOUT,
    on_test: Callable[[CellResult], None] | None = None,
    course: Path | None = None,
) -> tuple[str, list[CellResult], list[str]]:
    """Execute the notebook at ``path`` (a copy: the file is not changed) and score its tests.

    Parameters
    ----------
    path : Path
        The student's notebook.
    cell_timeout, notebook_timeout : int
        Seconds per cell and for the whole notebook, as at grading.
    on_test : callable, optional
        Called with each test cell's :class:`CellResult` as soon as that cell has run.
    course : Path, optional
        The course folder (default: the one the notebook is in, see ``find_root``).

    Returns
    -------
    assignment : str
    results : list of CellResult
        One per test cell, in notebook order.
    notes : list of str
        Answer cells that raised first, then repaired or restored cells, then warnings
        written by test cells.
    """
    ensure_tools_on_path()
    root = find_root(path.parent, given=course)
    nb = read_notebook(path)
    assignment = require_assignment_notebook(nb, root, path, None)
    reference = release_notebook(root, assignment)
    nb, notes = repair(nb, reference)
    notes += restore_tests(nb, reference)
    stale = release_problem(root, assignment)
    if stale:  # the visible tests checked here may not be the ones graded
        notes.append(stale)
    clear_outputs(nb)
    config = Config()
    config.BoundedExecute.timeout = cell_timeout
    config.BoundedExecute.notebook_timeout = notebook_timeout
    executor = CheckExecute(config=config, on_test=on_test)
    executor.log.setLevel(logging.CRITICAL)
    resources = {"metadata": {"path": str(path.parent.resolve())}, "nbgrader": {}}
    try:
        nb, resources = executor.preprocess(nb, resources)
    except Exception as err:  # a kernel that died or stopped answering
        notes.append(f"the notebook stopped running: {type(err).__name__}: {err}".strip())
    nb, resources = StderrNotCounted().preprocess(nb, resources)
    for gid, line in resources.get("rlcourse_stderr", {}).items():
        notes.append(f"test cell {gid!r} wrote to stderr (not counted against you): {line}")
    return assignment, score_cells(nb, executor.finished), answer_errors(nb) + notes
