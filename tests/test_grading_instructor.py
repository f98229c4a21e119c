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
pytestmark = [pytest.mark.xdist_group("grading-cli"), pytest.mark.sandbox]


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


def test_roster_late_policy_and_lms_exports(course, tmp_path) -> None:
    needs_bwrap()
    subs = tmp_path / "lms"
    subs.mkdir()
    good = solution(A)
    # As an LMS hands files back: its own prefix, a second download, an e-mail login.
    canvas = write_submission(subs, A, "s01", good).rename(
        subs / f"smithjohn_12345_67890_{A}--s01.ipynb"
    )
    copy = write_submission(subs, A, "s03", good).rename(subs / f"{A}--s03 (1).ipynb")
    mail = write_submission(subs, A, "ann@uni.edu", good)
    typo = write_submission(subs, A, "s0x", good)
    for path, stamp in (
        (canvas, "2026-03-01T10:00:00+00:00"),
        (copy, "2026-03-03T12:00:00+00:00"),  # 1 day 12 h 1 min after the due time
        (mail, "2026-03-01T09:00:00+00:00"),
        (typo, "2026-03-01T09:00:00+00:00"),
    ):
        nb = nbformat.read(path, as_version=4)
        nb.metadata["rlcourse"]["submitted_at"] = stamp
        nbformat.write(nb, path)
    roster = tmp_path / "roster.csv"
    roster.write_text(
        "id,name,email\n"
        "s01,John Smith,john@uni.edu\ns02,Mary Major,mary@uni.edu\n"
        "s03,Li Wei,li@uni.edu\nann@uni.edu,Ann Lee,ann@uni.edu\n",
        encoding="utf-8",
    )
    out = tmp_path / "grading"
    with pytest.raises(UserError, match="ISO 8601"):
        _run(course, [subs], out, due="03/01/2026")
    _, lines = _run(
        course, [subs], out, due="2026-03-01T23:59+00:00", late_penalty=10, roster=roster
    )
    said = "\n".join(lines)
    assert "'s0x' is not on the roster (did you mean 's0" in said
    rows = {r["student"]: r for r in _csv(out / "grades.csv")}
    assert set(rows) == {"s01", "s02", "s03", "ann@uni.edu"}
    assert (rows["s02"]["score"], rows["s02"]["note"]) == ("0", "no submission")
    assert (rows["s01"]["score"], rows["ann@uni.edu"]["score"]) == ("10", "10")
    assert rows["s03"]["score"] == "8" and "2 points off" in rows["s03"]["note"]  # 2 days x 10%

    def late_columns() -> dict:
        q = {r["student"]: r for r in _csv(out / f"grades-questions-{A}.csv")}
        return {s: (q[s]["late"], q[s]["late_by"], q[s]["late_penalty"]) for s in q}

    assert late_columns()["s03"] == ("yes", "1 day 12 h", "2")
    assert late_columns()["s01"] == ("no", "", "0")
    header = next(iter(_csv(out / f"grades-questions-{A}.csv")))
    assert any(h.endswith("(test_discounted_return)") and len(h) > 25 for h in header)
    page = html_text(out / "feedback" / "s03" / A / f"{A}.html")
    assert "Late by 1 day 12 h" in page and "2 points off" in page

    # A re-run with no options keeps the due date, the penalty and the roster.
    out_csv = (out / "grades.csv").read_text()
    _, lines = _run(course, [subs], out)
    assert "due 2026-03-01 23:59:00+00:00; 10% of the maximum" in "\n".join(lines)
    assert (out / "grades.csv").read_text() == out_csv
    # A new policy applies to everyone at once, without grading again.
    _, lines = _run(course, [subs], out, late_penalty=0)
    assert "graded" not in " ".join(ln for ln in lines if ln.startswith("graded "))
    rows = {r["student"]: r for r in _csv(out / "grades.csv")}
    assert rows["s03"]["score"] == "10"
    assert "Late by 1 day 12 h" in html_text(out / "feedback" / "s03" / A / f"{A}.html")

    canvas_rows = list(csv.reader((out / "grades-canvas.csv").open(encoding="utf-8")))
    assert canvas_rows[0][:5] == ["Student", "ID", "SIS User ID", "SIS Login ID", "Section"]
    assert canvas_rows[0][5] == f"{A} (10)" and canvas_rows[1][0] == "Points Possible"
    by_login = {r[3]: r for r in canvas_rows[2:]}
    assert by_login["s02"][5] == "0" and by_login["s01"][0] == "Smith John"
    moodle = _csv(out / "grades-moodle.csv")
    assert {r["Email address"]: r[A] for r in moodle} == {
        "john@uni.edu": "10",
        "mary@uni.edu": "0",
        "li@uni.edu": "10",
        "ann@uni.edu": "10",
    }


def _cli(*args: str, cwd: Path) -> tuple[int, str]:
    import subprocess

    from tests.conftest import BIN, tool_env

    proc = subprocess.run(
        [str(BIN / "rlcourse"), *args], cwd=cwd, env=tool_env(), capture_output=True, text=True
    )
    assert "Traceback" not in proc.stdout + proc.stderr, proc.stderr
    return proc.returncode, proc.stderr


@pytest.mark.parametrize(
    ("args", "said"),
    [
        (["grade", A, "nope.ipynb"], "no such file or folder: nope.ipynb"),
        (["grade", A, "empty"], f"no {A} submissions in empty"),
        (["grade", A, "subs", "--out", "afile"], "is a file, not a folder"),
        (["grade", A, "subs", "--jobs", "0"], "0 is not at least 1"),
        (["grade", A, "subs", "--jobs", "-3"], "-3 is not at least 1"),
        (["grade", A, "subs", "--due", "03/01/2026"], "not an ISO 8601 date"),
        (["grade", A, "subs", "--late-penalty", "150", "--due", "2026-03-01"], "percentage"),
        (["grade", A, "subs", "--roster", "nope.csv"], "--roster nope.csv"),
        (["grade", A, "subs", "--course", "empty"], "not a course folder"),
    ],
)
def test_bad_instructor_input_is_one_clear_line(course, args, said) -> None:
    (course / "empty").mkdir()
    (course / "subs").mkdir()
    write_submission(course / "subs", A, "s1", solution(A))
    (course / "afile").write_text("")
    rc, err = _cli(*args, cwd=course)
    errors = [ln for ln in err.splitlines() if ln.startswith("rlcourse: error: ")]
    assert rc == 2 and len(errors) == 1 and said in errors[0], err


def test_outside_a_course_writing_commands_refuse_and_every_command_names_its_course(
    course, tmp_path
) -> None:
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    for args in (["release", A], ["grade", A, str(course)]):
        rc, err = _cli(*args, cwd=elsewhere)
        assert rc == 2 and "is not inside a course folder" in err and "--course" in err, err
    rc, err = _cli("release", A, "--course", str(course), cwd=elsewhere)
    assert rc == 0 and f"course: {course}" in err, err


def test_a_second_grade_on_the_same_folder_is_refused(course, tmp_path) -> None:
    import fcntl

    out = tmp_path / "grading"
    out.mkdir()
    (course / "subs").mkdir()
    write_submission(course / "subs", A, "s1", solution(A))
    with (out / ".grading.lock").open("a+") as held:
        fcntl.flock(held, fcntl.LOCK_EX | fcntl.LOCK_NB)
        held.write("`rlcourse grade` (pid 1, started 10:00:00)")
        held.flush()
        rc, err = _cli("grade", A, "subs", "--out", str(out), cwd=course)
    assert rc == 2 and "is being graded into by `rlcourse grade` (pid 1" in err, err


def test_manual_scores_and_comments_reach_every_output_and_survive_a_regrade(
    course, tmp_path
) -> None:
    needs_bwrap()
    from nbgrader.api import Gradebook

    subs = tmp_path / "subs"
    subs.mkdir()
    files = [write_submission(subs, A, s, solution(A)) for s in ("s1", "s2")]
    out = tmp_path / "grading"
    _run(course, files, out)
    # What an instructor does in nbgrader's formgrader, through its API.
    with Gradebook(f"sqlite:///{out / 'gradebook.db'}") as gb:
        gb.find_grade("test_recycling_robot", A, A, "s1").manual_score = 1.0
        gb.find_comment("recycling_robot", A, A, "s1").manual_comment = "see me"
        gb.db.commit()
    results, _ = _run(course, files, out)
    s1 = next(r for r in results if r.student == "s1")
    assert s1.score == 8 and any("1/3 given by the instructor" in n for n in s1.notes)
    assert {r["student"]: r["score"] for r in _csv(out / "grades.csv")} == {"s1": "8", "s2": "10"}
    summary = html_text(out / f"summary-{A}.html")
    assert "instructor's comment on recycling_robot: see me" in summary
    page = html_text(out / "feedback" / "s1" / A / f"{A}.html")
    assert "test_recycling_robot: 1/3 given by the instructor" in page and "see me" in page

    rc, err = _cli("grade", A, "--student", "s1", "--out", str(out), cwd=course)
    assert rc == 0 and "[1/1] s1" in err, err
    assert {r["student"]: r["score"] for r in _csv(out / "grades.csv")} == {"s1": "8", "s2": "10"}
    assert "see me" in html_text(out / "feedback" / "s1" / A / f"{A}.html")


def test_a_failed_first_cell_of_the_grader_is_graded_again(monkeypatch, tmp_path) -> None:
    # The grader's first cell (its connection to the student's kernel) runs before any student
    # code: when it fails (a loaded machine once made it time out), the student is graded again.
    needs_bwrap()
    import tempfile

    from rlcourse.grading import autograde as ag
    from rlcourse.grading.notebooks import read_notebook
    from rlcourse.grading.own_work import own_work, redacted_package
    from rlcourse.grading.sandbox import acquire_uid

    made = []
    real = ag.split

    def failing_once(nb, names, **kw):  # noqa: ANN001, ANN202 -- split's own
        trusted, student, originals = real(nb, names, **kw)
        made.append(1)
        if len(made) == 1:
            trusted.cells[0].source = "raise TimeoutError('no answer')\n" + trusted.cells[0].source
        return trusted, student, originals

    monkeypatch.setattr(ag, "split", failing_once)
    source = read_notebook(ROOT / "solutions" / A / f"{A}.ipynb")
    path = write_submission(tmp_path, A, "s1", solution(A))
    nb, _ = ag.prepare(
        read_notebook(path), source, read_notebook(ROOT / "exercises" / A / f"{A}.ipynb")
    )
    job = ag.Job(
        root=ROOT,
        out=tmp_path,
        assignment=A,
        student="s1",
        submitted=path,
        source=path,
        submitted_at="",
        notes=(),
        cell_timeout=30,
        notebook_timeout=180,
        isolated=True,
        digest="",
    )
    try:
        nb, replies, stopped, _ = ag.execute(
            nb,
            scratch=Path(tempfile.mkdtemp(dir="/tmp")),
            uid=acquire_uid(),
            job=job,
            names=ag.answer_names(source) + ag.student_side_names(source),
            package_copy=redacted_package(own_work(source)),
        )
    finally:
        ag.POOL.retire()
    cells, _ = ag.score(nb, replies, stopped, job)
    assert len(made) == 2 and stopped == ""
    assert sum(c.score for c in cells) == 10
