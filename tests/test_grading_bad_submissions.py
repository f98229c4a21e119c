"""One bad submission never stops a grading run or loses another student's grade.

Each kind of damage a real class produces is graded in one batch beside good submissions:
the bad one costs that student points with a reason (in the summary and the feedback), the
good ones keep full marks.
"""

from __future__ import annotations

import copy
import csv
import warnings

import nbformat
import pytest

from rlcourse.grading.grade import grade
from tests.conftest import ROOT
from tests.grading_helpers import cell, html_text, release, solution, write_submission

pytestmark = [pytest.mark.sandbox, pytest.mark.slow]

A = "ex01-mdp"


def _damaged() -> dict[str, object]:
    """student -> notebook (or raw text for a broken file)."""
    subs: dict[str, object] = {"alice": solution(A), "bob": release(A)}

    loop = solution(A)
    cell(
        loop, "epsilon_soft_policy"
    ).source = (
        "def epsilon_soft_policy(actions, n_actions, epsilon):\n    while True:\n        pass\n"
    )
    subs["dave"] = loop

    dies = solution(A)
    cell(dies, "mc_value_estimate").source += "\nimport os\nos._exit(1)\n"
    subs["erin"] = dies

    deleted = solution(A)
    deleted.cells.remove(cell(deleted, "test_recycling_robot"))
    subs["frank"] = deleted

    split = solution(A)
    i = split.cells.index(cell(split, "recycling_robot"))
    body = split.cells[i].source
    head, tail = body.split("    R[LOW, SEARCH]", 1)
    first = copy.deepcopy(split.cells[i])
    first.source = head.rstrip() + "\n"
    second = copy.deepcopy(split.cells[i])
    second.source = body  # the student re-pasted the whole function below the stub
    second["id"] = "split-copy"
    split.cells[i : i + 1] = [first, second]
    j = split.cells.index(cell(split, "test_discounted_return"))
    pasted = copy.deepcopy(split.cells[j])
    pasted["id"] = "pasted-copy"
    split.cells.insert(j + 1, pasted)
    subs["grace"] = split

    warns = solution(A)
    c = cell(warns, "discounted_return")
    c.source = "import warnings\n" + c.source.replace(
        "    rewards = np.asarray", '    warnings.warn("a warning")\n    rewards = np.asarray'
    )
    subs["heidi"] = warns

    stubborn = solution(A)
    cell(stubborn, "epsilon_soft_policy").source = (
        "def epsilon_soft_policy(actions, n_actions, epsilon):\n"
        "    while True:  # swallows every interrupt the grader sends\n"
        "        try:\n            while True:\n                pass\n"
        "        except KeyboardInterrupt:\n            continue\n"
    )
    subs["ivan"] = stubborn

    subs["judy"] = solution(A)  # its metadata claims another assignment; its cells are ex01's
    subs["kate"] = nbformat.read(ROOT / "solutions" / "ex02-dp" / "ex02-dp.ipynb", 4)
    subs["carol"] = "this is not a notebook {"
    return subs


@pytest.fixture(scope="module")
def graded(tmp_path_factory):
    folder = tmp_path_factory.mktemp("subs")
    files = []
    for student, nb in _damaged().items():
        if isinstance(nb, str):
            path = folder / f"{A}--{student}.ipynb"
            path.write_text(nb)
        else:
            claims = "ex99-other" if student == "judy" else None
            path = write_submission(folder, A, student, nb, claims=claims)
        files.append(path)
    # kate's file holds another exercise and names alice in its metadata (misfiled, or on
    # purpose): it is kate's file, graded 0 as the wrong exercise; alice's grade is untouched.
    kate = folder / f"{A}--kate.ipynb"
    nb = nbformat.read(kate, 4)
    nb.metadata["rlcourse"] = {"assignment": "ex02-dp", "student": "alice"}
    nbformat.write(nb, kate)
    # Two files for liam: the newer one (by the time inside it) is graded, wherever it is given.
    for name, nb, stamp in [
        ("new", solution(A), "2026-01-02T10:00:00+00:00"),
        ("old", release(A), "2026-01-01T10:00:00+00:00"),
    ]:
        (folder / name).mkdir()
        path = write_submission(folder / name, A, "liam", nb)
        nb = nbformat.read(path, 4)
        nb.metadata["rlcourse"]["submitted_at"] = stamp
        nbformat.write(nb, path)
        files.append(path)
    out = tmp_path_factory.mktemp("grading")
    before = list(warnings.filters)
    results, problems = grade(ROOT, A, files, out, cell_timeout=30, notebook_timeout=120)
    return {r.student: r for r in results}, problems, out, (before, list(warnings.filters))


def test_every_student_gets_a_row(graded) -> None:
    by, problems, out, _ = graded
    assert problems == []
    with (out / "grades.csv").open() as handle:
        rows = {r["student"]: r for r in csv.DictReader(handle)}
    assert set(rows) == set(_damaged()) | {"liam"}
    assert rows["alice"]["score"] == rows["alice"]["max_score"] == "10"
    assert rows["kate"]["score"] == "0"


@pytest.mark.parametrize(
    ("student", "score", "reason"),
    [
        ("alice", 10, None),
        ("bob", 0, None),
        ("carol", 0, "not a notebook"),
        ("dave", 8, "timed out"),
        # The kernel dies in the last answer cell: the three tests that ran before keep
        # their points (nbgrader itself would drop the whole notebook).
        ("erin", 7, "kernel died"),
        ("frank", 10, "was missing and was restored"),
        ("grace", 10, "appeared 2 times"),
        ("heidi", 10, "wrote to stderr"),
        ("judy", 10, "'ex99-other'"),
        ("kate", 0, "holds a notebook of 'ex02-dp'"),
        ("liam", 10, "the newest"),
    ],
)
def test_each_damage_is_graded_with_its_reason(graded, student, score, reason) -> None:
    by, *_ = graded
    result = by[student]
    assert result.score == score, (result.score, result.notes, result.cells)
    assert result.max_score == 10
    if reason is None:
        assert result.notes == []
    else:
        assert any(reason in note for note in result.notes), result.notes
        assert reason.split("'")[0] in html_text(result.feedback) or reason in html_text(
            result.feedback
        )


def test_kernel_that_ignores_interrupts_is_bounded(graded) -> None:
    by, *_ = graded
    ivan = by["ivan"]
    assert ivan.score < ivan.max_score
    assert ivan.notes, "the reason is shown"


def test_good_feedback_has_scores_and_no_notes(graded) -> None:
    by, *_ = graded
    text = html_text(by["alice"].feedback)
    assert "Notes from the grader" not in text
    assert "test_discounted_return" in text or "discounted_return" in text
    page = by["alice"].feedback.read_text()
    assert ">Test cell</a>" not in page, "the index names each question"
    assert "1. The discounted return: test_discounted_return" in text
    assert 'src="http' not in page and 'href="http' not in page, "nothing loads from a CDN"
    assert "white-space: pre-wrap" in page, "long error lines wrap"


def test_grade_leaves_the_warning_filters_alone(graded) -> None:
    *_, filters = graded
    before, after = filters
    assert before == after
