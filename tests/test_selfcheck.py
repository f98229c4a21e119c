"""``rlcourse check``'s pieces: the short traceback of an error in the student's code, and
the scoring of a notebook whose kernel died."""

from __future__ import annotations

import nbformat
from nbformat.notebooknode import NotebookNode

from rlcourse.grading.selfcheck import raised_in_student_code, run_check, short_traceback
from tests.grading_helpers import cell, solution

A = "ex01-mdp"

# What IPython 9 sends for `f(np.ones(2))` run in cell In[2], f defined in In[1] and failing
# inside numpy (the numpy frame is made up: the shape of one is what matters).
COLOURED = [
    "\x1b[31m---------------------------------------------------------------------------\x1b[39m",
    "\x1b[31mValueError\x1b[39m                                Traceback (most recent call last)",
    "\x1b[36mCell\x1b[39m\x1b[36m \x1b[39m\x1b[32mIn[2]\x1b[39m\x1b[32m, line 3\x1b[39m\n"
    "\x1b[32m      1\x1b[39m \x1b[38;5;28;01mdef\x1b[39;00m check(v):\n"
    "\x1b[32m----> \x1b[39m\x1b[32m3\x1b[39m r = f(np.ones(\x1b[32m2\x1b[39m))\n",
    "\x1b[36mCell\x1b[39m\x1b[36m \x1b[39m\x1b[32mIn[1]\x1b[39m\x1b[32m, line 4\x1b[39m, in "
    "\x1b[36mf\x1b[39m\x1b[34m(x)\x1b[39m\n"
    "\x1b[32m      3\x1b[39m     y = np.ones(\x1b[32m3\x1b[39m)\n"
    "\x1b[32m----> \x1b[39m\x1b[32m4\x1b[39m     \x1b[38;5;28;01mreturn\x1b[39;00m "
    "np.add(x, y)\n",
    "File \x1b[32m/venv/numpy/_core/add.py:12\x1b[39m, in \x1b[36madd\x1b[39m\x1b[34m(a, b)"
    "\x1b[39m\n\x1b[32m---> 12\x1b[39m     \x1b[38;5;28;01mraise\x1b[39;00m ValueError(msg)\n",
    "\x1b[31mValueError\x1b[39m: operands could not be broadcast together with shapes (2,) (3,) ",
]


def _failed(traceback: list[str], ename: str = "ValueError", count: int = 2) -> NotebookNode:
    out = nbformat.v4.new_output("error", ename=ename, evalue="...", traceback=traceback)
    return nbformat.v4.new_code_cell("r = f(np.ones(2))", outputs=[out], execution_count=count)


def test_short_traceback_keeps_the_students_cells_without_colours() -> None:
    failed = _failed(COLOURED)
    assert short_traceback(failed).splitlines() == [
        "Cell In[2], line 3",
        "    r = f(np.ones(2))",
        "Cell In[1], line 4, in f",
        "    return np.add(x, y)",
    ]
    named = short_traceback(failed, {1: "answer cell 'f'", 2: "test cell 'test_f'"}, limit=1)
    assert named == "answer cell 'f', line 4, in f\n    return np.add(x, y)"
    assert max(len(ln) for ln in short_traceback(failed, width=20).splitlines()) == 20
    assert raised_in_student_code(failed)


def test_a_checks_verdict_is_not_an_error_in_the_students_code() -> None:
    verdict = [
        "\x1b[31mAssertionError\x1b[39m     Traceback (most recent call last)",
        "Cell \x1b[32mIn[4], line 2\x1b[39m\n\x1b[32m----> 2\x1b[39m check_close(G, 2.71)\n",
        "File \x1b[32m/rlcourse/grading/checks.py:80\x1b[39m, in check_close(...)\n",
        "\x1b[31mAssertionError\x1b[39m: expected 2.71, got 3",
    ]
    assert not raised_in_student_code(_failed(verdict, "AssertionError", count=4))
    own_assert = [COLOURED[0], COLOURED[2], COLOURED[3], "AssertionError: mine"]
    assert raised_in_student_code(_failed(own_assert, "AssertionError"))
    assert short_traceback(_failed(["ValueError: no frames at all"])) == ""


def test_a_test_that_never_finished_scores_zero(tmp_path) -> None:
    nb = solution(A)
    answer = cell(nb, "mc_value_estimate")
    answer.source = "import os\nos._exit(1)\n" + answer.source  # the kernel dies here
    # Saved outputs of a passing run must not count: this run is the one that is scored.
    cell(nb, "test_mc_value_estimate").outputs = [
        nbformat.v4.new_output("stream", name="stdout", text="ok\n")
    ]
    path = tmp_path / f"{A}.ipynb"
    nbformat.write(nb, path)
    _, results, notes = run_check(path)
    scores = {r.grade_id: (r.score, r.max_score) for r in results}
    assert scores == {
        "test_discounted_return": (2, 2),
        "test_recycling_robot": (3, 3),
        "test_epsilon_soft_policy": (2, 2),
        "test_mc_value_estimate": (0, 3),
    }, (results, notes)
    assert any("stopped running" in n for n in notes), notes
