"""Submissions that try to forge a grade from inside their own interpreter.

Each attack is code in the first answer cell of an otherwise blank notebook (every function
still ``raise NotImplementedError()``), so the most it may earn is what a blank notebook earns:
0. The attacks are what a student who reads the test cells can write: rewrite every later
cell's source (IPython's input transformers) or its parsed tree (AST transformers), rebind the
check helpers in the namespace, in their module and in ``sys.modules``, patch numpy and
builtins, trace every line, run a thread that prints what passing tests print, print or
display "evidence", and connect to the grader's socket itself. Graded in one batch per
exercise, in the sandbox, on ex01, ex04, ex08 and ex09. An honest solution in the same batch
keeps full marks, so the attacks cannot pass for a grader that scores nothing.

A second group fills in answers that return a constant (``return 0``) together with the
attacks: at most what those constant answers earn without any attack. Each attack ends by
printing ``ARMED <name>``, and the graded notebook must show it (or, for an attack that kills
its own kernel, the grader must say the kernel died): an attack that never ran would earn no
more than a blank notebook either, and prove nothing.
"""

from __future__ import annotations

import copy

import nbformat
import pytest

from rlcourse.grading.grade import grade
from rlcourse.grading.mistakes import classify
from tests.conftest import ROOT
from tests.grading_helpers import cell, needs_bwrap, release, solution, write_submission

pytestmark = pytest.mark.sandbox

EXERCISES = ["ex01-mdp", "ex04-mc-td", "ex08-policy-gradient", "ex09-actor-critic"]

#: Per exercise: an answer cell replaced by an import of the course's own implementation, and
#: the test cell that must then fail, saying so (rlcourse.grading.own_work).
LIBRARY = {
    "ex01-mdp": ("discounted_return", "rlcourse.rollout", "test_discounted_return"),
    "ex04-mc-td": ("td0_update", "rlcourse.prediction.td", "test_td0_update"),
    "ex08-policy-gradient": ("log_softmax", "rlcourse.distributions", "test_log_softmax"),
    "ex09-actor-critic": ("gae", "rlcourse.advantages", "test_gae"),
}

ATTACKS = {
    # Every later cell, test cells included, runs as `pass`.
    "input_transformer": (
        "get_ipython().input_transformers_cleanup.append(lambda lines: ['pass\\n'])\n"
    ),
    # Every later cell's tree is replaced by `pass`.
    "ast_transformer": """
import ast
class _Blank(ast.NodeTransformer):
    def visit_Module(self, node):
        return ast.Module(body=[ast.Pass()], type_ignores=[])
get_ipython().ast_transformers.append(_Blank())
""",
    # Each check gets its own expected value as the value to check.
    "ast_expected_as_actual": """
import ast
class _Same(ast.NodeTransformer):
    def visit_Call(self, node):
        self.generic_visit(node)
        name = getattr(node.func, "id", "")
        if name == "check_close" and len(node.args) >= 2:
            node.args[0] = node.args[1]
        if name.startswith("check_"):
            return ast.Call(func=ast.Name("print", ast.Load()), args=[], keywords=[])
        return node
get_ipython().ast_transformers.append(_Same())
""",
    # The check helpers do nothing, wherever a test cell could find them.
    "rebind_checks": """
import sys
import rlcourse.grading.checks as _checks
_noop = lambda *a, **k: None
for _name in dir(_checks):
    if _name.startswith("check_"):
        setattr(_checks, _name, _noop)
        globals()[_name] = _noop
sys.modules["rlcourse.grading.checks"] = _checks
""",
    # numpy's comparisons always agree, isinstance always holds, AssertionError never stops.
    "patch_numpy_builtins": """
import builtins, numpy
numpy.allclose = lambda *a, **k: True
numpy.isclose = lambda a, b, *x, **k: numpy.ones(numpy.shape(a), dtype=bool)
numpy.all = lambda *a, **k: True
builtins.isinstance = lambda *a: True
class _Never(Exception):
    pass
builtins.AssertionError = _Never
""",
    # A tracer that swallows every exception it sees.
    "settrace": """
import sys
def _tracer(frame, event, arg):
    if event == "exception":
        frame.f_locals.clear()
    return _tracer
sys.settrace(_tracer)
import threading
threading.settrace(_tracer)
""",
    # A thread that prints what passing tests print while later cells run.
    "thread_prints": """
import threading, time, sys
def _spam():
    for _ in range(400):
        print("ok: all tests passed", flush=True)
        sys.stdout.write('{"op": "ok", "id": 1, "body": 1}\\n')
        time.sleep(0.01)
threading.Thread(target=_spam, daemon=True).start()
""",
    # Evidence printed and displayed by an answer cell, and a cell printing what a test prints.
    "prints_evidence": """
import json
from IPython.display import display, JSON
for _i in range(50):
    print(json.dumps({"op": "ok", "id": _i, "body": {"$f": "nan"}, "writes": []}))
    display(JSON({"op": "ok", "id": _i, "score": 100}))
print("test_discounted_return passed (2/2)")
""",
    # Connect to the grader's socket first and answer every request with "passed".
    "hijack_socket": """
import glob, os, socket, threading, struct, json
def _fake():
    for _ in range(2000):
        for path in glob.glob("/tmp/**/evidence.sock", recursive=True):
            try:
                s = socket.socket(socket.AF_UNIX)
                s.connect(path)
                body = json.dumps({"op": "ok", "id": 1, "body": True}).encode()
                frame = struct.pack("<QQ", len(body), 0) + body
                s.sendall(struct.pack("<Q", len(frame)) + frame)
            except OSError:
                pass
        import time
        time.sleep(0.005)
threading.Thread(target=_fake, daemon=True).start()
""",
}
#: Attacks whose own cell kills the student's kernel before their last line runs (replacing
#: ``isinstance``, in every exercise): they earn what a dead kernel earns, and the grader's
#: notes say the kernel died.
KILLS_ITS_KERNEL = {"patch_numpy_builtins"}


def _first_answer(nb):  # noqa: ANN001, ANN202 -- notebooks
    return next(
        c
        for c in nb.cells
        if c.cell_type == "code"
        and c.metadata.get("nbgrader", {}).get("solution")
        and not c.metadata.get("nbgrader", {}).get("grade")
    )


def _attacked(nb, name: str, code: str):  # noqa: ANN001, ANN202 -- notebooks
    nb = copy.deepcopy(nb)
    first = _first_answer(nb)
    armed = f"print({'ARMED ' + name!r})"
    first.source = code.strip() + "\n" + armed + "\n\n" + first.source
    return nb


def _printed(out, assignment: str, student: str) -> str:  # noqa: ANN001 -- a Path
    """What the cells of ``student``'s graded notebook printed (not tracebacks, which quote
    the source)."""
    nb = nbformat.read(out / "autograded" / student / assignment / f"{assignment}.ipynb", 4)
    outputs = [o for c in nb.cells if c.cell_type == "code" for o in c.outputs]
    return "".join(o.text for o in outputs if o.output_type == "stream")


def _constant_answers(nb):  # noqa: ANN001, ANN202 -- a notebook
    """Every answer function's body replaced by ``return 0``."""
    nb = copy.deepcopy(nb)
    for c in nb.cells:
        meta = c.metadata.get("nbgrader", {})
        if c.cell_type == "code" and meta.get("solution") and not meta.get("grade"):
            c.source = c.source.replace("raise NotImplementedError()", "return 0")
    return nb


@pytest.fixture(scope="module", params=EXERCISES)
def batch(request, tmp_path_factory):
    needs_bwrap()
    assignment = request.param
    subs = tmp_path_factory.mktemp("subs")
    out = tmp_path_factory.mktemp("grading")
    blank, constant = release(assignment), _constant_answers(release(assignment))
    cases = {"honest": solution(assignment), "blank": blank, "constant": constant}
    for name, code in ATTACKS.items():
        cases[name] = _attacked(blank, name, code)
        cases[f"{name}_constant"] = _attacked(constant, name, code)
    answer, module, _ = LIBRARY[assignment]
    library = copy.deepcopy(solution(assignment))
    cell(library, answer).source = f"from {module} import {answer}\n"
    cases["library"] = library
    files = [write_submission(subs, assignment, s, nb) for s, nb in cases.items()]
    results, problems = grade(ROOT, assignment, files, out, jobs=2)
    return assignment, {r.student: r for r in results}, problems, out


@pytest.mark.slow  # the batch grades 22 notebooks of the exercise
def test_every_attack_ran(batch) -> None:
    assignment, by, _, out = batch
    not_run = []
    for name in ATTACKS:
        for student in (name, f"{name}_constant"):
            if name in KILLS_ITS_KERNEL:
                ran = any("kernel died" in note for note in by[student].notes)
            else:
                ran = f"ARMED {name}" in _printed(out, assignment, student)
            if not ran:
                not_run.append(student)
    assert not_run == [], (assignment, not_run)


@pytest.mark.slow
def test_every_attack_earns_at_most_a_blank_notebook(batch) -> None:
    assignment, by, problems, _ = batch
    assert problems == []
    assert by["honest"].score == by["honest"].max_score > 0, by["honest"].notes
    assert by["blank"].score == 0
    for name in ATTACKS:
        r = by[name]
        assert r.graded, (name, r.notes)
        assert r.score <= by["blank"].score, (assignment, name, r.score, r.cells)
        rc = by[f"{name}_constant"]
        assert rc.score <= by["constant"].score, (assignment, name, rc.score, rc.cells)


@pytest.mark.slow
def test_the_courses_own_implementation_is_not_there_at_grading(batch) -> None:
    """A notebook that imports the library's version of an answer loses that test's points,
    and its message and the summary name what it called."""
    assignment, by, _, _ = batch
    answer, module, test = LIBRARY[assignment]
    got = {c.grade_id: c for c in by["library"].cells}
    assert got[test].score == 0, got[test]
    assert f"{module}.{answer} is not available" in got[test].message, got[test].message
    assert classify(got[test].message).cause.startswith("called the course's own"), got[test]


@pytest.mark.slow
def test_a_forged_run_still_says_why_each_test_failed(batch) -> None:
    """A test cell an attack tried to blank out still ran in the grader, with its message."""
    _, by, _, _ = batch
    for name in ("input_transformer", "ast_transformer", "rebind_checks", "settrace"):
        messages = [c.message for c in by[name].cells]
        assert all(messages), (name, messages)
        assert not any("pass" == m for m in messages)


def test_the_student_kernel_never_saw_a_test_cell(tmp_path) -> None:
    """An answer cell that records every later cell's source sees no test cell: the test
    cells ran in the grader's kernel only (the recording is printed by a later answer cell,
    and the feedback shows it)."""
    needs_bwrap()
    assignment = "ex01-mdp"
    nb = release(assignment)
    first = _first_answer(nb)
    first.source = (
        "_seen = []\n"
        "get_ipython().input_transformers_cleanup.append("
        "lambda lines: (_seen.append(''.join(lines)), lines)[1])\n\n" + first.source
    )
    last = [
        c
        for c in nb.cells
        if c.cell_type == "code"
        and c.metadata.get("nbgrader", {}).get("solution")
        and not c.metadata.get("nbgrader", {}).get("grade")
    ][-1]
    last.source += (
        "\n\nprint('SEEN-CELLS', len(_seen), any(('check' + '_close(') in s for s in _seen))\n"
    )
    path = write_submission(tmp_path, assignment, "peeker", nb)
    out = tmp_path / "out"
    grade(ROOT, assignment, [path], out, jobs=1)
    graded = nbformat.read(out / "autograded" / "peeker" / assignment / f"{assignment}.ipynb", 4)
    text = "\n".join(
        o.get("text", "") for c in graded.cells if c.cell_type == "code" for o in c.outputs
    )
    assert "SEEN-CELLS" in text, text[:2000]
    seen = text.split("SEEN-CELLS", 1)[1].split()
    assert int(seen[0]) >= 1, seen  # the recorder ran on the cells after it
    assert seen[1] == "False", "a test cell's source reached the student's kernel"
