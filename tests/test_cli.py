"""The ``rlcourse`` command: clear one-line errors for bad input, never a traceback."""

from __future__ import annotations

import json
import subprocess
import time
from pathlib import Path

import nbformat
import pytest

from tests.conftest import BIN, ROOT, tool_env
from tests.grading_helpers import release, solution

A = "ex01-mdp"


def run(
    *args: str, cwd: Path = ROOT, env: dict[str, str] | None = None
) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [str(BIN / "rlcourse"), *args],
        cwd=cwd,
        env=env or tool_env(),
        capture_output=True,
        text=True,
    )


def assert_one_line_error(proc: subprocess.CompletedProcess[str], *fragments: str) -> None:
    assert proc.returncode == 2, (proc.returncode, proc.stdout, proc.stderr)
    # Every command first names the course folder (and grade its grading folder) it acts on.
    said = ("course: ", "grading into: ")
    lines = [ln for ln in proc.stderr.splitlines() if ln.strip() and not ln.startswith(said)]
    assert len(lines) == 1, proc.stderr
    assert lines[0].startswith("rlcourse: error: ")
    assert "Traceback" not in proc.stderr + proc.stdout
    for fragment in fragments:
        assert fragment in lines[0], lines[0]


@pytest.fixture(scope="module")
def files(tmp_path_factory) -> dict[str, Path]:
    d = tmp_path_factory.mktemp("cli")
    paths = {
        "missing": d / "nope.ipynb",
        "text": d / "essay.txt",
        "badjson": d / "broken.ipynb",
        "nocells": d / "object.ipynb",
        "plain": d / "plain.ipynb",
        "solution": d / f"{A}.ipynb",
        "release": d / "untouched" / f"{A}.ipynb",
    }
    paths["text"].write_text("Dear grader, ...\n")
    paths["badjson"].write_text('{"cells": [')
    paths["nocells"].write_text(json.dumps({"hello": 1}))
    nbformat.write(
        nbformat.v4.new_notebook(cells=[nbformat.v4.new_code_cell("1")]), paths["plain"]
    )
    nbformat.write(solution(A), paths["solution"])
    paths["release"].parent.mkdir()
    nbformat.write(release(A), paths["release"])
    return paths


def test_no_command_and_unknown_command() -> None:
    assert_one_line_error(run(), "choose a command")
    assert_one_line_error(run("frobnicate"), "invalid choice")


@pytest.mark.parametrize(
    ("which", "fragment"),
    [
        ("missing", "no such file"),
        ("text", "not a notebook"),
        ("badjson", "valid JSON"),
        ("nocells", "not a Jupyter notebook"),
        ("plain", "not an rlcourse exercise"),
    ],
)
def test_check_and_submit_reject_bad_files(files, which, fragment) -> None:
    assert_one_line_error(run("check", str(files[which])), fragment)
    assert_one_line_error(run("submit", str(files[which]), "--student", "s1"), fragment)


def test_submit_needs_a_valid_student_id(files, tmp_path) -> None:
    assert_one_line_error(run("submit", str(files["solution"])), "student id is needed")
    assert_one_line_error(
        run("submit", str(files["solution"]), "--student", "../x"), "is not valid"
    )
    proc = run("submit", str(files["solution"]), "--student", "s-042", "--out", str(tmp_path))
    assert proc.returncode == 0, proc.stderr
    path = Path(proc.stdout.strip())
    assert path == tmp_path / f"{A}--s-042.ipynb"
    meta = nbformat.read(path, 4).metadata["rlcourse"]
    assert meta["assignment"] == A and meta["student"] == "s-042" and meta["submitted_at"]


def test_check_reports_a_points_table(files) -> None:
    good = run("check", str(files["solution"]))
    assert good.returncode == 0, good.stdout + good.stderr
    assert "test_discounted_return" in good.stdout and "2/2" in good.stdout
    assert "total: 10/10" in good.stdout
    bad = run("check", str(files["release"]))
    assert bad.returncode == 1
    assert "0/2" in bad.stdout and "NotImplementedError" in bad.stdout
    assert "Traceback" not in bad.stdout + bad.stderr


def test_grade_rejects_unknown_assignment_and_no_files(files, tmp_path) -> None:
    assert_one_line_error(
        run("grade", "ex99-nothing", str(files["solution"]), "--out", str(tmp_path)),
        "unknown assignment",
    )
    assert_one_line_error(run("grade", A, "--out", str(tmp_path)), "no submissions")


@pytest.mark.sandbox
def test_grade_reports_unattributable_files_and_grades_the_rest(files, tmp_path) -> None:
    sub = run("submit", str(files["solution"]), "--student", "ok1", "--out", str(tmp_path))
    assert sub.returncode == 0
    out = tmp_path / "grading"
    proc = run("grade", A, sub.stdout.strip(), str(files["text"]), "--out", str(out))
    assert proc.returncode == 1, "a file that belongs to nobody is reported"
    assert "not graded:" in proc.stderr and "no student id" in proc.stderr
    assert "Traceback" not in proc.stderr + proc.stdout
    assert "ok1" in proc.stdout and "10/10" in proc.stdout
    assert (out / "grades.csv").read_text().splitlines() == [
        "student,assignment,score,max_score,note",
        f"ok1,{A},10,10,",
    ]
    assert (out / "feedback" / "ok1" / A / f"{A}.html").is_file()


def _nb_with(tmp_path: Path, name: str, edit) -> Path:  # noqa: ANN001 -- a function of a notebook
    nb = solution(A)
    edit(nb)
    path = tmp_path / name / f"{A}.ipynb"
    path.parent.mkdir()
    nbformat.write(nb, path)
    return path


def _source(nb, gid: str):  # noqa: ANN001, ANN202
    return next(c for c in nb.cells if c.metadata.get("nbgrader", {}).get("grade_id") == gid)


def test_check_shows_the_whole_message_wrapped(tmp_path) -> None:
    def wrong(nb) -> None:  # noqa: ANN001
        _source(nb, "epsilon_soft_policy").source = (
            "import numpy as np\n\ndef epsilon_soft_policy(actions, n_actions, epsilon):\n"
            "    return np.full((len(actions), n_actions), 1.0 / n_actions)\n"
        )

    proc = run("check", str(_nb_with(tmp_path, "wrong", wrong)))
    assert proc.returncode == 1, proc.stdout + proc.stderr
    lines = proc.stdout.splitlines()
    assert max(len(ln) for ln in lines) <= 120, max(lines, key=len)
    start = next(i for i, ln in enumerate(lines) if ln.startswith("test_epsilon_soft_policy:"))
    message = "\n".join(lines[start:])
    # The message of rlcourse.grading.checks has three parts; all of them are shown.
    assert "expected" in message.lower() and "got" in message.lower(), message


def test_check_shows_an_answer_cells_own_error_first(tmp_path) -> None:
    def broken(nb) -> None:  # noqa: ANN001
        c = _source(nb, "discounted_return")
        c.source = "import package_that_is_not_installed\n" + c.source

    proc = run("check", str(_nb_with(tmp_path, "broken", broken)))
    assert proc.returncode == 1
    lines = proc.stdout.splitlines()
    assert "error in your code:" in lines[1], proc.stdout
    table = next(i for i, ln in enumerate(lines) if ln.startswith("test "))
    cause = " ".join(ln.strip() for ln in lines[2:table])  # wrapped to the terminal
    assert "ModuleNotFoundError" in cause and "package_that_is_not_installed" in cause, cause


def test_check_runs_the_release_tests_not_edited_ones(tmp_path) -> None:
    def cheat(nb) -> None:  # noqa: ANN001
        _source(nb, "discounted_return").source = "def discounted_return(r, g):\n    return 0\n"
        _source(nb, "test_discounted_return").source = "pass  # the student silenced the test"

    proc = run("check", str(_nb_with(tmp_path, "edited", cheat)))
    assert proc.returncode == 1, proc.stdout
    assert "0/2" in proc.stdout
    assert "test cell 'test_discounted_return' was edited" in proc.stdout


BLAS_VARS = ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS")


def test_check_gives_the_kernel_one_blas_thread(tmp_path) -> None:
    def asks(nb) -> None:  # noqa: ANN001
        c = _source(nb, "discounted_return")
        c.source = (
            f"import os\nassert [os.environ.get(k) for k in {BLAS_VARS!r}] == ['1'] * 3, "
            f"{{k: os.environ.get(k) for k in {BLAS_VARS!r}}}\n" + c.source
        )

    # `make test` runs with one thread itself: the check must not rely on its parent for it.
    env = {k: v for k, v in tool_env().items() if k not in BLAS_VARS}
    proc = run("check", str(_nb_with(tmp_path, "threads", asks)), env=env)
    assert "error in your code" not in proc.stdout, proc.stdout
    assert proc.returncode == 0 and "total: 10/10" in proc.stdout, proc.stdout + proc.stderr


@pytest.fixture(scope="module")
def slow_and_broken(tmp_path_factory) -> dict:
    """``check`` of a notebook with a broadcasting error in the student's code, a wrong value
    caught by a check helper, and a last answer cell that takes 4 s: what it printed, and
    whether the process was still running when the first test's line arrived."""
    nb = solution(A)
    _source(nb, "discounted_return").source = (
        "import numpy as np\n\ndef discounted_return(rewards, gamma):\n"
        "    weights = gamma ** np.arange(len(rewards) + 1)\n"
        "    return float(np.sum(np.asarray(rewards) * weights))\n"
    )
    _source(nb, "epsilon_soft_policy").source = (
        "import numpy as np\n\ndef epsilon_soft_policy(actions, n_actions, epsilon):\n"
        "    return np.full((len(actions), n_actions), 1.0 / n_actions)\n"
    )
    slow = _source(nb, "mc_value_estimate")
    slow.source = "import time\ntime.sleep(4)\n" + slow.source
    path = tmp_path_factory.mktemp("slow") / f"{A}.ipynb"
    nbformat.write(nb, path)
    proc = subprocess.Popen(
        [str(BIN / "rlcourse"), "check", str(path)],
        cwd=ROOT,
        env=tool_env(),
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    first, running_then = "", None
    for line in proc.stderr:
        if line.startswith("  test_"):
            first, running_then = line, proc.poll() is None
            break
    out, rest = proc.communicate(timeout=120)
    return dict(
        first=first,
        running_then=running_then,
        stderr=first + rest,
        stdout=out,
        returncode=proc.returncode,
    )


def test_check_prints_each_test_as_it_ends(slow_and_broken) -> None:
    check = slow_and_broken
    assert check["first"] == "  test_discounted_return ... 0/2 ValueError\n", check["stderr"]
    assert check["running_then"], "the first test's line came only when the notebook had ended"
    lines = [ln for ln in check["stderr"].splitlines() if ln.startswith("  test_")]
    assert lines == [
        "  test_discounted_return ... 0/2 ValueError",
        "  test_recycling_robot ... 3/3",
        "  test_epsilon_soft_policy ... 0/2 AssertionError",
        "  test_mc_value_estimate ... 3/3",
    ], check["stderr"]
    assert "test_epsilon_soft_policy  0/2     FAIL" in check["stdout"], "the table is kept"
    assert "total: 6/10" in check["stdout"] and check["returncode"] == 1


def test_check_shows_the_line_of_the_students_code_that_raised(slow_and_broken) -> None:
    out = slow_and_broken["stdout"]
    sections = out.split("\ntest_")
    broadcast = next(s for s in sections if s.startswith("discounted_return:"))
    assert "ValueError: operands could not be broadcast" in broadcast, out
    assert "answer cell 'discounted_return', line 5, in discounted_return" in broadcast, out
    assert "return float(np.sum(np.asarray(rewards) * weights))" in broadcast, out
    assert "test cell 'test_discounted_return', line 1" in broadcast, out
    verdict = next(s for s in sections if s.startswith("epsilon_soft_policy:"))
    assert "where it was raised" not in verdict, "a check's own verdict needs no traceback"
    assert "\x1b[" not in out and "Traceback" not in out, out


def _submit_stderr(proc: subprocess.CompletedProcess[str]) -> str:
    assert proc.returncode == 0, proc.stdout + proc.stderr
    return " ".join(proc.stderr.split())  # wrapped to the terminal


def test_submit_says_the_points_and_what_is_not_answered(files, tmp_path) -> None:
    proc = run("submit", str(files["release"]), "--student", "s1", "--out", str(tmp_path))
    said = _submit_stderr(proc)
    path = Path(proc.stdout.strip())
    assert path == tmp_path / f"{A}--s1.ipynb" and path.is_file(), "written all the same"
    assert "visible tests: 0/10 points" in said, said
    assert "  test_discounted_return ... 0/2 NotImplementedError" in proc.stderr, proc.stderr
    assert (
        "not answered yet: 'discounted_return', 'recycling_robot', 'epsilon_soft_policy', "
        "'mc_value_estimate'" in said
    ), said
    full = run("submit", str(files["solution"]), "--student", "s2", "--out", str(tmp_path))
    said = _submit_stderr(full)
    assert "visible tests: 10/10 points" in said and "not answered" not in said, said


def test_submit_keeps_an_earlier_hand_in_unless_told_to_replace_it(files, tmp_path) -> None:
    first = run(
        "submit", str(files["release"]), "--student", "s1", "--out", str(tmp_path), "--no-check"
    )
    said = _submit_stderr(first)
    assert "visible tests" not in said and "not answered yet" in said, said
    path = Path(first.stdout.strip())
    earlier = path.read_bytes()
    again = run("submit", str(files["solution"]), "--student", "s1", "--out", str(tmp_path))
    assert_one_line_error(again, "exists", "earlier hand-in", "--replace")
    assert path.read_bytes() == earlier, "the earlier hand-in is kept as it was"
    assert sorted(tmp_path.iterdir()) == [path], "and no second file a glob would grade"
    time.sleep(1.1)  # the time inside is to the second
    replaced = run(
        "submit", str(files["solution"]), "--student", "s1", "--out", str(tmp_path),
        "--replace", "--no-check",
    )  # fmt: skip
    said = _submit_stderr(replaced)
    stamp = json.loads(earlier)["metadata"]["rlcourse"]["submitted_at"]
    assert f"replaced your earlier hand-in (written {stamp})" in said, said
    assert Path(replaced.stdout.strip()) == path and path.read_bytes() != earlier
    helped = run("submit", "--help")
    text = " ".join(helped.stdout.split())
    assert "--replace" in text and "--no-check" in text and "it is kept" in text, text
