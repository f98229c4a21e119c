"""The instructor's side of a class: grades that are never stale, a roster, late work, LMS
exports, manual grades and clear errors, on a copy of the course with one exercise."""

from __future__ import annotations

import csv
import json
import shutil
from pathlib import Path

import nbformat
import pytest

from rlcourse.grading.errors import UserError
from rlcourse.grading.grade import grade
from rlcourse.grading.release import release
from tests.conftest import ROOT
from tests.grading_helpers import cell, html_text, needs_bwrap, solution, write_submission

A = "ex01-mdp"
pytestmark = pytest.mark.xdist_group("grading-cli")


@pytest.fixture
def course(tmp_path: Path) -> Path:
    """A course folder holding ex01 only (its own solutions/, exercises/ and config)."""
    root = tmp_path / "course"
    for part in ("solutions", "exercises"):
        shutil.copytree(ROOT / part / A, root / part / A)
    shutil.copy(ROOT / "nbgrader_config.py", root)
    return root


def _source(root: Path) -> Path:
    return root / "solutions" / A / f"{A}.ipynb"


def _csv(path: Path) -> list[dict]:
    with path.open(newline="", encoding="utf-8") as handle:
        return list(csv.DictReader(handle))


def _run(root: Path, files: list[Path], out: Path, **kw) -> tuple[list, list[str]]:
    lines: list[str] = []
    results, problems = grade(root, A, files, out, jobs=1, progress=lines.append, **kw)
    return results, lines + problems


def test_a_changed_test_regrades_everyone_and_no_output_is_stale(course, tmp_path) -> None:
    needs_bwrap()
    subs = tmp_path / "subs"
    subs.mkdir()
    blank_nb = nbformat.read(course / "exercises" / A / f"{A}.ipynb", as_version=4)
    files = [
        write_submission(subs, A, "s1", solution(A)),
        write_submission(subs, A, "s2", solution(A)),
        write_submission(subs, A, "s3", blank_nb),
    ]
    out = tmp_path / "grading"
    _run(course, files, out)
    assert {r["student"]: r["max_score"] for r in _csv(out / "grades.csv")} == dict.fromkeys(
        ("s1", "s2", "s3"), "10"
    )

    # The instructor gives one test a point more and adds a hidden check the solution meets.
    nb = nbformat.read(_source(course), as_version=4)
    test = cell(nb, "test_discounted_return")
    test.metadata.nbgrader["points"] = 3
    test.source = test.source.replace(
        "### END HIDDEN TESTS",
        "check_close(discounted_return([1.0], 0.5), 1.0, what='one reward')\n### END HIDDEN TESTS",
    )
    nbformat.write(nb, _source(course))
    with pytest.raises(UserError, match=f"rlcourse release {A}"):
        _run(course, files[:1], out)  # exercises/ is now stale: refused, with the command
    release(course, [A])

    # Grading one student regrades the others from their kept files, and says why.
    results, lines = _run(course, files[:1], out)
    said = "\n".join(lines)
    assert "test_discounted_return: 2 -> 3 points" in said
    assert "grading them again too" in said and "s2, s3" in said
    rows = {r["student"]: r for r in _csv(out / "grades.csv")}
    assert {s: (r["score"], r["max_score"]) for s, r in rows.items()} == {
        "s1": ("11", "11"),
        "s2": ("11", "11"),
        "s3": ("0", "11"),
    }
    per_q = {r["student"]: r for r in _csv(out / f"grades-questions-{A}.csv")}
    assert per_q["s2"]["max_score"] == "11"
    summary = html_text(out / f"summary-{A}.html")
    assert "test_discounted_return (3 points)" in summary
    for student in ("s1", "s2"):
        result = json.loads((out / "results" / A / f"{student}.json").read_text())
        assert result["max_score"] == 11 and result["score"] == 11
        page = html_text(out / "feedback" / student / A / f"{A}.html")
        assert "11 / 11" in page or "11/11" in page or "Score: 11" in page, page[:400]
    from nbgrader.api import Gradebook

    with Gradebook(f"sqlite:///{out / 'gradebook.db'}") as gb:
        scores = {s.student.id: s.max_score for s in gb.find_assignment(A).submissions}
        assert scores == dict.fromkeys(("s1", "s2", "s3"), 11.0)

    # Nothing is left to do: a second run grades nothing and changes nothing.
    before = (out / "grades.csv").read_bytes()
    _, lines = _run(course, files[:1], out)
    assert "nothing new to grade" in "\n".join(lines)
    assert (out / "grades.csv").read_bytes() == before
