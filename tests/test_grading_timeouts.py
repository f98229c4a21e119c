"""A cell whose code never returns costs its time limit once, on every run (issue 17).

Each looping submission is graded several times in one batch with a short limit. The cost of
the looping cell is read from the times the grader recorded in the autograded notebook: when
it gave up on the cell (its reply) and when the cell had stopped (the kernel idle again).

A cell is stopped after its limit of the notebook's own time: the time it waited for a CPU
is given back, so the clock alone says little about a busy loop on a loaded machine, and a
busy loop is checked on the CPU time both kernels used. A loop blocked in a C call
(``time.sleep``) never waits for a CPU: its clock is its own time, and it is checked on the
clock. It is the one that swallows the interrupt, so the grace it is given is on the clock too.
"""

from __future__ import annotations

from datetime import datetime
from pathlib import Path

import nbformat
import pytest
from nbformat.notebooknode import NotebookNode

from rlcourse.grading.autograde import autograded_path
from rlcourse.grading.evidence import STOP_GRACE
from rlcourse.grading.grade import grade
from tests.conftest import ROOT
from tests.grading_helpers import cell, needs_bwrap, solution, write_submission

A = "ex01-mdp"
# One grading run at a time on this worker: the limits are checked against the clock.
pytestmark = [pytest.mark.xdist_group("grading-cli"), pytest.mark.sandbox, pytest.mark.slow]
LIMIT = 3
RUNS = 3
#: Kernel start-up and the three fast questions: CPU seconds of a notebook besides its loop.
CPU_BESIDES = 3.5
#: Clock seconds an interrupted cell may take to end besides any grace (messages, tracebacks).
ENDING = 2.5

BODY = "    ### BEGIN SOLUTION\n"
STUBBORN = (
    "    import time\n"
    "    while True:  # swallows every interrupt the grader sends\n"
    "        try:\n"
    "            time.sleep(10**6)\n"
    "        except KeyboardInterrupt:\n"
    "            pass\n"
)
#: variant -> (where the loop is, its code, the cell that loops, which clock checks it)
VARIANTS = {
    "busy": ("call", "    while True:\n        pass\n", "test_recycling_robot", "cpu"),
    "stubborn": ("call", STUBBORN, "test_recycling_robot", "clock"),
    "cell": ("cell", "\nwhile True:\n    pass\n", "recycling_robot", "cpu"),
}
STUDENTS = [f"{variant}{run}" for variant in VARIANTS for run in range(1, RUNS + 1)]


def _looping(variant: str) -> NotebookNode:
    """The solution, with ``recycling_robot`` (the second of four questions) looping: when a
    test calls it, or in its answer cell itself."""
    where, code, _, _ = VARIANTS[variant]
    nb = solution(A)
    answer = cell(nb, "recycling_robot")
    if where == "call":
        answer.source = answer.source.replace(BODY, BODY + code, 1)
    else:
        answer.source += code
    return nb


@pytest.fixture(scope="module")
def graded(tmp_path_factory):
    needs_bwrap()
    folder = tmp_path_factory.mktemp("subs")
    files = [
        write_submission(folder, A, student, _looping(student.rstrip("0123456789")))
        for student in STUDENTS
    ]
    out = tmp_path_factory.mktemp("grading")
    results, problems = grade(
        ROOT, A, files, out, cell_timeout=LIMIT, notebook_timeout=120, jobs=2
    )
    assert problems == []
    return {r.student: r for r in results}, out


def _times(out: Path, student: str, grade_id: str) -> tuple[float, float]:
    """Seconds from the start of cell ``grade_id`` to the grader's giving up on it, and from
    then to its end."""
    nb = nbformat.read(autograded_path(out, A, student), as_version=4)
    t = {k: datetime.fromisoformat(v) for k, v in cell(nb, grade_id).metadata.execution.items()}
    start, given_up, idle = (
        t["iopub.execute_input"],
        t["shell.execute_reply"],
        t["iopub.status.idle"],
    )
    return (given_up - start).total_seconds(), (idle - given_up).total_seconds()


def _case(graded, student: str):  # noqa: ANN001, ANN202 -- the fixture's value
    """The student's result, the grading folder, the variant and its description."""
    by, out = graded
    variant = student.rstrip("0123456789")
    return by[student], out, variant, VARIANTS[variant]


@pytest.mark.parametrize("student", STUDENTS)
def test_a_loop_costs_its_limit_once(graded, student) -> None:
    result, out, variant, (_, _, looping, checked_by) = _case(graded, student)
    grace = STOP_GRACE if variant == "stubborn" else 0.0
    until, ending = _times(out, student, looping)
    # (the cell's start is the kernel's, a little after the grader started its clock)
    assert until >= LIMIT - 0.5, f"stopped before its limit: {until:.1f} s"
    assert ending < grace + ENDING, f"{ending:.1f} s to stop after the limit"
    if checked_by == "clock":
        assert until < LIMIT + 1, f"given up on after {until:.1f} s, not {LIMIT} s"
    else:
        cpu = result.kernel_cpu_seconds
        assert cpu < LIMIT + grace + CPU_BESIDES, f"{cpu:.1f} s of CPU for a {LIMIT} s limit"


@pytest.mark.parametrize("student", STUDENTS)
def test_the_time_out_is_named_and_the_rest_is_graded(graded, student) -> None:
    result, out, variant, (where, _, looping, _) = _case(graded, student)
    kind = "test cell" if where == "call" else "answer cell"
    note = f"{kind} {looping!r} timed out after at most {LIMIT} s"
    assert note in result.notes, result.notes
    scores = {c.grade_id: c.score for c in result.cells}
    assert scores["test_discounted_return"] == 2
    assert scores["test_recycling_robot"] == 0
    later = ("test_epsilon_soft_policy", "test_mc_value_estimate")
    if variant != "stubborn":
        assert [scores[g] for g in later] == [2, 3], result.cells
        return
    # Code that ignores the interrupt is given up on after the grace: the later questions
    # fail at once, saying why.
    assert [scores[g] for g in later] == [0, 0]
    for c in result.cells:
        if c.grade_id in later:
            assert "did not stop when interrupted" in c.message, c.message
    nb = nbformat.read(autograded_path(out, A, student), as_version=4)
    for grade_id in later:
        meta = cell(nb, grade_id).metadata.execution
        took = datetime.fromisoformat(meta["iopub.status.idle"]) - datetime.fromisoformat(
            meta["iopub.execute_input"]
        )
        assert took.total_seconds() < 1, f"{grade_id} took {took.total_seconds():.1f} s"
