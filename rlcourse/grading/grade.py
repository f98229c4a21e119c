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
import multiprocessing
import multiprocessing.util
import os
import shutil
import sys
import tempfile
import time
import warnings
from collections.abc import Callable, Iterator
from concurrent.futures import ProcessPoolExecutor, as_completed
from contextlib import contextmanager
from datetime import datetime
from pathlib import Path
from typing import TYPE_CHECKING

from rlcourse.grading.collect import Submission, choose, identify, parse_utc
from rlcourse.grading.course import (
    CELL_TIMEOUT,
    NOTEBOOK_TIMEOUT,
    ensure_tools_on_path,
    release_notebook_path,
    release_problem,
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
    save_result,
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


def _ensure_gradebook(
    root: Path, assignment: str, out: Path, points: dict[str, float], say: Progress
) -> tuple[str, dict]:
    """The gradebook URL, with ``assignment`` in it as the exercise now is (``points``: each
    test cell's points), and the manual scores and comments to put back once the results are
    recorded; a new gradebook appears whole or not at all.

    A gradebook made before a test was added, removed or given other points keeps the old
    cells, and with them wrong maxima (a score above the maximum): then this assignment
    alone is made again in it, its due date, manual scores and comments kept.
    """
    from nbgrader.api import Gradebook, MissingEntry

    from rlcourse.grading.release import generate

    db = out / "gradebook.db"
    url = f"sqlite:///{db}"
    kept: dict = {}
    if db.is_file():
        with Gradebook(url) as gb:
            try:
                found = gb.find_assignment(assignment)
            except MissingEntry:
                found = None
            if found is not None:
                have = {
                    c.name: float(c.max_score) for nb in found.notebooks for c in nb.grade_cells
                }
                if have == points:
                    return url, kept
                kept = _manual_entries(found)
                say(
                    f"{assignment}: the gradebook holds the exercise's old tests or points; "
                    "making this assignment again in it (manual scores and comments kept; "
                    "other assignments untouched)"
                )
                gb.remove_assignment(assignment)
        generate(root, [assignment], release=out / "release", state=out)
        if kept.get("duedate") is not None:
            with Gradebook(url) as gb:
                gb.update_or_create_assignment(assignment, duedate=kept["duedate"])
        return url, kept
    tmp = Path(tempfile.mkdtemp(prefix=".gradebook-", dir=out))
    try:
        generate(root, [assignment], release=out / "release", state=tmp)
        (tmp / "gradebook.db").replace(db)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    return url, kept


def _manual_entries(assignment) -> dict:  # noqa: ANN001 -- nbgrader's Assignment
    """What an instructor entered by hand for ``assignment`` (nbgrader's formgrader or its
    API): manual scores and extra credit by (student, cell), comments by (student, cell),
    and the due date."""
    grades, comments = {}, {}
    for sub in assignment.submissions:
        for nb in sub.notebooks:
            for g in nb.grades:
                if g.manual_score is not None or g.extra_credit:
                    grades[(sub.student.id, g.name)] = (g.manual_score, g.extra_credit)
            for c in nb.comments:
                if c.manual_comment:
                    comments[(sub.student.id, c.name)] = c.manual_comment
    return {"grades": grades, "comments": comments, "duedate": assignment.duedate}


def _restore_manual(gb: Gradebook, assignment: str, kept: dict, say: Progress) -> None:
    """Put back what :func:`_manual_entries` kept; name what no longer has a cell."""
    lost = []
    for (student, cell), (score, extra) in kept.get("grades", {}).items():
        try:
            g = gb.find_grade(cell, assignment, assignment, student)
        except Exception:  # noqa: BLE001 -- the cell or the submission is gone
            lost.append(f"{student}/{cell}")
            continue
        g.manual_score, g.extra_credit = score, extra
    for (student, cell), text in kept.get("comments", {}).items():
        try:
            gb.find_comment(cell, assignment, assignment, student).manual_comment = text
        except Exception:  # noqa: BLE001 -- the cell or the submission is gone
            lost.append(f"{student}/{cell} (comment)")
    gb.db.commit()
    if lost:
        say(f"{assignment}: manual entries whose cell is gone, not kept: {', '.join(lost)}")


def _exercise_key(out: Path, assignment: str, settings: tuple[int, int, Isolation]) -> str:
    """The version of the exercise and the grader a result is made with: the grader, the
    exercise's source and release as this run took them, the limits and the isolation."""
    cell_timeout, notebook_timeout, isolation = settings
    return digest(
        GRADER_VERSION,
        snapshot_path(out, assignment, "source").read_bytes(),
        snapshot_path(out, assignment, "release").read_bytes(),
        str(cell_timeout),
        str(notebook_timeout),
        isolation.mode,
    )


def _changes(old: Path, new: Path) -> list[str]:
    """How the test cells of source notebook ``new`` differ from those of ``old``."""
    if not old.is_file():
        return []

    def cells(path: Path) -> dict[str, tuple[float, str]]:
        return {
            c.metadata.nbgrader["grade_id"]: (
                float(c.metadata.nbgrader.get("points", 0)),
                c.source,
            )
            for c in test_cells(read_notebook(path))
        }

    before, after = cells(old), cells(new)
    lines = [f"new test {g} ({after[g][0]:g} points)" for g in after if g not in before]
    lines += [f"test {g} removed" for g in before if g not in after]
    for g in after.keys() & before.keys():
        if after[g][0] != before[g][0]:
            lines.append(f"{g}: {before[g][0]:g} -> {after[g][0]:g} points")
        elif after[g][1] != before[g][1]:
            lines.append(f"{g}: its code changed (hidden tests included)")
    return sorted(lines)


def _stale_elsewhere(
    out: Path, assignment: str, exercise: str, given: set[str]
) -> tuple[list[Submission], list[str]]:
    """Students not among ``given`` whose result was made with another version of the exercise
    or the grader: their kept files (``submitted/``) to grade again, and those with none."""
    again, lost = [], []
    for path in _result_files(out, assignment):
        result = load_result(path)
        if result is None or result.student in given or result.exercise == exercise:
            continue
        kept = out / "submitted" / result.student / assignment / f"{assignment}.ipynb"
        sub = identify(kept, assignment)[0] if kept.is_file() else None
        if sub is None or sub.student != result.student:
            lost.append(result.student)
            continue
        sub.submitted_at = result.submitted_at or sub.submitted_at
        again.append(sub)
    return again, lost


def _snapshot(root: Path, assignment: str, out: Path) -> list[str]:
    """Copy the exercise's source and release notebooks for this run (see snapshot_path);
    return how its tests changed since the last run's copy.

    The release is the committed ``exercises/`` copy; while ``rlcourse release`` is
    rewriting it, the copy nbgrader generated into ``out/release`` for the gradebook is used
    (made again if need be): both come from the same source.
    """
    ours = out / "release" / assignment / f"{assignment}.ipynb"
    previous = snapshot_path(out, assignment, "source")
    old = previous.with_name(".previous-source.ipynb")
    if previous.is_file():
        shutil.copyfile(previous, old)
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
    changes = _changes(old, previous)
    old.unlink(missing_ok=True)
    return changes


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
    exercise = _exercise_key(out, assignment, settings)
    done: dict[str, StudentResult] = {}
    jobs: list[Job] = []
    for sub in subs:
        raw = sub.path.read_bytes()
        key = digest(exercise, raw, sub.submitted_at, "\n".join(sub.notes))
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


def _record_key(out: Path, assignment: str, state: list[str]) -> str:
    """What the recorded outputs were made from: every result of the assignment on disk (not
    only this run's students: a run may grade others again), the run's due date, decisions
    and problems, and the size and time of every output file as it was left."""
    parts = sorted(p.read_text(encoding="utf-8") for p in _result_files(out, assignment))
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


def _result_files(out: Path, assignment: str) -> list[Path]:
    return sorted((out / "results" / assignment).glob("*.json"))


def _marker(out: Path, assignment: str) -> Path:
    return out / "results" / assignment / ".recorded"


def _recorded(out: Path, assignment: str, state: list[str]) -> bool:
    """True when the gradebook, ``grades.csv`` and the reports already hold exactly the
    results on disk (a re-run with nothing new to grade then has nothing to write either)."""
    key = _record_key(out, assignment, state)
    try:
        return bool(key) and _marker(out, assignment).read_text(encoding="utf-8") == key
    except OSError:
        return False


def _mark_recorded(out: Path, assignment: str, state: list[str]) -> None:
    write_atomic(_marker(out, assignment), _record_key(out, assignment, state))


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
    stale_release = release_problem(root, assignment)
    if stale_release:
        raise UserError(stale_release)
    say = progress or (lambda _line: None)
    chosen = choose_isolation(isolation)
    say(chosen.describe())
    out = out.resolve()
    out.mkdir(parents=True, exist_ok=True)
    quiet = _quiet()
    try:
        changes = _snapshot(root, assignment, out)
        if changes:
            say(f"{assignment} changed since the last run: {'; '.join(changes)}")
        source = read_notebook(snapshot_path(out, assignment, "source"))
        points = {
            c.metadata.nbgrader["grade_id"]: float(c.metadata.nbgrader.get("points", 0))
            for c in test_cells(source)
        }
        max_total = sum(points.values())
        settings = (cell_timeout, notebook_timeout, chosen)
        exercise = _exercise_key(out, assignment, settings)
        subs, problems, decisions = choose(files, assignment)
        for line in decisions:
            say(line)
        again, lost = _stale_elsewhere(out, assignment, exercise, {s.student for s in subs})
        if again:
            say(
                f"{len(again)} other student(s) were graded with another version of {assignment} "
                "or of the grader; grading them again too, from their files kept in "
                f"submitted/: {', '.join(s.student for s in again)}"
            )
        if lost:
            problems = [
                *problems,
                *(
                    f"{student}: graded with another version of {assignment} and no file kept "
                    f"in submitted/; hand their file to `rlcourse grade` again"
                    for student in lost
                ),
            ]
        subs = sorted([*subs, *again], key=lambda s: s.student)
        done, todo = _prepare_jobs(
            subs,
            root,
            assignment,
            out,
            max_total=max_total,
            settings=settings,
            force=force,
            progress=say,
        )
        state = [due.isoformat() if due else "", *decisions, "", *problems]
        if not todo and _recorded(out, assignment, state):
            say("nothing new to grade; the gradebook, grades.csv and the reports are up to date")
            return [done[s] for s in sorted(done)], problems
        from nbgrader.api import Gradebook

        start = time.monotonic()
        # Each result goes into the gradebook as it arrives, while the other kernels run;
        # a run killed part-way records every result again when it is started again.
        with _grading(todo, jobs or default_jobs(), say, max_total) as graded:
            url, manual = _ensure_gradebook(root, assignment, out, points, say)
            with Gradebook(url) as gb:
                if due is not None:
                    gb.update_or_create_assignment(assignment, duedate=due)
                for student in sorted(done):
                    _record(gb, assignment, done[student])
                for r in graded:
                    done[r.student] = r
                    _record(gb, assignment, r)
                if manual:  # made again: every other student's result goes back in too
                    for path in _result_files(out, assignment):
                        other = load_result(path)
                        if other is not None and other.student not in done:
                            _record(gb, assignment, other)
                    _restore_manual(gb, assignment, manual, say)
        if todo:
            say(f"graded {len(todo)} submission(s) in {time.monotonic() - start:.1f} s")
        for r in done.values():  # each is now graded with this version
            if r.exercise != exercise:
                r.exercise = exercise
                save_result(result_path(out, assignment, r.student), r)
        results = [done[s] for s in sorted(done)]
        rows = _gradebook_rows(url, assignment)
        _write_csv(out / "grades.csv", assignment, rows)
        from rlcourse.grading.reports import write_reports

        write_reports(out, assignment, root, url, due=due, decisions=decisions, problems=problems)
        _mark_recorded(out, assignment, state)
    finally:
        quiet.__exit__(None, None, None)
    return results, problems
