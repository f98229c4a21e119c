"""The grading round trip for every exercise (book/architecture.md, "Exercises and grading"):

- the solution scores full marks (hidden tests included), the untouched release scores 0;
- every known-wrong implementation loses points on the test it targets, by an AssertionError
  raised in that test (a case that breaks with a NameError or TypeError proves nothing);
- feedback exists for each student and does not reveal hidden test code;
- exercises/ equals a fresh generation from solutions/.
"""

from __future__ import annotations

import csv
import json

import nbformat
import pytest

from rlcourse.grading.course import assignments
from rlcourse.grading.grade import grade
from rlcourse.grading.release import generate
from tests.conftest import ROOT
from tests.grading_helpers import (
    cell,
    error_name,
    grade_id,
    hidden_lines,
    html_text,
    only_up_to,
    release,
    solution,
    write_submission,
)
from tests.known_wrong import ERRORS, changed, load

ASSIGNMENTS = assignments(ROOT)
KNOWN_WRONG = load()


def test_every_assignment_has_known_wrong_cases() -> None:
    assert ERRORS == {}, f"known-wrong modules that do not load: {ERRORS}"
    assert ASSIGNMENTS, "no assignments found in solutions/"
    for name in ASSIGNMENTS:
        assert len(KNOWN_WRONG.get(name, [])) >= 3, f"{name} needs known-wrong cases"


def test_a_known_wrong_edit_must_apply() -> None:
    """``changed`` refuses an edit whose text is not in the solution (or is there twice)."""
    assignment = ASSIGNMENTS[0]
    answer = next(
        c for c in solution(assignment).cells if c.metadata.get("nbgrader", {}).get("solution")
    )
    gid = grade_id(answer)
    line = answer.source.splitlines()[0]
    assert changed(assignment, gid, (line, line + "  # edited")) != answer.source
    with pytest.raises(ValueError, match="occurs 0 times"):
        changed(assignment, gid, ("text that is not in any solution", ""))


@pytest.mark.parametrize("assignment", ASSIGNMENTS)
def test_known_wrong_cases_are_well_formed(assignment: str) -> None:
    """Every case changes a solution cell and names real test cells; every test cell can fail."""
    nb = solution(assignment)
    tests = {grade_id(c) for c in nb.cells if c.metadata.get("nbgrader", {}).get("grade")}
    targeted = set()
    for case in KNOWN_WRONG.get(assignment, []):
        target = cell(nb, case.cell)
        assert target.metadata.nbgrader.get("solution"), f"{case.name}: {case.cell} is no answer"
        assert case.source.strip() != target.source.strip(), f"{case.name} equals the solution"
        assert case.loses and set(case.loses) <= tests, f"{case.name}: unknown test {case.loses}"
        targeted |= set(case.loses)
    assert targeted == tests, f"test cells no known-wrong case targets: {sorted(tests - targeted)}"


@pytest.mark.parametrize("assignment", ASSIGNMENTS)
def test_release_matches_a_fresh_generation(assignment: str, tmp_path) -> None:
    fresh = generate(ROOT, [assignment], release=tmp_path / "release", state=tmp_path / "state")
    committed = ROOT / "exercises" / assignment / f"{assignment}.ipynb"
    assert json.loads(fresh[0].read_text()) == json.loads(committed.read_text()), (
        f"exercises/{assignment} is stale: run `make exercises` (rlcourse release)"
    )


@pytest.mark.parametrize("assignment", ASSIGNMENTS)
def test_sources_are_clean_and_graded(assignment: str) -> None:
    nb = solution(assignment)
    for c in nb.cells:
        if c.cell_type == "code":
            assert c.outputs == [] and c.execution_count is None, "commit without outputs"
    points = [
        c.metadata.nbgrader.get("points", 0)
        for c in nb.cells
        if c.metadata.get("nbgrader", {}).get("grade")
    ]
    assert 3 <= len(points) <= 6 and all(p > 0 for p in points)
    assert hidden_lines(nb), "every exercise has hidden tests"


@pytest.mark.sandbox
@pytest.mark.slow
@pytest.mark.parametrize("assignment", ASSIGNMENTS)
def test_round_trip(assignment: str, tmp_path) -> None:
    folder = tmp_path / "submissions"
    folder.mkdir()
    files = [
        write_submission(folder, assignment, "solution", solution(assignment)),
        write_submission(folder, assignment, "untouched", release(assignment)),
    ]
    cases = KNOWN_WRONG[assignment]
    for case in cases:
        nb = solution(assignment)
        cell(nb, case.cell).source = case.source
        only_up_to(nb, release(assignment), case.loses)
        files.append(write_submission(folder, assignment, f"wrong-{case.name}", nb))

    out = tmp_path / "grading"
    # A generous cell bound: the integrative tasks train agents, and CI shares two cores
    # between the book build and the grading.
    results, problems = grade(ROOT, assignment, files, out, cell_timeout=90)
    assert problems == []
    by = {r.student: r for r in results}

    best = by["solution"]
    failing = [(c.grade_id, c.message) for c in best.cells if c.score < c.max_score]
    assert best.score == best.max_score > 0, f"the solution lost points: {failing}"
    assert best.notes == [], "a correct solution gets no grading notes"
    assert by["untouched"].score == 0
    assert all(c.message for c in by["untouched"].cells)

    for case in cases:
        got = {c.grade_id: c for c in by[f"wrong-{case.name}"].cells}
        for target in case.loses:
            assert got[target].score < got[target].max_score, (
                f"known-wrong {case.name!r} ({case.why}) kept its points on {target}"
            )
            assert got[target].message, "a lost test says why"
            # The autograded notebook keeps the traceback's exception name; the message
            # ("Name: text") is the fallback if the layout ever changes.
            ran = out / "autograded" / f"wrong-{case.name}" / assignment / f"{assignment}.ipynb"
            if ran.is_file():
                name = error_name(cell(nbformat.read(ran, 4), target))
            else:
                name = got[target].message.split(":", 1)[0].strip()
            assert name == "AssertionError", (
                f"known-wrong {case.name!r} fails {target} with {name}, not with an "
                f"AssertionError of the test: {got[target].message}"
            )

    with (out / "grades.csv").open() as handle:
        rows = list(csv.DictReader(handle))
    assert [r["student"] for r in rows] == sorted(by)
    assert set(rows[0]) == {"student", "assignment", "score", "max_score", "note"}

    secret = hidden_lines(solution(assignment))
    for r in results:
        assert r.feedback is not None and r.feedback.is_file()
        text = html_text(r.feedback)
        assert "BEGIN HIDDEN TESTS" not in text
        leaked = [line for line in secret if line in text]
        assert leaked == [], f"feedback of {r.student} shows hidden test code: {leaked[:2]}"


def test_untouched_release_has_no_solutions() -> None:
    for assignment in ASSIGNMENTS:
        nb = nbformat.read(ROOT / "exercises" / assignment / f"{assignment}.ipynb", 4)
        text = "\n".join(c.source for c in nb.cells)
        assert "BEGIN SOLUTION" not in text and "BEGIN HIDDEN TESTS" not in text
        assert "raise NotImplementedError()" in text
