"""``rlcourse grade``: grade a batch of submissions in parallel, isolated kernels; write the
gradebook, feedback, ``grades.csv`` and the instructor's reports.

A run has three steps:

1. **Attribute** (serial, fast): each file gets its student from how it was collected
   (:mod:`rlcourse.grading.collect`), is copied to ``submitted/``, and is checked to be a
   notebook of this assignment. A file that is neither costs its student 0 with the reason.
2. **Grade** (parallel, ``jobs`` workers): :func:`rlcourse.grading.autograde.run_job` runs each
   notebook in its own sandboxed kernel and writes ``results/<assignment>/<student>.json``
   atomically. A result whose inputs are unchanged (same file, same exercise, same grader
   and limits) is not redone, so a run killed at any moment and started again finishes the
   rest and gives the same grades.
3. **Record** (while step 2 runs): each result goes into nbgrader's gradebook as it
   arrives (the gradebook is made while the first kernels run), and ``grades.csv`` is
   then written from the gradebook (atomically), so the two never disagree. Only the
   students graded in this run change; other rows stay. A run that graded nothing new, and
   finds the outputs as the last run left them (``results/<assignment>/.recorded``), skips
   this step: it then costs a second, not the ten of importing and opening the gradebook.

One bad submission never stops the run or touches another student's grade.
"""

from __future__ import annotations

import csv
import io
import json
import multiprocessing
import multiprocessing.util
import os
import shutil
import sys
import tempfile
import time
import warnings
from collections.abc import Callable, Iterable, Iterator
from concurrent.futures import ProcessPoolExecutor, as_completed
from contextlib import contextmanager
from datetime import datetime
from pathlib import Path
from typing import TYPE_CHECKING

from rlcourse.grading.collect import Submission, choose, parse_utc
from rlcourse.grading.course import (
    CELL_TIMEOUT,
    NOTEBOOK_TIMEOUT,
    ensure_tools_on_path,
    release_notebook_path,
    require_assignment,
    source_notebook_path,
)
from rlcourse.grading.errors import UserError
from rlcourse.grading.notebooks import read_notebook, test_cells
from rlcourse.grading.results import (
    GRADER_VERSION,
    StudentResult,
    digest,
    load_result,
    result_path,
    snapshot_path,
    write_atomic,
)
from rlcourse.grading.sandbox import Isolation, acquire_uid, choose_isolation

if TYPE_CHECKING:
    from nbgrader.api import Gradebook

    from rlcourse.grading.autograde import Job

# nbgrader, nbconvert and SQLAlchemy (seconds of imports) are imported in the functions that
# grade or record, so that a re-run with nothing new to do costs about a second.

Progress = Callable[[str], None]
CSV_COLUMNS = ["student", "assignment", "score", "max_score"]


def default_jobs() -> int:
    """All the cores this process may use."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # not Linux
        return max(1, os.cpu_count() or 1)


def _quiet():  # noqa: ANN202 -- a context manager
    """Silence nbgrader's and SQLAlchemy's session warnings here only: the filters are put
    back on leaving, so ``grade()`` never changes the process's warning filters."""
    ctx = warnings.catch_warnings()
    ctx.__enter__()
    warnings.filterwarnings("ignore", module="nbgrader")
    warnings.filterwarnings("ignore", module="sqlalchemy")
    warnings.filterwarnings("ignore", message=".*cell id.*")
    return ctx


def _ensure_gradebook(root: Path, assignment: str, out: Path) -> str:
    """The gradebook URL, with ``assignment`` in it; a new gradebook appears whole or not
    at all."""
    from nbgrader.api import Gradebook, MissingEntry

    from rlcourse.grading.release import generate

    db = out / "gradebook.db"
    url = f"sqlite:///{db}"
    if db.is_file():
        with Gradebook(url) as gb:
            try:
                gb.find_assignment(assignment)
                return url
            except MissingEntry:
                pass
        generate(root, [assignment], release=out / "release", state=out)
        return url
    tmp = Path(tempfile.mkdtemp(prefix=".gradebook-", dir=out))
    try:
        generate(root, [assignment], release=out / "release", state=tmp)
        (tmp / "gradebook.db").replace(db)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    return url


def _snapshot(root: Path, assignment: str, out: Path) -> None:
    """Copy the exercise's source and release notebooks for this run (see snapshot_path).

    The release is the committed ``exercises/`` copy; while ``rlcourse release`` is
    rewriting it, the copy nbgrader generated into ``out/release`` for the gradebook is used
    (made again if need be): both come from the same source.
    """
    ours = out / "release" / assignment / f"{assignment}.ipynb"
    for kind, path in (
        ("source", source_notebook_path(root, assignment)),
        ("release", release_notebook_path(root, assignment)),
    ):
        if kind == "release" and not path.is_file():
            if not ours.is_file():
                from rlcourse.grading.release import generate

                with tempfile.TemporaryDirectory(prefix=".release-", dir=out) as tmp:
                    generate(root, [assignment], release=out / "release", state=Path(tmp))
            path = ours
        if not path.is_file():
            raise UserError(f"{path} is missing; run `rlcourse release` first")
        dest = snapshot_path(out, assignment, kind)
        dest.parent.mkdir(parents=True, exist_ok=True)
        tmp = dest.with_name(f".{dest.name}.tmp")
        shutil.copyfile(path, tmp)
        tmp.replace(dest)


_UID: int | None = None


def _retire_trusted() -> None:
    """Shut down this process's trusted kernel, if it started one
    (:class:`rlcourse.grading.autograde.TrustedPool`)."""
    autograde = sys.modules.get("rlcourse.grading.autograde")
    if autograde is not None:
        autograde.POOL.retire()


def _init_worker() -> None:
    global _UID
    _UID = acquire_uid(fresh=True)
    # The worker's trusted kernel ends with the worker (multiprocessing runs this at exit).
    multiprocessing.util.Finalize(None, _retire_trusted, exitpriority=10)
    try:  # a worker ends with the grader, even when the grader is killed with -9
        import ctypes
        import signal

        ctypes.CDLL("libc.so.6", use_errno=True).prctl(1, signal.SIGKILL)
    except OSError:
        pass


def _work(job: Job) -> StudentResult:
    from rlcourse.grading.autograde import run_job

    return run_job(job, _UID)


def _safe_run(job: Job, uid: int | None, max_total: float) -> StudentResult:
    from rlcourse.grading.autograde import failed_result, run_job

    try:
        return run_job(job, uid)
    except Exception as err:  # a grader failure on one file costs only that file
        why = f"grading this file failed: {type(err).__name__}: {err}"
        return failed_result(job, why, max_total)


def _prepare_jobs(
    subs: list[Submission],
    root: Path,
    assignment: str,
    out: Path,
    *,
    max_total: float,
    settings: tuple[int, int, Isolation],
    force: bool,
    progress: Progress,
) -> tuple[dict[str, StudentResult], list[Job]]:
    cell_timeout, notebook_timeout, isolation = settings
    inputs = [
        GRADER_VERSION,
        snapshot_path(out, assignment, "source").read_bytes(),
        snapshot_path(out, assignment, "release").read_bytes(),
        str(cell_timeout),
        str(notebook_timeout),
        isolation.mode,
    ]
    done: dict[str, StudentResult] = {}
    jobs: list[Job] = []
    for sub in subs:
        raw = sub.path.read_bytes()
        key = digest(*inputs, raw, sub.submitted_at, "\n".join(sub.notes))
        prior = load_result(result_path(out, assignment, sub.student))
        if prior is not None and prior.digest == key and not force:
            done[sub.student] = prior
            progress(f"{sub.student}: already graded ({prior.score:g}/{prior.max_score:g})")
            continue
        from rlcourse.grading.autograde import Job, failed_result
        from rlcourse.grading.notebooks import assignment_of

        dest = out / "submitted" / sub.student / assignment / f"{assignment}.ipynb"
        dest.parent.mkdir(parents=True, exist_ok=True)
        tmp = dest.with_name(f".{dest.name}.tmp")
        tmp.write_bytes(raw)
        tmp.replace(dest)
        write_atomic(dest.parent / "timestamp.txt", sub.submitted_at + "\n")
        job = Job(
            root=root,
            out=out,
            assignment=assignment,
            student=sub.student,
            submitted=dest,
            source=sub.path,
            submitted_at=sub.submitted_at,
            notes=tuple(sub.notes),
            cell_timeout=cell_timeout,
            notebook_timeout=notebook_timeout,
            isolated=isolation.isolated,
            digest=key,
        )
        try:
            nb = read_notebook(dest)
        except UserError as err:
            done[sub.student] = failed_result(
                job, str(err).replace(str(dest), sub.path.name), max_total
            )
            progress(f"{sub.student}: 0/{max_total:g} (not a notebook)")
            continue
        found = assignment_of(nb, root)
        if found != assignment:
            what = f"a notebook of {found!r}" if found else "no exercise of this course"
            done[sub.student] = failed_result(
                job, f"{sub.path.name} holds {what} (by its cells), not {assignment!r}", max_total
            )
            progress(f"{sub.student}: 0/{max_total:g} (wrong assignment)")
            continue
        jobs.append(job)
    return done, jobs


@contextmanager
def _grading(
    jobs: list[Job], n_jobs: int, progress: Progress, max_total: float
) -> Iterator[Iterator[StudentResult]]:
    """Start grading ``jobs``; give the results one by one as they finish.

    With several workers the kernels are already running when this gives its iterator, so
    what the caller does before reading it (opening or making the gradebook) takes no time
    of its own. Leaving early (an error) cancels the jobs not yet started.
    """
    total = len(jobs)

    def report(i: int, r: StudentResult) -> StudentResult:
        note = f" ({r.notes[0]})" if r.notes else ""
        progress(
            f"[{i}/{total}] {r.student}: {r.score:g}/{r.max_score:g} in {r.seconds:.1f} s{note}"
        )
        return r

    if n_jobs <= 1 or total <= 1:
        uid = acquire_uid() if jobs and jobs[0].isolated else None
        try:
            yield (report(i, _safe_run(job, uid, max_total)) for i, job in enumerate(jobs, 1))
        finally:
            _retire_trusted()
        return
    from rlcourse.grading.autograde import failed_result

    # fork: workers start in milliseconds and need no importable __main__ (a script calling
    # grade() works unguarded); the parent holds no threads or connections at this point.
    # The first submit forks every worker, before the parent opens the gradebook.
    ctx = multiprocessing.get_context("fork")
    pool = ProcessPoolExecutor(max_workers=n_jobs, mp_context=ctx, initializer=_init_worker)
    try:
        futures = {pool.submit(_work, job): job for job in jobs}

        def finished() -> Iterator[StudentResult]:
            for i, future in enumerate(as_completed(futures), 1):
                job = futures[future]
                try:
                    result = future.result()
                except Exception as err:  # the worker itself died: that file only
                    result = failed_result(job, f"grading this file failed: {err}", max_total)
                yield report(i, result)

        yield finished()
    finally:
        pool.shutdown(wait=True, cancel_futures=True)


def _record(gb: Gradebook, assignment: str, r: StudentResult) -> None:
    """Put one student's result in the gradebook (committed before the next student's)."""
    gb.update_or_create_student(r.student)
    stamp = parse_utc(r.submitted_at) if r.submitted_at else None
    sub = gb.update_or_create_submission(assignment, r.student, timestamp=stamp)
    scores = {c.grade_id: c.score for c in r.cells}
    for notebook in sub.notebooks:
        for g in notebook.grades:
            g.auto_score = scores.get(g.name, 0.0)
            g.needs_manual_grade = False
    gb.db.commit()


def _gradebook_rows(url: str, assignment: str) -> dict[str, tuple[float, float]]:
    from nbgrader.api import Gradebook

    with Gradebook(url) as gb:
        return {
            s.student.id: (float(s.score), float(s.max_score))
            for s in gb.find_assignment(assignment).submissions
        }


def _write_csv(path: Path, assignment: str, rows: dict[str, tuple[float, float]]) -> None:
    """Write ``grades.csv``: this assignment's rows as the gradebook has them, other
    assignments' rows as they were."""
    kept: dict[tuple[str, str], list[str]] = {}
    if path.is_file():
        with path.open(newline="", encoding="utf-8") as handle:
            for row in csv.DictReader(handle):
                if set(CSV_COLUMNS) <= set(row) and row["assignment"] != assignment:
                    kept[(row["assignment"], row["student"])] = [row[c] for c in CSV_COLUMNS]
    for student, (score, max_score) in rows.items():
        kept[(assignment, student)] = [student, assignment, f"{score:g}", f"{max_score:g}"]
    buffer = io.StringIO()
    writer = csv.writer(buffer, lineterminator="\n")
    writer.writerow(CSV_COLUMNS)
    for key in sorted(kept):
        writer.writerow(kept[key])
    write_atomic(path, buffer.getvalue())


def _record_key(
    out: Path, assignment: str, results: Iterable[StudentResult], state: list[str]
) -> str:
    """What the recorded outputs were made from: every result, the run's due date, decisions
    and problems, and the size and time of every output file as it was left."""
    parts = [
        json.dumps(r.to_json(), sort_keys=True) for r in sorted(results, key=lambda r: r.student)
    ]
    for name in (
        "gradebook.db",
        "grades.csv",
        f"grades-questions-{assignment}.csv",
        f"summary-{assignment}.html",
    ):
        try:
            st = (out / name).stat()
        except OSError:
            return ""  # an output is missing: it must be written again
        parts.append(f"{name} {st.st_size} {st.st_mtime_ns}")
    return digest(*parts, "", *state)


def _marker(out: Path, assignment: str) -> Path:
    return out / "results" / assignment / ".recorded"


def _recorded(
    out: Path, assignment: str, results: Iterable[StudentResult], state: list[str]
) -> bool:
    """True when the gradebook, ``grades.csv`` and the reports already hold exactly
    ``results`` (a re-run with nothing new to grade then has nothing to write either)."""
    key = _record_key(out, assignment, results, state)
    try:
        return bool(key) and _marker(out, assignment).read_text(encoding="utf-8") == key
    except OSError:
        return False


def _mark_recorded(
    out: Path, assignment: str, results: Iterable[StudentResult], state: list[str]
) -> None:
    write_atomic(_marker(out, assignment), _record_key(out, assignment, results, state))


def grade(
    root: Path,
    assignment: str,
    files: list[Path],
    out: Path,
    *,
    cell_timeout: int = CELL_TIMEOUT,
    notebook_timeout: int = NOTEBOOK_TIMEOUT,
    jobs: int | None = None,
    isolation: str = "auto",
    force: bool = False,
    due: datetime | None = None,
    progress: Progress | None = None,
) -> tuple[list[StudentResult], list[str]]:
    """Grade ``files`` for ``assignment`` into ``out``; write the gradebook, feedback,
    ``grades.csv``, ``grades-questions.csv`` and ``summary.html``.

    Returns one result per student graded in this run (sorted by student) and the problems
    that kept a file from being attributed to any student (those files get no row). Raises
    :class:`UserError` when student code cannot be isolated, unless ``isolation="none"``.
    """
    ensure_tools_on_path()
    require_assignment(root, assignment)
    if not files:
        raise UserError("no submissions given")
    say = progress or (lambda _line: None)
    chosen = choose_isolation(isolation)
    say(chosen.describe())
    out = out.resolve()
    out.mkdir(parents=True, exist_ok=True)
    quiet = _quiet()
    try:
        _snapshot(root, assignment, out)
        source = read_notebook(snapshot_path(out, assignment, "source"))
        max_total = sum(float(c.metadata.nbgrader.get("points", 0)) for c in test_cells(source))
        subs, problems, decisions = choose(files, assignment)
        for line in decisions:
            say(line)
        done, todo = _prepare_jobs(
            subs,
            root,
            assignment,
            out,
            max_total=max_total,
            settings=(cell_timeout, notebook_timeout, chosen),
            force=force,
            progress=say,
        )
        state = [due.isoformat() if due else "", *decisions, "", *problems]
        if not todo and _recorded(out, assignment, done.values(), state):
            say("nothing new to grade; the gradebook, grades.csv and the reports are up to date")
            return [done[s] for s in sorted(done)], problems
        from nbgrader.api import Gradebook

        start = time.monotonic()
        # Each result goes into the gradebook as it arrives, while the other kernels run;
        # a run killed part-way records every result again when it is started again.
        with _grading(todo, jobs or default_jobs(), say, max_total) as graded:
            url = _ensure_gradebook(root, assignment, out)
            with Gradebook(url) as gb:
                if due is not None:
                    gb.update_or_create_assignment(assignment, duedate=due)
                for student in sorted(done):
                    _record(gb, assignment, done[student])
                for r in graded:
                    done[r.student] = r
                    _record(gb, assignment, r)
        if todo:
            say(f"graded {len(todo)} submission(s) in {time.monotonic() - start:.1f} s")
        results = [done[s] for s in sorted(done)]
        rows = _gradebook_rows(url, assignment)
        _write_csv(out / "grades.csv", assignment, rows)
        from rlcourse.grading.reports import write_reports

        write_reports(out, assignment, root, url, due=due, decisions=decisions, problems=problems)
        _mark_recorded(out, assignment, results, state)
    finally:
        quiet.__exit__(None, None, None)
    return results, problems
