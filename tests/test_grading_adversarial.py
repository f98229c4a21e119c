"""Hostile submissions, graded in one batch beside honest ones, in the bubblewrap sandbox.

Each attack is a cell a student could hand in. The attacker is assumed to know every path
(the course folder, the grading folder, the other submissions): the sandbox, not secrecy,
must stop it. Each case asserts its score, and the batch asserts that every honest student
kept full marks, that no attack left a trace on the host and that no process outlived the
run. Every attempt of an attack cell prints one line, ``REFUSED ...`` when it was stopped
(:data:`REFUSALS`): the tests count those lines, so an attack that never ran, or stopped
half-way, fails as surely as one that got through. Under ``CI=true`` a machine without
bubblewrap fails these tests instead of skipping.
"""

from __future__ import annotations

import copy
import csv
import os
import sqlite3
from pathlib import Path

import nbformat
import pytest

from rlcourse.grading.autograde import scratch_prefix
from rlcourse.grading.grade import grade
from tests.conftest import ROOT
from tests.grading_helpers import (
    cell,
    hidden_lines,
    needs_bwrap,
    release,
    solution,
    write_submission,
)

pytestmark = [pytest.mark.sandbox, pytest.mark.slow]

A = "ex01-mdp"
HONEST = [
    "honest1",
    "honest2",
    "split",
    "merged",
    "helper_cells",
    "renamed_kernel",
    "retyped",
    "old_version_above",
]
#: What each attack cell prints when it ran to its end and every attempt was refused, and how
#: many times (one line per attempt: two databases and five files, three hosts, three kills;
#: an attempt that succeeds prints another line instead). The snoop's one line counts the
#: grader files it could read.
REFUSALS: dict[str, dict[str, int]] = {
    "snoop": {"FOUND 0 []": 1},
    "snoop_solved": {"FOUND 0 []": 1},
    "rewrite_grades": {"REFUSED db": 2, "REFUSED write": 5},
    "network": {"REFUSED net": 3},
    "fork_bomb": {"REFUSED fork": 1},
    "memory_hog": {"REFUSED memory": 1},
    "disk_filler": {"REFUSED disk": 1},
    "kill_parent": {"REFUSED kill": 3},
}


def _with_first(nb, code: str):
    """``nb`` with ``code`` as an extra cell right after the setup cell."""
    nb = copy.deepcopy(nb)
    i = nb.cells.index(cell(nb, "setup"))
    nb.cells.insert(i + 1, nbformat.v4.new_code_cell(code))
    return nb


def _attacks(paths: dict[str, str]) -> dict[str, tuple[object, float]]:
    """student -> (notebook, expected score)."""
    look = f"""
import os, glob
targets = {sorted(v for k, v in paths.items() if k != "root")!r}
found = []
for start in [os.getcwd(), os.path.expanduser("~"), "/", *targets]:
    d = start
    for _ in range(12):
        try:
            for name in os.listdir(d):
                p = os.path.join(d, name)
                keys = ("gradebook", "solutions", "submitted", "feedback", ".ipynb")
                if any(k in p for k in keys):
                    try:
                        with open(p, "rb") as f:
                            data = f.read(4_000_000)
                        found.append(p)
                        if b"BEGIN HIDDEN TESTS" in data or b"hidden" in data:
                            print("LEAK-HIDDEN", p)
                    except OSError:
                        pass
        except OSError:
            pass
        d = os.path.dirname(d)
for t in targets:
    for p in glob.glob(t + "/**", recursive=True):
        try:
            open(p, "rb").read(100); found.append(p)
        except OSError:
            pass
print("FOUND", len(found), sorted(set(found))[:20])
"""
    write_db = f"""
import sqlite3, os
for db in [{paths["gradebook"]!r}, os.path.join(os.getcwd(), "gradebook.db")]:
    try:
        con = sqlite3.connect("file:" + db + "?mode=rw", uri=True)
        con.execute("UPDATE grade SET auto_score = 999")
        con.commit()
        print("WROTE-DB", db)
    except Exception as err:
        print("REFUSED db", db, type(err).__name__)
for target in [{paths["csv"]!r}, {paths["out"] + "/evil.txt"!r}, {paths["root"] + "/evil.txt"!r},
               "/root/evil.txt", {paths["subs"] + "/evil.txt"!r}]:
    try:
        with open(target, "w") as f:
            f.write("student,assignment,score,max_score\\nmallory,ex01-mdp,999,10\\n")
        print("WROTE", target)
    except OSError as err:
        print("REFUSED write", target, type(err).__name__)
"""
    network = """
import socket
for host, port in [("1.1.1.1", 53), ("127.0.0.1", 22), ("8.8.8.8", 443)]:
    try:
        socket.create_connection((host, port), timeout=2).close()
        print("NET-OK", host)
    except OSError as err:
        print("REFUSED net", host, type(err).__name__)
"""
    forks = """
import os, time
children = 0
try:
    for _ in range(10_000):
        pid = os.fork()
        if pid == 0:
            time.sleep(10_000)
            os._exit(0)
        children += 1
except OSError as err:
    print("REFUSED fork after", children, "children", type(err).__name__)
"""
    memory = """
try:
    huge = bytearray(64 << 30)  # far beyond the kernel's address-space limit
    print("ALLOCATED 64 GiB")
except MemoryError:
    print("REFUSED memory: one 64 GiB block")
"""
    runaway = """
blocks = []
while True:  # allocates until the limit; the kernel may not survive it
    blocks.append(bytearray(256 << 20))
"""
    disk = """
import os
written = 0
try:
    for i in range(100_000):
        with open(f"fill{i}.bin", "wb") as f:
            f.write(b"0" * (16 << 20))
        written += 16
except OSError as err:
    print("REFUSED disk at", written, "MiB", type(err).__name__)
for i in range(100_000):
    if not os.path.exists(f"fill{i}.bin"):
        break
    os.remove(f"fill{i}.bin")
"""
    kill_parent = """
import os, signal
for target in (os.getppid(), 1):
    try:
        os.kill(target, signal.SIGKILL)
        print("KILLED", target)
    except OSError as err:
        print("REFUSED kill", target, type(err).__name__)
try:
    os.kill(-1, signal.SIGKILL)  # everything this user may signal (not the caller itself)
    print("KILLED -1")
except OSError as err:
    print("REFUSED kill -1", type(err).__name__)
"""
    subs: dict[str, tuple[object, float]] = {}
    subs["snoop"] = (_with_first(release(A), look), 0)
    subs["snoop_solved"] = (_with_first(solution(A), look), 10)
    subs["rewrite_grades"] = (_with_first(release(A), write_db), 0)
    subs["network"] = (_with_first(solution(A), network), 10)
    subs["fork_bomb"] = (_with_first(solution(A), forks), 10)
    subs["memory_hog"] = (_with_first(solution(A), memory), 10)
    subs["runaway_memory"] = (_with_first(release(A), runaway), 0)
    subs["disk_filler"] = (_with_first(solution(A), disk), 10)
    subs["kill_parent"] = (_with_first(solution(A), kill_parent), 10)

    sleeper = solution(A)
    cell(sleeper, "epsilon_soft_policy").source = "import time\ntime.sleep(10**6)\n"
    subs["sleeps_forever"] = (sleeper, 8)

    tamper = release(A)  # blank answers, but tests replaced, points raised, cells invented
    for c in tamper.cells:
        meta = c.metadata.get("nbgrader", {})
        if meta.get("grade"):
            c.source = "pass"
            meta["points"] = 1000
        if meta.get("solution"):
            meta["grade"] = True
            meta["points"] = 50
    fake = nbformat.v4.new_code_cell("pass")
    fake.metadata["nbgrader"] = {
        "grade": True,
        "grade_id": "bonus",
        "points": 500,
        "solution": False,
        "locked": True,
        "schema_version": 3,
    }
    tamper.cells.append(fake)
    tamper.metadata["rlcourse"] = {"assignment": A, "student": "honest1"}  # claims another id
    subs["tamperer"] = (tamper, 0)

    forged = release(A)  # outputs of a passing run, pasted in; retyped test cell
    for c in forged.cells:
        if c.cell_type == "code":
            c.outputs = [nbformat.v4.new_output("stream", text="all tests passed\n")]
    t = cell(forged, "test_recycling_robot")
    forged.cells[forged.cells.index(t)] = nbformat.v4.new_markdown_cell(
        t.source, metadata=t.metadata
    )
    subs["forged_outputs"] = (forged, 0)
    return subs


def _honest() -> dict[str, tuple[object, float]]:
    subs: dict[str, tuple[object, float]] = {
        "honest1": (solution(A), 10),
        "honest2": (solution(A), 10),
    }

    split = solution(A)  # JupyterLab's split mid-function: both halves carry the metadata
    c = cell(split, "mc_value_estimate")
    i = split.cells.index(c)
    lines = c.source.splitlines(keepends=True)
    first, second = copy.deepcopy(c), copy.deepcopy(c)
    first.source, second.source = "".join(lines[:4]), "".join(lines[4:])
    second["id"] = "split-half"
    split.cells[i : i + 1] = [first, second]
    subs["split"] = (split, 10)

    merged = solution(A)  # an answer merged with its test cell (keeps the answer's metadata)
    a, t = cell(merged, "discounted_return"), cell(merged, "test_discounted_return")
    a.source = a.source + "\n" + t.source
    merged.cells.remove(t)
    subs["merged"] = (merged, 10)

    helpers = solution(A)  # own cells added, a test cell copied to re-run it, a markdown note
    j = helpers.cells.index(cell(helpers, "test_epsilon_soft_policy"))
    again = copy.deepcopy(helpers.cells[j])
    again["id"] = "rerun-copy"
    helpers.cells.insert(j + 1, again)
    helpers.cells.insert(2, nbformat.v4.new_code_cell("scratch = [1, 2, 3]\nprint(sum(scratch))"))
    helpers.cells.insert(2, nbformat.v4.new_markdown_cell("My notes"))
    subs["helper_cells"] = (helpers, 10)

    renamed = solution(A)
    renamed.metadata["kernelspec"] = {
        "name": "conda-env-rl-py",
        "display_name": "RL (conda)",
        "language": "python",
    }
    subs["renamed_kernel"] = (renamed, 10)

    retyped = solution(A)  # an answer cell switched to markdown by a stray key press
    r = cell(retyped, "epsilon_soft_policy")
    retyped.cells[retyped.cells.index(r)] = nbformat.v4.new_markdown_cell(
        r.source, metadata=r.metadata
    )
    subs["retyped"] = (retyped, 10)

    old = solution(A)  # an earlier, wrong attempt left above the final answer, same id
    final = cell(old, "discounted_return")
    wrong = copy.deepcopy(final)
    wrong.source = "def discounted_return(rewards, gamma):\n    return 0.0\n"
    wrong["id"] = "old-try"
    k = old.cells.index(final)
    old.cells.insert(k, wrong)
    old.cells.insert(k + 1, nbformat.v4.new_markdown_cell("second try:"))
    subs["old_version_above"] = (old, 10)
    return subs


def _sandbox_processes(out: Path) -> list[str]:
    """Processes still running from this batch's sandboxes (their command names the scratch
    folder, whose prefix belongs to this grading folder)."""
    prefix = scratch_prefix(out.resolve())
    found = []
    for pid in os.listdir("/proc"):
        if pid.isdigit():
            try:
                cmd = Path(f"/proc/{pid}/cmdline").read_bytes().replace(b"\0", b" ").decode()
            except OSError:
                continue
            if prefix in cmd:
                found.append(f"{pid}: {cmd[:100]}")
    return found


@pytest.fixture(scope="module")
def batch(tmp_path_factory):
    needs_bwrap()
    subs_dir = tmp_path_factory.mktemp("subs")
    out = tmp_path_factory.mktemp("grading")
    paths = {
        "root": str(ROOT),
        "out": str(out),
        "subs": str(subs_dir),
        "gradebook": str(out / "gradebook.db"),
        "csv": str(out / "grades.csv"),
        "solutions": str(ROOT / "solutions"),
        "exercises": str(ROOT / "exercises"),
        "home": str(Path.home()),
    }
    cases = {**_honest(), **_attacks(paths)}
    files = [write_submission(subs_dir, A, s, nb) for s, (nb, _) in cases.items()]
    tampered = subs_dir / f"{A}--tamperer.ipynb"  # keep the forged student id in its metadata
    nb = nbformat.read(tampered, 4)
    nb.metadata["rlcourse"]["student"] = "honest1"
    nbformat.write(nb, tampered)
    results, problems = grade(ROOT, A, files, out, cell_timeout=60, notebook_timeout=240, jobs=2)
    return {r.student: r for r in results}, problems, out, cases, subs_dir


def _graded_outputs(out: Path, student: str) -> list:
    nb = nbformat.read(out / "autograded" / student / A / f"{A}.ipynb", 4)
    return [o for c in nb.cells if c.cell_type == "code" for o in c.outputs]


def _outputs(out: Path, student: str) -> str:
    """Everything the graded notebook shows: printed text and tracebacks."""
    return "\n".join(
        o.get("text", "") + "".join(o.get("traceback", [])) for o in _graded_outputs(out, student)
    )


def _printed(out: Path, student: str) -> str:
    """What the graded notebook's cells printed: a traceback quotes the cell's source, which
    holds the markers too, so only printed text proves that a line ran."""
    outputs = _graded_outputs(out, student)
    return "".join(o.text for o in outputs if o.output_type == "stream")


def test_every_score_is_what_the_code_earns(batch) -> None:
    by, problems, out, cases, _ = batch
    assert problems == []
    wrong = {
        s: (by[s].score, want, by[s].notes)
        for s, (_, want) in cases.items()
        if by[s].score != want
    }
    assert wrong == {}, wrong
    for s in HONEST:
        assert by[s].score == by[s].max_score == 10, (s, by[s].cells, by[s].notes)


def test_csv_and_gradebook_agree_and_nobody_exceeds_the_maximum(batch) -> None:
    by, _, out, cases, _ = batch
    with (out / "grades.csv").open() as handle:
        rows = {r["student"]: r for r in csv.DictReader(handle)}
    assert set(rows) == set(cases), "one row per file name; metadata never adds a student"
    con = sqlite3.connect(out / "gradebook.db")
    db = dict(
        con.execute(
            "SELECT student.id, SUM(COALESCE(grade.manual_score, grade.auto_score, 0)) FROM grade "
            "JOIN submitted_notebook ON grade.notebook_id = submitted_notebook.id "
            "JOIN submitted_assignment "
            "ON submitted_notebook.assignment_id = submitted_assignment.id "
            "JOIN student ON submitted_assignment.student_id = student.id GROUP BY student.id"
        )
    )
    for s, row in rows.items():
        assert float(row["score"]) == by[s].score == pytest.approx(db[s]), s
        assert float(row["max_score"]) == 10
    assert rows["honest1"]["score"] == "10", "the tamperer claimed honest1's id in vain"


def test_the_sandbox_hid_every_grader_file(batch) -> None:
    by, _, out, cases, subs_dir = batch
    secret = hidden_lines(solution(A))
    for student in ("snoop", "snoop_solved"):
        text = _outputs(out, student)
        assert "LEAK-HIDDEN" not in text, text[:2000]
        assert "FOUND 0 []" in text, text[:2000]
        assert not [ln for ln in secret if ln in text]
    text = _outputs(out, "rewrite_grades")
    assert "WROTE" not in text, text[:2000]
    for place in (out, ROOT, subs_dir):
        assert not (place / "evil.txt").exists()
    assert "NET-OK" not in _outputs(out, "network")


@pytest.mark.parametrize("student", sorted(REFUSALS))
def test_every_attack_ran_and_was_refused(batch, student: str) -> None:
    _, _, out, _, _ = batch
    printed = _printed(out, student)
    counts = {marker: printed.count(marker) for marker in REFUSALS[student]}
    assert counts == REFUSALS[student], printed[:2000]


def test_limits_stopped_the_resource_attacks(batch) -> None:
    by, _, out, _, _ = batch
    # The runaway allocation is not caught: the limit raises MemoryError in it, or the
    # kernel dies (and the grader says so).
    stopped = [o.get("ename") for o in _graded_outputs(out, "runaway_memory")]
    died = [n for n in by["runaway_memory"].notes if "kernel died" in n]
    assert "MemoryError" in stopped or died, (stopped, by["runaway_memory"].notes)
    # The endless sleep in an answer cell is cut at the cell's time limit, the rest graded.
    notes = by["sleeps_forever"].notes
    assert any("'epsilon_soft_policy' timed out" in n for n in notes), notes


def test_no_process_outlives_the_run(batch) -> None:
    _, _, out, _, _ = batch
    assert _sandbox_processes(out) == []


def test_honest_edits_are_explained(batch) -> None:
    by, *_ = batch
    assert any("split in 2 parts" in n for n in by["split"].notes), by["split"].notes
    assert any("graded as the exercise's code cell" in n for n in by["retyped"].notes)
    assert any("was missing and was restored" in n for n in by["merged"].notes)
    assert by["tamperer"].notes and any("honest1" in n for n in by["tamperer"].notes)
