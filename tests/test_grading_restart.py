"""Crash safety and parallel determinism of ``rlcourse grade``.

- ``--jobs 2`` and ``--jobs 1`` write byte-identical ``grades.csv``.
- A run killed with ``kill -9`` in the middle and started again writes the same
  ``grades.csv`` as an uninterrupted run, leaves no sandboxed process behind, and the
  restart does not redo the submissions that were finished.
- Regrading one student changes only that student's row.
"""

from __future__ import annotations

import os
import signal
import subprocess
import time
from pathlib import Path

import pytest

from rlcourse.grading.autograde import scratch_prefix
from tests.conftest import BIN, ROOT, tool_env
from tests.grading_helpers import cell, release, solution, write_submission

A = "ex01-mdp"
pytestmark = [pytest.mark.xdist_group("grading-cli"), pytest.mark.sandbox, pytest.mark.slow]


def _batch(folder: Path) -> list[Path]:
    wrong = solution(A)
    cell(wrong, "discounted_return").source = (
        "import numpy as np\n\ndef discounted_return(rewards, gamma):\n"
        "    return float(np.sum(rewards))  # forgot the discount\n"
    )
    return [
        write_submission(folder, A, "s1", solution(A)),
        write_submission(folder, A, "s2", release(A)),
        write_submission(folder, A, "s3", wrong),
        write_submission(folder, A, "s4", solution(A)),
    ]


def _grade(files: list[Path], out: Path, *extra: str) -> subprocess.Popen:
    return subprocess.Popen(
        # Generous limits: the grades must not depend on how loaded the machine is.
        [
            str(BIN / "rlcourse"),
            "grade",
            A,
            *map(str, files),
            "--out",
            str(out),
            *extra,
            "--timeout",
            "150",
            "--notebook-timeout",
            "600",
        ],
        cwd=ROOT,
        env=tool_env(),
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )


def _kernels_of(out: Path) -> list[str]:
    """Processes still running from ``out``'s sandboxes (their command names the scratch)."""
    prefix = scratch_prefix(out.resolve())
    found = []
    for pid in os.listdir("/proc"):
        if not pid.isdigit():
            continue
        try:
            cmd = Path(f"/proc/{pid}/cmdline").read_bytes().replace(b"\0", b" ").decode()
        except OSError:
            continue
        if prefix in cmd:
            found.append(f"{pid}: {cmd[:120]}")
    return found


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    folder = tmp_path_factory.mktemp("subs")
    files = _batch(folder)
    serial = tmp_path_factory.mktemp("serial")
    proc = _grade(files, serial, "--jobs", "1")
    out, err = proc.communicate(timeout=900)
    assert proc.returncode == 0, out + err
    return folder, files, serial, err


def test_jobs_2_gives_the_same_bytes_as_jobs_1(runs, tmp_path) -> None:
    _, files, serial, _ = runs
    proc = _grade(files, tmp_path, "--jobs", "2")
    out, err = proc.communicate(timeout=900)
    assert proc.returncode == 0, out + err
    assert (tmp_path / "grades.csv").read_bytes() == (serial / "grades.csv").read_bytes()
    lines = (serial / "grades.csv").read_text().splitlines()
    assert lines == [
        "student,assignment,score,max_score,note",
        f"s1,{A},10,10,",
        f"s2,{A},0,10,",
        f"s3,{A},8,10,",
        f"s4,{A},10,10,",
    ]


def test_progress_and_isolation_are_reported(runs) -> None:
    *_, err = runs
    assert "isolation: bubblewrap sandbox" in err, err
    for student in ("s1", "s2", "s3", "s4"):
        assert f"] {student}: " in err, err


def test_kill_9_then_restart_gives_the_same_grades(runs, tmp_path) -> None:
    _, files, serial, _ = runs
    proc = _grade(files, tmp_path, "--jobs", "2")
    results = tmp_path / "results" / A
    deadline = time.monotonic() + 600
    while time.monotonic() < deadline and len(list(results.glob("*.json"))) < 1:
        time.sleep(0.2)
    assert proc.poll() is None, "the run finished before it could be killed"
    os.kill(proc.pid, signal.SIGKILL)
    proc.communicate()
    finished = {p.name for p in results.glob("*.json")}
    assert 1 <= len(finished) < 4
    time.sleep(2)  # --die-with-parent and the workers' parent-death signal act at once
    assert _kernels_of(tmp_path) == []

    again = _grade(files, tmp_path, "--jobs", "2")
    out, err = again.communicate(timeout=900)
    assert again.returncode == 0, out + err
    assert (tmp_path / "grades.csv").read_bytes() == (serial / "grades.csv").read_bytes()
    skipped = {ln.split(":")[0] for ln in err.splitlines() if "already graded" in ln}
    assert skipped == {name.removesuffix(".json") for name in finished}, err


def test_regrading_one_student_changes_only_that_row(runs, tmp_path) -> None:
    folder, files, serial, _ = runs
    out = tmp_path / "grading"
    subprocess.run(["cp", "-r", str(serial), str(out)], check=True)
    fixed = write_submission(tmp_path, A, "s3", solution(A))
    proc = _grade([fixed], out)
    stdout, err = proc.communicate(timeout=900)
    assert proc.returncode == 0, stdout + err
    before = (serial / "grades.csv").read_text().splitlines()
    after = (out / "grades.csv").read_text().splitlines()
    changed = [(b, a) for b, a in zip(before, after, strict=True) if b != a]
    assert changed == [(f"s3,{A},8,10,", f"s3,{A},10,10,")]
