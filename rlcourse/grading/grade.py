"""``rlcourse grade``: collect submissions, autograde them with nbgrader, write feedback and
a grades CSV.

Every file given gets a row. A broken file, a notebook of another assignment, a kernel that
dies or a notebook that loops for ever costs that student points, with the reason in the
summary and in their feedback; it never stops the run or touches another student's grade.
"""

from __future__ import annotations

import csv
import html
import logging
import shutil
import warnings
from dataclasses import dataclass, field
from datetime import UTC, datetime
from pathlib import Path

import nbformat
from nbconvert.preprocessors import ClearMetadataPreprocessor, CSSHTMLHeaderPreprocessor
from nbgrader.api import Gradebook, MissingEntry
from nbgrader.converters import Autograde, GenerateFeedback
from nbgrader.coursedir import CourseDirectory
from nbgrader.preprocessors import (
    AssignLatePenalties,
    CheckCellMetadata,
    GetGrades,
    IgnorePattern,
    LimitOutput,
    SaveAutoGrades,
)

from rlcourse.grading.check import CellResult, first_failure
from rlcourse.grading.course import ensure_tools_on_path, nbgrader_config, require_assignment
from rlcourse.grading.errors import UserError
from rlcourse.grading.notebooks import (
    METADATA_KEY,
    assignment_of,
    read_notebook,
    release_notebook,
    repair,
    test_cells,
)
from rlcourse.grading.preprocessors import (
    STDERR_LABEL,
    BoundedExecute,
    GradingNotes,
    HideHiddenTests,
    StderrNotCounted,
)
from rlcourse.grading.release import generate
from rlcourse.grading.submit import student_from_filename, valid_student_id


@dataclass
class StudentResult:
    """One student's grade, and why it is what it is."""

    student: str
    source: Path
    score: float = 0.0
    max_score: float = 0.0
    cells: list[CellResult] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)
    graded: bool = False
    feedback: Path | None = None


class _Capture(logging.Handler):
    """Keep the warnings and errors nbgrader logs, to explain a failed autograde."""

    def __init__(self) -> None:
        super().__init__(logging.WARNING)
        self.messages: list[str] = []

    def emit(self, record: logging.LogRecord) -> None:
        self.messages.append(record.getMessage())


def _failure_reason(messages: list[str]) -> str:
    joined = "\n".join(messages)
    if "DeadKernelError" in joined or "Kernel died" in joined or "kernel died" in joined:
        return "the notebook's kernel died while it ran (os._exit, a crash or out of memory?)"
    if "Timeout" in joined or "timed out" in joined:
        return "the notebook stopped answering and was stopped (an infinite loop?)"
    for message in messages:
        if message.strip() and "Removing failed" not in message:
            return "the notebook could not be autograded: " + message.strip().splitlines()[0]
    return "the notebook could not be autograded"


def _collect(
    files: list[Path], root: Path, assignment: str, submitted: Path
) -> tuple[list[StudentResult], list[str]]:
    """Copy each readable submission into nbgrader's submitted/ step (repaired)."""
    reference = release_notebook(root, assignment)
    results: dict[str, StudentResult] = {}
    problems: list[str] = []
    for path in files:
        student = None
        nb = None
        try:
            nb = read_notebook(path)
            student = nb.metadata.get(METADATA_KEY, {}).get("student")
        except UserError as err:
            reason = str(err)
        else:
            reason = ""
        student = student or student_from_filename(path, assignment)
        if not student or not valid_student_id(student):
            problems.append(
                f"{path}: no student id (in its metadata or a name like "
                f"{assignment}--ID.ipynb); hand in with `rlcourse submit --student ID`"
            )
            continue
        if student in results:
            problems.append(
                f"{path}: a second submission for {student!r}; graded the last one given"
            )
        result = StudentResult(student=student, source=path)
        results[student] = result
        if nb is None:
            result.notes.append(reason)
            continue
        found = assignment_of(nb, root)
        if found != assignment:
            what = f"assignment {found!r}" if found else "no exercise of this course"
            result.notes.append(f"{path.name} is {what}, not {assignment!r}")
            continue
        nb, repairs = repair(nb, reference)
        result.notes.extend(repairs)
        dest = submitted / student / assignment
        if dest.exists():
            shutil.rmtree(dest)
        dest.mkdir(parents=True)
        nbformat.write(nb, dest / f"{assignment}.ipynb")
        stamp = nb.metadata.get(METADATA_KEY, {}).get("submitted_at")
        stamp = stamp or datetime.fromtimestamp(path.stat().st_mtime, UTC).isoformat()
        (dest / "timestamp.txt").write_text(str(stamp))
        result.graded = True
    return list(results.values()), problems


def _autograde(coursedir_config, assignment: str, result: StudentResult, autograded: Path):
    coursedir = CourseDirectory(config=coursedir_config)
    coursedir.assignment_id = assignment
    coursedir.student_id = result.student
    app = Autograde(coursedir=coursedir, config=coursedir_config)
    app.force = True
    app.create_student = True
    capture = _Capture()
    app.log.addHandler(capture)
    app.log.propagate = False
    for handler in list(app.log.handlers):
        if handler is not capture:
            handler.setLevel(logging.CRITICAL)
    try:
        app.start()
    except Exception as err:  # nbgrader raises after logging; the log says why
        capture.messages.append(f"{type(err).__name__}: {err}")
    finally:
        app.log.removeHandler(capture)
    notebook = autograded / result.student / assignment / f"{assignment}.ipynb"
    if not notebook.is_file():
        result.graded = False
        result.notes.append(_failure_reason(capture.messages))
        return None
    return read_notebook(notebook)


def _scores(db_url: str, assignment: str, student: str) -> dict[str, tuple[float, float]]:
    with Gradebook(db_url) as gb:
        try:
            sub = gb.find_submission_notebook(assignment, assignment, student)
        except MissingEntry:
            return {}
        return {g.name: (float(g.score or 0.0), float(g.max_score)) for g in sub.grades}


def _failed_feedback(result: StudentResult, assignment: str, out: Path) -> Path:
    dest = out / "feedback" / result.student / assignment
    dest.mkdir(parents=True, exist_ok=True)
    path = dest / f"{assignment}.html"
    notes = "".join(f"<li>{html.escape(n)}</li>" for n in result.notes)
    path.write_text(
        f"<!DOCTYPE html><html><head><meta charset='utf-8'><title>{assignment}: "
        f"{html.escape(result.student)}</title></head><body><h1>{assignment}: feedback for "
        f"{html.escape(result.student)}</h1><p>Score: {result.score:g} / "
        f"{result.max_score:g}</p><p>Your submission could not be run, so every test scored "
        f"0:</p><ul>{notes}</ul></body></html>\n",
        encoding="utf-8",
    )
    return path


def grade(
    root: Path,
    assignment: str,
    files: list[Path],
    out: Path,
    *,
    cell_timeout: int = 30,
    notebook_timeout: int = 180,
) -> tuple[list[StudentResult], list[str]]:
    """Autograde ``files`` for ``assignment`` into ``out`` and write ``out/grades.csv``.

    Returns one result per student and the problems that kept a file from being attributed
    to any student at all (those files get no row, since there is nobody to give it to).
    """
    ensure_tools_on_path()
    # nbgrader's SQLAlchemy use warns about sessions after a failed notebook; the failure is
    # reported in the summary, and the warning would only alarm the instructor.
    warnings.filterwarnings("ignore", module="nbgrader")
    warnings.filterwarnings("ignore", module="sqlalchemy")
    warnings.filterwarnings("ignore", message=".*cell id.*")
    require_assignment(root, assignment)
    if not files:
        raise UserError("no submissions given")
    out = out.resolve()
    out.mkdir(parents=True, exist_ok=True)
    config = nbgrader_config(
        root,
        state=out,
        release=out / "release",
        cell_timeout=cell_timeout,
        notebook_timeout=notebook_timeout,
    )
    config.Autograde.autograde_preprocessors = [
        BoundedExecute,
        StderrNotCounted,
        IgnorePattern,
        ClearMetadataPreprocessor,
        LimitOutput,
        SaveAutoGrades,
        AssignLatePenalties,
        CheckCellMetadata,
    ]
    config.GenerateFeedback.preprocessors = [
        GetGrades,
        HideHiddenTests,
        GradingNotes,
        CSSHTMLHeaderPreprocessor,
    ]
    # Fill the gradebook with the assignment's cells and points, as nbgrader needs.
    generate(root, [assignment], release=out / "release", state=out)
    max_total = sum(
        float(c.metadata.nbgrader.get("points", 0))
        for c in test_cells(release_notebook(root, assignment))
    )

    results, problems = _collect(files, root, assignment, out / "submitted")
    db_url = config.CourseDirectory.db_url
    for result in results:
        result.max_score = max_total
        if not result.graded:
            continue
        nb = _autograde(config, assignment, result, out / "autograded")
        if nb is None:
            continue
        scores = _scores(db_url, assignment, result.student)
        for cell in test_cells(nb):
            gid = cell.metadata.nbgrader["grade_id"]
            score, max_score = scores.get(gid, (0.0, float(cell.metadata.nbgrader["points"])))
            result.cells.append(CellResult(gid, score, max_score, first_failure(cell)))
            if any(
                o.output_type == "stream" and o.text.startswith(STDERR_LABEL)
                for o in cell.get("outputs", [])
            ):
                result.notes.append(
                    f"test cell {gid!r} wrote to stderr (a warning); that is not counted "
                    "against you"
                )
            if first_failure(cell).startswith("timed out"):
                result.notes.append(
                    f"test cell {gid!r} timed out after at most {cell_timeout} s and scored 0"
                )
        result.score = sum(c.score for c in result.cells)

    for result in results:
        if result.graded:
            _feedback(config, assignment, result)
    for result in results:
        if result.graded:
            path = out / "feedback" / result.student / assignment / f"{assignment}.html"
            result.feedback = path if path.is_file() else None
        if result.feedback is None:
            result.feedback = _failed_feedback(result, assignment, out)
    _write_csv(out / "grades.csv", assignment, results)
    return results, problems


def _feedback(config, assignment: str, result: StudentResult) -> None:
    config.GradingNotes.notes = {result.student: result.notes}
    coursedir = CourseDirectory(config=config)
    coursedir.assignment_id = assignment
    coursedir.student_id = result.student
    app = GenerateFeedback(coursedir=coursedir, config=config)
    app.force = True
    app.log.setLevel(logging.CRITICAL)
    try:
        app.start()
    except Exception:  # a student without feedback gets the plain page instead
        pass


CSV_COLUMNS = ["student", "assignment", "score", "max_score"]


def _write_csv(path: Path, assignment: str, results: list[StudentResult]) -> None:
    """Write this run's rows into ``path``, keeping the rows of earlier runs for others."""
    rows: dict[tuple[str, str], list[str]] = {}
    if path.is_file():
        with path.open(newline="", encoding="utf-8") as handle:
            for row in csv.DictReader(handle):
                if set(CSV_COLUMNS) <= set(row):
                    rows[(row["assignment"], row["student"])] = [row[c] for c in CSV_COLUMNS]
    for r in results:
        rows[(assignment, r.student)] = [r.student, assignment, f"{r.score:g}", f"{r.max_score:g}"]
    tmp = path.with_suffix(".csv.tmp")
    with tmp.open("w", newline="", encoding="utf-8") as handle:
        writer = csv.writer(handle)
        writer.writerow(CSV_COLUMNS)
        for key in sorted(rows):
            writer.writerow(rows[key])
    tmp.replace(path)
