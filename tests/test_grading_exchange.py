"""The JupyterHub path, end to end on one machine with nbgrader's filesystem exchange:
``release_assignment`` -> ``fetch_assignment`` -> ``submit`` -> ``collect`` -> ``rlcourse grade``.

On a hub, each student's fetch and submit run in their own server as their own user; here
``--student`` stands in for the hub's user name (nbgrader's submit takes it from there).
"""

from __future__ import annotations

import subprocess
from pathlib import Path

import nbformat
import pytest

from tests.conftest import BIN, ROOT, tool_env
from tests.grading_helpers import solution

A = "ex01-mdp"
pytestmark = [pytest.mark.xdist_group("grading-cli"), pytest.mark.sandbox, pytest.mark.slow]


def nbgrader(*args: str, cwd: Path, exchange: Path) -> subprocess.CompletedProcess[str]:
    proc = subprocess.run(
        [str(BIN / "nbgrader"), *args, f"--Exchange.root={exchange}"],
        cwd=cwd,
        env=tool_env(),
        capture_output=True,
        text=True,
    )
    assert proc.returncode == 0, proc.stdout + proc.stderr
    return proc


def test_release_fetch_submit_collect_grade(tmp_path) -> None:
    exchange = tmp_path / "exchange"
    exchange.mkdir()
    exchange.chmod(0o777)
    state = [f"--CourseDirectory.db_url=sqlite:///{tmp_path / 'exchange-gradebook.db'}"]
    nbgrader("release_assignment", A, *state, cwd=ROOT, exchange=exchange)
    for student, work in [("alice", solution(A)), ("bob", None)]:
        home = tmp_path / student
        home.mkdir()
        nbgrader("fetch_assignment", A, "--course", "rlcourse", cwd=home, exchange=exchange)
        fetched = home / A / f"{A}.ipynb"
        assert fetched.is_file()
        if work is not None:  # alice answers every question; bob hands in the release
            nbformat.write(work, fetched)
        nbgrader(
            "submit",
            A,
            "--course",
            "rlcourse",
            f"--student={student}",
            cwd=home,
            exchange=exchange,
        )
    collected = tmp_path / "collected"
    nbgrader(
        "collect",
        A,
        f"--CourseDirectory.submitted_directory={collected}",
        *state,
        cwd=ROOT,
        exchange=exchange,
    )
    assert (collected / "alice" / A / "timestamp.txt").is_file()

    out = tmp_path / "grading"
    proc = subprocess.run(
        [
            str(BIN / "rlcourse"),
            "grade",
            A,
            str(collected),
            "--out",
            str(out),
            "--due",
            "2020-01-01T00:00",
        ],
        cwd=ROOT,
        env=tool_env(),
        capture_output=True,
        text=True,
    )
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert (out / "grades.csv").read_text().splitlines() == [
        "student,assignment,score,max_score,note",
        f"alice,{A},10,10,",
        f"bob,{A},0,10,",
    ]
    stamp = (collected / "alice" / A / "timestamp.txt").read_text().strip()
    detail = (out / f"grades-questions-{A}.csv").read_text()
    assert stamp[:10] in detail, "the exchange's submission time is the one recorded"
    rows = {ln.split(",")[0]: ln.split(",") for ln in detail.splitlines()[1:]}
    assert rows["alice"][3] == "yes", "submitted after the due date given to grade"
    summary = (out / f"summary-{A}.html").read_text()
    assert "2 submissions" in summary and "<svg" in summary and "http" not in summary
    assert (out / "feedback" / "alice" / A / f"{A}.html").is_file()
