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
from collections.abc import Callable, Iterator
from concurrent.futures import ProcessPoolExecutor, as_completed
from contextlib import contextmanager
from dataclasses import asdict
from datetime import UTC, datetime
from pathlib import Path
from typing import TYPE_CHECKING

from rlcourse.grading.collect import Submission, choose, expand, identify, parse_utc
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
from rlcourse.grading.late import (
    LatePolicy,
    current_policy,
    describe_lateness,
    mark_feedback,
    parse_due,
)
from rlcourse.grading.notebooks import read_notebook, test_cells
from rlcourse.grading.results import (
    GRADER_VERSION,
    StudentResult,
    digest,
    load_result,
    result_path,
    save_result,
    snapshot_path,
    submitted_path,
    write_atomic,
)
from rlcourse.grading.roster import Member, kept_roster
from rlcourse.grading.sandbox import Isolation, acquire_uid, choose_isolation

if TYPE_CHECKING:
    from nbgrader.api import Gradebook

    from rlcourse.grading.autograde import Job

# nbgrader, nbconvert and SQLAlchemy (seconds of imports) are imported in the functions that
# grade or record, so that a re-run with nothing new to do costs about a second.

Progress = Callable[[str], None]
CSV_COLUMNS = ["student", "assignment", "score", "max_score", "note"]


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
                    grades[(sub.student.id, g.name)] = (
                        g.manual_score,
                        g.extra_credit,
                        g.auto_score,
                        g.max_score,
                    )
            for c in nb.comments:
                if c.manual_comment:
                    comments[(sub.student.id, c.name)] = c.manual_comment
    return {"grades": grades, "comments": comments, "duedate": assignment.duedate}


def _restore_manual(gb: Gradebook, assignment: str, kept: dict, say: Progress) -> None:
    """Put back what :func:`_manual_entries` kept; name what no longer has a cell."""
    lost = []
    for (student, cell), (score, extra, *_) in kept.get("grades", {}).items():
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


def _manual_notes(url: str, assignment: str) -> dict[str, list[str]]:
    """What the instructor entered by hand for each student (nbgrader's formgrader or its
    API), said as the student's console line, summary row and feedback page say it."""
    from nbgrader.api import Gradebook

    with Gradebook(url) as gb:
        entries = _manual_entries(gb.find_assignment(assignment))
    notes: dict[str, list[str]] = {}
    for (student, cell), (score, extra, auto, top) in sorted(entries["grades"].items()):
        if score is not None:
            notes.setdefault(student, []).append(
                f"{cell}: {score:g}/{top:g} given by the instructor (the tests gave {auto or 0:g})"
            )
        if extra:
            notes.setdefault(student, []).append(f"{cell}: {extra:g} extra credit")
    for (student, cell), text in sorted(entries["comments"].items()):
        notes.setdefault(student, []).append(f"instructor's comment on {cell}: {text}")
    return notes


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
        kept = submitted_path(out, assignment, result.student)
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

        dest = submitted_path(out, assignment, sub.student)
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


def _record(gb: Gradebook, assignment: str, r: StudentResult, policy: LatePolicy) -> None:
    """Put one student's result, and its late penalty, in the gradebook (committed before
    the next student's)."""
    gb.update_or_create_student(r.student)
    stamp = parse_utc(r.submitted_at) if r.submitted_at else None
    sub = gb.update_or_create_submission(assignment, r.student, timestamp=stamp)
    scores = {c.grade_id: c.score for c in r.cells}
    penalty = policy.penalty(r.score, r.max_score, r.submitted_at)
    for notebook in sub.notebooks:
        for g in notebook.grades:
            g.auto_score = scores.get(g.name, 0.0)
            g.needs_manual_grade = False
        notebook.late_submission_penalty = penalty or None
    gb.db.commit()


def _mark_page(r: StudentResult | None, policy: LatePolicy, manual: list[str]) -> None:
    """Say on the student's feedback page how late the work was and what it cost, and what
    the instructor gave or wrote by hand."""
    if r is None or r.feedback is None:
        return
    late = policy.lateness(r.submitted_at)
    lines = []
    if late is not None:
        penalty = policy.penalty(r.score, r.max_score, r.submitted_at)
        text = f"Late by {describe_lateness(late)} (due {policy.due_at.isoformat(sep=' ')})"
        lines.append(text + (f": {penalty:g} points off." if penalty else "."))
    mark_feedback(r.feedback, [*lines, *manual])


def _gradebook_rows(
    url: str, assignment: str, roster: dict[str, Member] | None
) -> dict[str, tuple[float, float, str]]:
    """Each student's score after any late penalty, the maximum, and a note: every roster
    student is there, with 0 and "no submission" when they handed in nothing."""
    from nbgrader.api import Gradebook

    with Gradebook(url) as gb:
        found = gb.find_assignment(assignment)
        rows: dict[str, tuple[float, float, str]] = {}
        for s in found.submissions:
            penalty = float(s.late_submission_penalty or 0.0)
            note = f"late: {penalty:g} points off" if penalty else ""
            rows[s.student.id] = (max(0.0, float(s.score) - penalty), float(s.max_score), note)
        top = float(found.max_score)
    for member in (roster or {}).values():
        rows.setdefault(member.id, (0.0, top, "no submission"))
    return rows


def _write_csv(path: Path, assignment: str, rows: dict[str, tuple[float, float, str]]) -> None:
    """Write ``grades.csv``: this assignment's rows as the gradebook has them, other
    assignments' rows as they were."""
    kept: dict[tuple[str, str], list[str]] = {}
    if path.is_file():
        with path.open(newline="", encoding="utf-8") as handle:
            for row in csv.DictReader(handle):
                if set(CSV_COLUMNS[:4]) <= set(row) and row["assignment"] != assignment:
                    kept[(row["assignment"], row["student"])] = [
                        row.get(c) or "" for c in CSV_COLUMNS
                    ]
    for student, (score, max_score, note) in rows.items():
        kept[(assignment, student)] = [student, assignment, f"{score:g}", f"{max_score:g}", note]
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
    due: datetime | str | None = None,
    late_penalty: float | None = None,
    zero_after: float | None = None,
    roster: Path | None = None,
    progress: Progress | None = None,
) -> tuple[list[StudentResult], list[str]]:
    """Grade ``files`` for ``assignment`` into ``out``; write the gradebook, feedback,
    ``grades.csv``, ``grades-questions.csv``, the LMS exports and ``summary.html``.

    ``due``, ``late_penalty`` and ``zero_after`` change the assignment's late policy (see
    :mod:`rlcourse.grading.late`; ``None`` keeps the stored value); ``roster`` gives the class
    list (see :mod:`rlcourse.grading.roster`; ``None`` keeps the stored one). Returns one result
    per student graded in this run (sorted by student) and the problems that kept a file from
    being graded (those files get no row). Raises :class:`UserError` for bad input, and when
    student code cannot be isolated, unless ``isolation="none"``.
    """
    ensure_tools_on_path()
    require_assignment(root, assignment)
    if not files:
        raise UserError("no submissions given")
    stale_release = release_problem(root, assignment)
    if stale_release:
        raise UserError(stale_release)
    missing = [str(f) for f in files if not Path(f).exists()]
    if missing:
        raise UserError(f"no such file or folder: {', '.join(missing)} (check the path)")
    if not expand(files, assignment):
        raise UserError(
            f"no {assignment} submissions in {', '.join(map(str, files))}: expected "
            f"{assignment}--ID.ipynb files, or ID/{assignment}/{assignment}.ipynb as "
            "nbgrader's collect writes"
        )
    if isinstance(due, datetime):  # a naive datetime is UTC
        due = (due if due.tzinfo else due.replace(tzinfo=UTC)).isoformat()
    due = parse_due(due) if isinstance(due, str) else None
    say = progress or (lambda _line: None)
    chosen = choose_isolation(isolation)
    say(chosen.describe())
    out = _usable_folder(out)
    with _locked(out):
        policy = current_policy(
            out, assignment, due=due, late_penalty=late_penalty, zero_after=zero_after
        )
        say(f"{assignment}: {policy.describe()}")
        members = kept_roster(out, roster)
        if members is not None:
            say(f"roster: {len(members)} students ({out / 'roster.csv'})")
        return _grade(
            root,
            assignment,
            files,
            out,
            settings=(cell_timeout, notebook_timeout, chosen),
            jobs=jobs,
            force=force,
            policy=policy,
            roster=members,
            say=say,
        )


def kept_files(out: Path, assignment: str, students: list[str]) -> list[Path]:
    """The files of ``students`` kept in the grading folder ``out`` (``submitted/``), for
    grading them again; a :class:`UserError` naming any student with none."""
    paths = {s: submitted_path(out, assignment, s) for s in students}
    missing = [s for s, p in paths.items() if not p.is_file()]
    if missing:
        raise UserError(
            f"no {assignment} file kept for {', '.join(missing)} in {out / 'submitted'}: give "
            "their file to grade"
        )
    return list(paths.values())


def _usable_folder(out: Path) -> Path:
    """``out`` made if need be, or a :class:`UserError` saying why it cannot be used."""
    out = out.expanduser().resolve()
    if out.exists() and not out.is_dir():
        raise UserError(f"--out {out} is a file, not a folder: give a folder for the grading")
    try:
        out.mkdir(parents=True, exist_ok=True)
        probe = out / f".probe-{os.getpid()}"
        probe.write_text("")
        probe.unlink()
    except OSError as err:
        raise UserError(
            f"--out {out} cannot be written ({err.strerror}): give another folder"
        ) from None
    return out


@contextmanager
def _locked(out: Path) -> Iterator[None]:
    """Hold ``out``'s lock while a run writes there: a second ``grade`` on the same folder is
    refused (two runs would interleave their writes to the gradebook and the CSV files)."""
    import fcntl

    path = out / ".grading.lock"
    handle = path.open("a+", encoding="utf-8")
    try:
        try:
            fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            handle.seek(0)
            holder = handle.read().strip() or "another process"
            raise UserError(
                f"{out} is being graded into by {holder}: wait for that run to finish, or "
                "grade into another --out"
            ) from None
        handle.seek(0)
        handle.truncate()
        handle.write(f"`rlcourse grade` (pid {os.getpid()}, started {time.strftime('%H:%M:%S')})")
        handle.flush()
        yield
    finally:
        handle.close()


def _grade(
    root: Path,
    assignment: str,
    files: list[Path],
    out: Path,
    *,
    settings: tuple[int, int, Isolation],
    jobs: int | None,
    force: bool,
    policy: LatePolicy,
    roster: dict[str, Member] | None,
    say: Progress,
) -> tuple[list[StudentResult], list[str]]:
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
        exercise = _exercise_key(out, assignment, settings)
        subs, problems, decisions = choose(files, assignment, roster)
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
        state = [json.dumps(asdict(policy)), *sorted(roster or ()), "", *decisions, "", *problems]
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
                due_at = policy.due_at
                gb.update_or_create_assignment(
                    assignment,
                    duedate=due_at.astimezone(UTC).replace(tzinfo=None) if due_at else None,
                )
                fresh = set()
                for r in graded:
                    done[r.student] = r
                    fresh.add(r.student)
                    _record(gb, assignment, r, policy)
                # Every other result goes in again too: a new policy or roster, or a gradebook
                # made again, changes their rows as well.
                for path in _result_files(out, assignment):
                    other = load_result(path)
                    if other is not None and other.student not in fresh:
                        _record(gb, assignment, other, policy)
                for member in (roster or {}).values():
                    first, last = member.first_last
                    gb.update_or_create_student(
                        member.id, first_name=first, last_name=last, email=member.email or None
                    )
                if manual:
                    _restore_manual(gb, assignment, manual, say)
        if todo:
            say(f"graded {len(todo)} submission(s) in {time.monotonic() - start:.1f} s")
        for r in done.values():  # each is now graded with this version
            if r.exercise != exercise:
                r.exercise = exercise
                save_result(result_path(out, assignment, r.student), r)
        results = [done[s] for s in sorted(done)]
        manual_notes = _manual_notes(url, assignment)
        for path in _result_files(out, assignment):
            other = load_result(path)
            _mark_page(other, policy, manual_notes.get(other.student, []) if other else [])
        rows = _gradebook_rows(url, assignment, roster)
        _write_csv(out / "grades.csv", assignment, rows)
        from rlcourse.grading.reports import write_reports

        write_reports(
            out,
            assignment,
            root,
            url,
            policy=policy,
            decisions=decisions,
            problems=problems,
            manual=manual_notes,
        )
        _mark_recorded(out, assignment, state)
        for r in results:  # the console shows the gradebook's final word
            score, _, note = rows.get(r.student, (r.score, r.max_score, ""))
            r.score = score
            r.notes = [*r.notes, *([note] if note else []), *manual_notes.get(r.student, [])]
    finally:
        quiet.__exit__(None, None, None)
    return results, problems
