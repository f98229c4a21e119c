"""Grade one submission: rebuild its notebook from the exercise, run it in two sandboxed
kernels, score its test cells, write its feedback. One call per submission, in a worker process.

The student's kernel runs the answer cells (and the exercise's locked set-up cells); the
trusted kernel runs the test cells, calling the student's functions through
:mod:`rlcourse.grading.evidence`, and its run alone decides the scores. The notebook the trusted
kernel runs is made here (:func:`split`): each cell of the student's becomes a call that runs it
in the student's kernel, and after the run the cells get their own source back for the feedback.

The grader owns everything that decides a score. What the student handed in contributes only
the *source of its answer cells* (and the ordinary cells it added); the test cells, their
points, ids and types, and every locked cell come from the instructor's notebook, so edited
tests, tampered points, invented graded cells, retyped cells and forged outputs count for
nothing. Scores are read from the execution the grader watched: a test cell scores its points
when its run raised no error (nbgrader's rule), judged by both the error output and the
kernel's execute reply.
"""

from __future__ import annotations

import ast
import hashlib
import json
import shutil
import tempfile
import time
from copy import deepcopy
from dataclasses import dataclass
from pathlib import Path

import nbformat
from jupyter_core.utils import run_sync
from nbformat.notebooknode import NotebookNode
from nbformat.v4 import new_code_cell
from nbgrader.preprocessors import LimitOutput
from nbgrader.utils import determine_grade
from traitlets.config import Config

from rlcourse.grading.evidence import STOP_GRACE
from rlcourse.grading.feedback import write_feedback, write_plain_feedback
from rlcourse.grading.notebooks import (
    grade_id,
    is_test_cell,
    read_notebook,
    repair,
    test_cells,
    top_level,
)
from rlcourse.grading.own_work import own_work, redacted_package
from rlcourse.grading.preprocessors import (
    BoundedExecute,
    StderrNotCounted,
    cpu_of,
    queue_wait_of,
)
from rlcourse.grading.results import (
    CellResult,
    StudentResult,
    result_path,
    save_result,
    snapshot_path,
)
from rlcourse.grading.sandbox import (
    Limits,
    SandboxKernelManager,
    TrustedKernelManager,
    prepare_scratch,
)
from rlcourse.grading.selfcheck import TIMEOUT_NAMES, cell_error, error_message


@dataclass(frozen=True)
class Job:
    """Everything a worker needs to grade one submission (picklable)."""

    root: Path
    out: Path
    assignment: str
    student: str
    submitted: Path  # the copy of the file handed in, under out/submitted
    source: Path  # the file as given on the command line (for the record)
    submitted_at: str
    notes: tuple[str, ...]
    cell_timeout: int
    notebook_timeout: int
    isolated: bool
    digest: str


def autograded_path(out: Path, assignment: str, student: str) -> Path:
    return out / "autograded" / student / assignment / f"{assignment}.ipynb"


def _as_type(cell: NotebookNode, cell_type: str) -> NotebookNode:
    if cell_type == "code":
        new = new_code_cell(cell.source, metadata=deepcopy(cell.metadata))
    else:
        new = nbformat.v4.new_markdown_cell(cell.source, metadata=deepcopy(cell.metadata))
        if cell_type == "raw":
            new = nbformat.v4.new_raw_cell(cell.source, metadata=deepcopy(cell.metadata))
    if "id" in cell:
        new["id"] = cell["id"]
    return new


def prepare(
    nb: NotebookNode, source: NotebookNode, release: NotebookNode
) -> tuple[NotebookNode, list[str]]:
    """The notebook to run: the student's answers inside the instructor's exercise.

    Returns it with the notes a student should read (what was repaired or assumed).
    """
    nb, notes = repair(nb, release)
    by_id = {grade_id(c): c for c in source.cells if grade_id(c)}
    released = {grade_id(c): c for c in release.cells if grade_id(c)}
    cells = []
    for cell in nb.cells:
        gid = grade_id(cell)
        cell.setdefault("metadata", {})
        if gid is None or gid not in by_id:
            if gid is not None:
                notes.append(
                    f"a cell claiming the grade id {gid!r}, which the exercise does not "
                    "have, ran as ordinary code"
                )
            cell.metadata.pop("nbgrader", None)
            cells.append(cell)
            continue
        ref = by_id[gid]
        if cell.cell_type != ref.cell_type:
            notes.append(
                f"cell {gid!r} was a {cell.cell_type} cell; it was graded as the exercise's "
                f"{ref.cell_type} cell"
            )
            cell = _as_type(cell, ref.cell_type)
        cell.metadata["nbgrader"] = deepcopy(ref.metadata.nbgrader)
        if not ref.metadata.nbgrader.get("solution"):
            shown = released.get(gid, ref).source
            known = {shown.strip(), ref.source.strip()}
            if is_test_cell(ref) and cell.source.strip() not in known:
                notes.append(f"test cell {gid!r} was edited; the exercise's version was run")
            cell.source = ref.source if is_test_cell(ref) else shown
        cells.append(cell)
    nb.cells = cells
    order = [grade_id(c) for c in nb.cells if grade_id(c) in released]
    expected = [g for g in released if g in order]
    if order != expected:
        notes.append("graded cells were moved; the notebook ran in the order it was handed in")
    for cell in nb.cells:
        if cell.cell_type == "code":
            cell.outputs = []
            cell.execution_count = None
        cell.metadata = {k: v for k, v in cell.metadata.items() if k == "nbgrader"}
    nb.metadata = {
        "kernelspec": {"name": "python3", "display_name": "Python 3", "language": "python"},
        "language_info": {"name": "python"},
    }
    return nb, notes


HANDLE = "_rlcourse_student"


def answer_names(source: NotebookNode) -> list[str]:
    """The top-level names the instructor's answer cells define (functions, classes,
    constants): the names a test cell may call, bound in the trusted kernel to the student's."""
    names: list[str] = []
    for node in top_level(source, answers=True):
        found = []
        if isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef | ast.ClassDef):
            found = [node.name]
        elif isinstance(node, ast.Assign | ast.AnnAssign):
            targets = node.targets if isinstance(node, ast.Assign) else [node.target]
            found = [n.id for t in targets for n in ast.walk(t) if isinstance(n, ast.Name)]
        names += [n for n in found if n not in names]
    return names


def student_side_names(source: NotebookNode) -> list[str]:
    """Functions of the locked set-up cells marked ``@student_side``
    (:mod:`rlcourse.grading.harness`): at grading they run in the student's kernel."""
    return [
        node.name
        for node in top_level(source, answers=False)
        if isinstance(node, ast.FunctionDef)
        and any(
            (isinstance(d, ast.Name) and d.id == "student_side")
            or (isinstance(d, ast.Attribute) and d.attr == "student_side")
            for d in node.decorator_list
        )
    ]


def split(
    nb: NotebookNode, names: list[str], *, connection: Path, socket_path: Path, cells_file: Path
) -> tuple[NotebookNode, dict[int, str], dict[int, str]]:
    """The notebook the trusted kernel runs, the cells the student's kernel runs (by their
    index in it), and the source each changed cell had.

    Test cells stay as they are. Every other code cell runs in the student's kernel; a locked
    set-up cell runs in both (test cells use what it defines). After each cell of the
    student's, ``names`` are bound in the trusted kernel to the student's kernel's.
    """
    trusted = deepcopy(nb)
    first = new_code_cell(
        # A test may shadow IPython's own names (ex08 has a `_oh`): put them back, then clear
        # what the last notebook left.
        "get_ipython().init_user_ns()\n"
        "get_ipython().reset(new_session=False)\n"
        "import rlcourse.grading.evidence as _rlcourse_evidence\n"
        "_rlcourse_evidence.close_all()\n"
        f"{HANDLE} = _rlcourse_evidence.connect({str(connection)!r}, {str(socket_path)!r}, "
        f"{str(cells_file)!r})\n"
    )
    trusted.cells.insert(0, first)
    student: dict[int, str] = {}
    for index, cell in enumerate(trusted.cells):
        if index == 0 or cell.cell_type != "code" or is_test_cell(cell):
            continue
        meta = cell.metadata.get("nbgrader", {})
        student[index] = cell.source
        call = f"{HANDLE}.run_cell({index}, {names!r})\n"
        locked = bool(meta.get("locked")) and not meta.get("solution")
        # A set-up cell runs here first: then the names it defines that run in the student's
        # kernel (harness functions marked `student_side`) are bound to the student's.
        cell.source = f"{cell.source}\n{call}" if locked else call
    return trusted, student, dict(student)


def join(trusted: NotebookNode, originals: dict[int, str]) -> tuple[NotebookNode, str]:
    """The trusted run as the student's notebook: the grader's first cell removed (its error,
    if any, returned as the reason the run stopped) and every cell's own source back."""
    for index, source in originals.items():
        trusted.cells[index].source = source
    first = trusted.cells.pop(0)
    reason = ""
    err = cell_error(first)
    if err:
        reason = "the grader could not reach the notebook's kernel: " + err.splitlines()[0]
    return trusted, reason


class _Watched(BoundedExecute):
    """Remember the kernel's execute reply of every cell (its status backs up the outputs),
    and start the student's kernel beside the trusted one.

    Time and CPU count both kernels: a test cell's time is mostly the student's code running
    in the student's kernel.
    """

    student_km: SandboxKernelManager | None = None

    def preprocess(self, nb, resources=None, km=None):  # noqa: ANN001, ANN201
        self.replies: dict[int, str] = {}
        self.on_cell_executed = self._record
        self._student_pid = None
        return super().preprocess(nb, resources, km=km)

    async def async_start_new_kernel_client(self):  # noqa: ANN201 -- nbclient's
        student = self.student_km
        if student is not None:  # both kernels start at once; the student's is waited for below
            await student.start_kernel(extra_arguments=list(self.extra_arguments))
        client = await super().async_start_new_kernel_client()
        if student is not None:
            probe = student.client()
            probe.start_channels()
            try:
                await probe.wait_for_ready(timeout=self.startup_timeout)
            finally:
                probe.stop_channels()
            student.lock_scratch()
        lock = getattr(self.km, "lock_scratch", None)
        if lock is not None:  # the kernel's sockets exist now: no more files there
            lock()
        return client

    # nbclient's synchronous set-up calls the base class's coroutine through a wrapper made
    # when the class was defined: without this line the override above never runs.
    start_new_kernel_client = run_sync(async_start_new_kernel_client)

    def _record(self, cell, cell_index, execute_reply):  # noqa: ANN001, ANN202
        self.replies[cell_index] = (execute_reply or {}).get("content", {}).get("status", "")
        self.cpu = max(getattr(self, "cpu", 0.0), self.kernel_cpu())

    def _student(self) -> int | None:
        if self._student_pid is None and self.student_km is not None:
            self._student_pid = _kernel_pid(self.student_km)
        return self._student_pid

    def _queue_wait(self) -> float:
        return super()._queue_wait() + queue_wait_of(self._student())

    cpu_at_start = 0.0

    def kernel_cpu(self) -> float:
        """CPU seconds of this notebook in both kernels (the trusted one serves many)."""
        return super().kernel_cpu() - self.cpu_at_start + cpu_of(self._student())


def _kernel_pid(km: SandboxKernelManager) -> int | None:
    finder = BoundedExecute()
    finder.km = km
    return finder._find_kernel()


class TrustedPool:
    """The trusted kernel of one worker, kept from one submission to the next.

    It never runs student code, so nothing a submission does can change it: what a submission
    sends is data, and the kernel's namespace is cleared before the next submission's tests
    (only imported modules stay, which is what saves the half second of CPU a kernel costs to
    start). It is started anew after a submission whose run was cut short (a time-out, a
    kernel that died) and after ``MAX_USES`` submissions or ``MAX_CPU`` seconds of its CPU,
    and shut down when the worker ends.
    """

    MAX_USES = 100
    MAX_CPU = 200.0

    def __init__(self) -> None:
        self.km: TrustedKernelManager | None = None
        self.base: Path | None = None
        self.key: tuple = ()
        self.uses = 0
        self.cpu_at_start = 0.0

    def kernel(self, job: Job, prefix: str) -> tuple[TrustedKernelManager, Path, Path]:
        """The kernel for ``job``, its own folder and the folder where student kernels' folders
        go (which it sees)."""
        key = (job.isolated, job.notebook_timeout)
        if self.km is not None and (
            key != self.key
            or self.uses >= self.MAX_USES
            or cpu_of(_kernel_pid(self.km)) > self.MAX_CPU
            or not run_sync(self.km.is_alive)()
        ):
            self.retire()
        if self.km is None:
            base = Path(tempfile.mkdtemp(prefix=prefix + "trusted-", dir="/tmp"))
            base.chmod(0o711)
            trusted, students = base / "trusted", base / "students"
            prepare_scratch(trusted, None)
            students.mkdir()
            students.chmod(0o711)
            limits = Limits.for_notebook(job.notebook_timeout)
            limits = Limits(cpu_seconds=limits.cpu_seconds + int(self.MAX_CPU))
            km = TrustedKernelManager(
                scratch=str(trusted),
                uid=-1,
                isolated=job.isolated,
                limits=vars(limits),
                shared=str(students),
            )
            run_sync(km.start_kernel)(extra_arguments=list(BoundedExecute().extra_arguments))
            self.km, self.base, self.key, self.uses = km, base, key, 0
        self.uses += 1
        self.cpu_at_start = cpu_of(_kernel_pid(self.km))
        return self.km, self.base / "trusted", self.base / "students"

    def retire(self) -> None:
        km, base, self.km, self.base = self.km, self.base, None, None
        if km is not None and km.has_kernel:
            try:
                run_sync(km.shutdown_kernel)(now=True)
            except Exception:  # noqa: BLE001 -- a kernel already gone
                pass
        if base is not None:
            shutil.rmtree(base, ignore_errors=True)


#: This process's trusted kernel (one per grading worker).
POOL = TrustedPool()


def execute(
    nb: NotebookNode,
    *,
    scratch: Path,
    uid: int | None,
    job: Job,
    names: list[str],
    package_copy: Path | None = None,
    retried: bool = False,
) -> tuple[NotebookNode, dict[int, str], str, float]:
    """Run ``nb``: its test cells in the trusted kernel, everything else in the student's
    (both sandboxed); return it executed, the reply statuses, why the run stopped early ('' if
    it did not) and both kernels' CPU seconds up to the last cell."""
    original = deepcopy(nb)
    km, trusted_dir, students = POOL.kernel(job, scratch_prefix(job.out))
    student_dir = students / scratch.name
    prepare_scratch(student_dir, uid)
    cells_file = trusted_dir / f"{scratch.name}.json"
    trusted_nb, cells, originals = split(
        nb,
        names,
        connection=student_dir / "kernel.json",
        socket_path=student_dir / "evidence.sock",
        cells_file=cells_file,
    )
    cells_file.write_text(json.dumps({str(k): v for k, v in cells.items()}))
    student_km = SandboxKernelManager(
        scratch=str(student_dir),
        uid=-1 if uid is None else uid,
        isolated=job.isolated,
        limits=vars(Limits.for_notebook(job.notebook_timeout)),
        package_copy=str(package_copy or ""),
    )
    config = Config()
    config.BoundedExecute.timeout = job.cell_timeout
    config.BoundedExecute.notebook_timeout = job.notebook_timeout
    executor = _Watched(config=config)
    executor.student_km = student_km
    executor.cpu_at_start = POOL.cpu_at_start
    executor.allow_errors = True
    executor.interrupt_on_timeout = True
    # After a cell's limit the trusted kernel is interrupted and gives the student's code
    # STOP_GRACE to stop; nbclient must wait longer than that for the cell to end, or it
    # stops the whole notebook (nbgrader's 4 s did, for code stopping a little late).
    executor.iopub_timeout = int(STOP_GRACE) + 5
    executor.log.setLevel("CRITICAL")
    resources = {"metadata": {"path": str(trusted_dir / "work")}, "nbgrader": {}}
    stopped = ""
    try:
        trusted_nb, resources = executor.preprocess(trusted_nb, resources, km=km)
    except Exception as err:  # a kernel that died, or one that stopped answering
        stopped = _stop_reason(err)
    finally:
        cpu = max(getattr(executor, "cpu", 0.0), 0.0)
        if executor.kc is not None:
            executor.kc.stop_channels()
        if student_km.has_kernel:
            run_sync(student_km.shutdown_kernel)(now=True)
        shutil.rmtree(student_dir, ignore_errors=True)
        cells_file.unlink(missing_ok=True)
    nb, reason = join(trusted_nb, originals)
    if stopped or reason or _cut_short(nb):
        POOL.retire()  # a kernel interrupted mid-cell is not reused
    if reason and not retried:
        # The grader's own first cell failed: no student code had run yet (it connects to a
        # student's kernel that has run nothing), so it is the grader's fault, never the
        # student's. A batch's first submission lost every point so, once in a few hundred on
        # a loaded machine: grade again, with fresh kernels, once.
        return execute(
            original,
            scratch=scratch,
            uid=uid,
            job=job,
            names=names,
            package_copy=package_copy,
            retried=True,
        )
    stopped = stopped or reason
    replies = {i - 1: v for i, v in getattr(executor, "replies", {}).items() if i > 0}
    return nb, replies, stopped, cpu


def _cut_short(nb: NotebookNode) -> bool:
    """Did a cell time out or get interrupted (so the kernel's state is uncertain)?"""
    for cell in nb.cells:
        for output in cell.get("outputs", []):
            if output.get("output_type") == "error" and output.get("ename") in (
                "KeyboardInterrupt",
                "CellTimeoutError",
                "TimeoutError",
            ):
                return True
    return False


def _stop_reason(err: BaseException) -> str:
    name = type(err).__name__
    text = f"{name}: {err}"
    if "DeadKernel" in name or "died" in text.lower():
        return "the notebook's kernel died while it ran (os._exit, a crash, or a resource limit)"
    if "Timeout" in text or "timed out" in text.lower():
        return "the notebook stopped answering and was stopped (an infinite loop?)"
    return "the notebook stopped running: " + text.strip().splitlines()[0]


def score(
    nb: NotebookNode, replies: dict[int, str], stopped: str, job: Job
) -> tuple[list[CellResult], list[str]]:
    """Score the executed test cells, with the notes that explain the scores."""
    cells, notes = [], []
    ran = set(replies)
    for index, cell in enumerate(nb.cells):
        if cell.cell_type != "code":
            continue
        meta = cell.metadata.get("nbgrader", {})
        if meta.get("solution") and not is_test_cell(cell):
            err = cell_error(cell)
            if err.split(":")[0] in TIMEOUT_NAMES:  # as a test cell's time-out is named
                notes.append(
                    f"answer cell {meta['grade_id']!r} timed out after at most "
                    f"{job.cell_timeout} s"
                )
            elif err:
                notes.append(f"answer cell {meta['grade_id']!r} raised {err.splitlines()[0]}")
        if not is_test_cell(cell):
            continue
        gid = meta["grade_id"]
        points, max_points = determine_grade(cell)
        message = error_message(cell)
        if index not in ran or replies.get(index) not in ("ok",):
            if not message:
                message = stopped or "did not run to the end"
            points = 0.0
        if message.startswith("timed out"):
            notes.append(f"test cell {gid!r} timed out after at most {job.cell_timeout} s")
        cells.append(CellResult(gid, float(points or 0.0), float(max_points), message))
        if any(o.get("text", "").startswith("[stderr") for o in cell.get("outputs", [])):
            notes.append(
                f"test cell {gid!r} wrote to stderr (a warning); that is not counted against you"
            )
    if stopped:
        notes.append(stopped)
    return cells, notes


def scratch_prefix(out: Path) -> str:
    """Scratch folders of one grading folder share a prefix (tests find their kernels by it)."""
    return "rlg-" + hashlib.sha256(str(out).encode()).hexdigest()[:6] + "-"


def run_job(job: Job, uid: int | None = None) -> StudentResult:
    """Grade one submission; write its autograded notebook, feedback and result file.

    ``uid`` is the unprivileged user the kernel runs as (one per worker, see
    :func:`~rlcourse.grading.sandbox.acquire_uid`); ``None`` keeps the grader's own.
    """
    start = time.monotonic()
    result = StudentResult(
        student=job.student,
        source=job.source,
        notes=list(job.notes),
        submitted_at=job.submitted_at,
        digest=job.digest,
    )
    out, a = job.out, job.assignment
    source = read_notebook(snapshot_path(out, a, "source"))
    release = read_notebook(snapshot_path(out, a, "release"))
    result.max_score = sum(float(c.metadata.nbgrader.get("points", 0)) for c in test_cells(source))
    nb = read_notebook(job.submitted)
    nb, notes = prepare(nb, source, release)
    result.notes.extend(notes)
    uid = uid if job.isolated else None
    scratch = Path(tempfile.mkdtemp(prefix=scratch_prefix(out), dir="/tmp"))
    try:
        scratch.chmod(0o700)
        names = answer_names(source) + student_side_names(source)
        hidden = redacted_package(own_work(source)) if job.isolated else None
        nb, replies, stopped, cpu = execute(
            nb, scratch=scratch, uid=uid, job=job, names=names, package_copy=hidden
        )
    finally:
        shutil.rmtree(scratch, ignore_errors=True)
    nb, resources = StderrNotCounted().preprocess(nb, {})
    nb, _ = LimitOutput().preprocess(nb, {})
    result.cells, notes = score(nb, replies, stopped, job)
    result.notes.extend(notes)
    result.score = sum(c.score for c in result.cells)
    result.graded = True
    dest = autograded_path(out, a, job.student)
    dest.parent.mkdir(parents=True, exist_ok=True)
    nbformat.write(nb, dest)
    result.feedback = write_feedback(nb, result, out, a)
    result.seconds = round(time.monotonic() - start, 2)
    result.kernel_cpu_seconds = round(cpu, 2)
    save_result(result_path(out, a, job.student), result)
    return result


def failed_result(job: Job, reason: str, max_score: float) -> StudentResult:
    """The result of a submission that cannot be run at all (0 points, with the reason)."""
    result = StudentResult(
        student=job.student,
        source=job.source,
        max_score=max_score,
        notes=[*job.notes, reason],
        submitted_at=job.submitted_at,
        digest=job.digest,
    )
    result.feedback = write_plain_feedback(result, job.out, job.assignment)
    save_result(result_path(job.out, job.assignment, job.student), result)
    return result
