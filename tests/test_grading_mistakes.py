"""What the instructor learns: a class's failures counted per question, by named mistake and
by kind of failure, and shown on the summary page."""

from __future__ import annotations

from html.parser import HTMLParser
from pathlib import Path

import pytest

from rlcourse.grading.checks import NONE_HINT, check_close
from rlcourse.grading.mistakes import (
    NOT_ANSWERED,
    TIMED_OUT,
    WRONG_VALUE,
    classify,
    question_titles,
    section_html,
    tally,
)
from rlcourse.grading.notebooks import read_notebook
from rlcourse.grading.results import CellResult, StudentResult, result_path, save_result
from tests.conftest import ROOT

A = "ex01-mdp"
OFF_BY_ONE = "the first reward is not discounted: R_1 gets gamma**0 = 1"
WHAT = "discounted_return([1, 1, 1], gamma=0.9)"


def _failed(check, *args, **kwargs) -> str:  # noqa: ANN001 -- a check of rlcourse.grading.checks
    """The message the grader records for a test cell that failed ``check``."""
    with pytest.raises(AssertionError) as err:
        check(*args, **kwargs)
    return f"AssertionError: {err.value}"


def _named() -> str:
    return _failed(
        check_close, 2.439, 2.71, what=WHAT, hint="discount", wrong=[(2.439, OFF_BY_ONE)]
    )


def _unnamed(got: float) -> str:
    return _failed(check_close, got, 2.71, what=WHAT, hint="discount", wrong=[(2.439, OFF_BY_ONE)])


def _student(name: str, **messages: str) -> StudentResult:
    """A graded student: every test cell of ``messages`` failed with that message (""
    passes), worth 2 points each."""
    cells = [CellResult(gid, 0.0 if msg else 2.0, 2.0, msg) for gid, msg in messages.items()]
    score = sum(c.score for c in cells)
    return StudentResult(name, Path(f"{name}.ipynb"), score, 2.0 * len(cells), cells, graded=True)


def test_every_kind_of_message_gets_its_cause() -> None:
    named = classify(_named())
    assert (named.cause, named.named) == (OFF_BY_ONE, True)
    assert named.detail.startswith(f"{WHAT}: expected 2.71, got 2.439")
    # the general hint is advice, not a diagnosis
    assert classify(_unnamed(3.0)).cause == WRONG_VALUE
    assert not classify(_unnamed(3.0)).named
    # a function that returned nothing is a mistake the checks recognise, named as such
    none = classify(_failed(check_close, None, 2.71, what=WHAT, hint="discount"))
    assert (none.cause, none.named) == (NONE_HINT, True)
    assert classify("AssertionError").cause == WRONG_VALUE  # a bare `assert`
    for message, cause in [
        ("NotImplementedError (not answered yet)", NOT_ANSWERED),
        ("timed out (an infinite loop, or far too slow?)", TIMED_OUT),
        ("NameError: name 'gamma' is not defined", "NameError"),
        ("ValueError: operands could not be broadcast together", "ValueError"),
        ("did not run to the end", "did not run to the end"),
        ("the notebook stopped running: RuntimeError: boom", "the notebook stopped running"),
    ]:
        got = classify(message)
        assert (got.cause, got.named) == (cause, False), message
    # the error's text is kept for the page, unless it would repeat the cause
    assert classify("NameError: name 'gamma' is not defined").detail.endswith("not defined")
    assert classify("NotImplementedError (not answered yet)").detail == ""


def test_a_named_mistake_spanning_lines_is_one_cause() -> None:
    message = "AssertionError: G: expected 1, got 2.\nLikely mistake: the max is over\nthe actions"
    assert classify(message).cause == "the max is over the actions"


def test_tally_counts_students_per_question_most_common_first() -> None:
    results = [
        _student("s1", test_a=_named(), test_b="NameError: name 'np' is not defined"),
        _student("s2", test_a=_named(), test_b="NameError: name 'np' is not defined"),
        _student("s3", test_a=_named(), test_b="NameError: name 'gamma' is not defined"),
        _student("s4", test_a=_unnamed(3.0), test_b=""),
        _student("s5", test_a=_unnamed(3.0), test_b="NotImplementedError (not answered yet)"),
        _student(
            "s6", test_a=_unnamed(2.0), test_b="timed out (an infinite loop, or far too slow?)"
        ),
        _student("s7", test_a="", test_b=""),
        # a file that could not be run: no cells, in no question
        StudentResult("s8", Path("s8.ipynb"), notes=["not a notebook"]),
    ]
    by_id = {t.grade_id: t for t in tally(results, ["test_a", "test_b", "test_c"])}
    assert list(by_id) == ["test_a", "test_b", "test_c"]

    a = by_id["test_a"]
    assert (a.ran, a.failed) == (7, 6)
    assert [(c.label, c.named, c.students) for c in a.causes] == [
        (OFF_BY_ONE, True, ("s1", "s2", "s3")),
        (WRONG_VALUE, False, ("s4", "s5", "s6")),
    ]
    # the wrong value two students share comes first: the next mistake worth naming
    unnamed = a.causes[1].messages
    assert [who for _, who in unnamed] == [("s4", "s5"), ("s6",)]
    assert "got 3 " in unnamed[0][0] and "got 2 " in unnamed[1][0]
    shown = "".join(_page(section_html([a], {})).text)
    assert f"3 students: {WRONG_VALUE} (2 of them the same wrong answer)" in shown

    b = by_id["test_b"]
    assert (b.ran, b.failed) == (7, 5)
    assert [(c.label, len(c.students)) for c in b.causes] == [
        ("NameError", 3),
        (NOT_ANSWERED, 1),
        (TIMED_OUT, 1),
    ]
    assert [(text, len(who)) for text, who in b.causes[0].messages] == [
        ("NameError: name 'np' is not defined", 2),
        ("NameError: name 'gamma' is not defined", 1),
    ]
    # a test cell no notebook reached, and one only the results know (the exercise changed)
    assert (by_id["test_c"].ran, by_id["test_c"].causes) == (0, ())
    old = tally([_student("s1", test_gone="ValueError: x")], ["test_a"])
    assert [t.grade_id for t in old] == ["test_a", "test_gone"]


def test_a_student_counts_once_per_cause() -> None:
    twice = _student("s1", test_a=_named())
    twice.cells.append(CellResult("test_a", 0.0, 2.0, _named()))  # a cell graded twice
    (t,) = tally([twice, _student("s2", test_a=_named())], ["test_a"])
    assert (t.ran, t.failed, [len(c.students) for c in t.causes]) == (2, 2, [2])


def test_titles_are_the_question_headings_of_the_exercise() -> None:
    titles = question_titles(read_notebook(ROOT / "solutions" / A / f"{A}.ipynb"))
    assert titles["test_discounted_return"] == "1. The discounted return"
    assert titles["test_mc_value_estimate"] == "4. A Monte-Carlo value estimate"
    assert len(titles) == 4


class _Page(HTMLParser):
    """The tags and the text of a page."""

    def __init__(self) -> None:
        super().__init__()
        self.tags: list[str] = []
        self.text: list[str] = []

    def handle_starttag(self, tag: str, attrs: list) -> None:
        self.tags.append(tag)

    def handle_data(self, data: str) -> None:
        self.text.append(data)


def _page(html_text: str) -> _Page:
    page = _Page()
    page.feed(html_text)
    return page


def test_section_lists_causes_under_question_titles_escaped() -> None:
    results = [
        _student("s1", test_a=_named()),
        _student("s2", test_a=_named()),
        _student("<b>s3</b>", test_a="TypeError: can't multiply <script>alert(1)</script>"),
    ]
    html_text = section_html(
        tally(results, ["test_a", "test_b"]), {"test_a": "1. Returns & <discounts>"}, not_run=1
    )
    page = _page(html_text)
    text = "".join(page.text)
    assert "What went wrong, by question" in text
    assert "1. Returns & <discounts> (test_a)" in text
    assert f"2 students: {OFF_BY_ONE}" in text
    assert f"{WHAT}: expected 2.71, got 2.439" in text, "each cause's messages are shown"
    assert "1 student: TypeError" in text
    assert "3 of 3 students lost points." in text
    assert "1 submission did not run at all" in text
    assert "test_b" in text and "No notebook reached it." in text
    assert "script" not in page.tags and "b" not in page.tags, "student text is escaped"
    assert "<script>" in text and "<b>s3</b>" in text
    assert text.index(OFF_BY_ONE) < text.index("TypeError"), "the most common first"


def _gradebook(out: Path, results: list[StudentResult]) -> str:
    """A gradebook holding ``results`` for ex01-mdp, as ``rlcourse grade`` records them."""
    from nbgrader.api import Gradebook

    from rlcourse.grading.grade import _record
    from rlcourse.grading.late import LatePolicy
    from rlcourse.grading.notebooks import test_cells
    from rlcourse.grading.release import create_gradebook

    create_gradebook(out / "gradebook.db")
    url = f"sqlite:///{out / 'gradebook.db'}"
    source = read_notebook(ROOT / "solutions" / A / f"{A}.ipynb")
    with Gradebook(url) as gb:
        gb.add_assignment(A)
        gb.add_notebook(A, A)
        for c in test_cells(source):
            nbg = c.metadata.nbgrader
            gb.add_grade_cell(
                nbg["grade_id"], A, A, max_score=float(nbg["points"]), cell_type="code"
            )
        for r in results:
            save_result(result_path(out, A, r.student), r)
            _record(gb, A, r, LatePolicy())
    return url


# nbgrader's own session warnings (`rlcourse grade` silences them the same way)
@pytest.mark.filterwarnings("ignore:Object of type")
def test_the_summary_page_says_what_went_wrong_by_question(tmp_path: Path) -> None:
    from rlcourse.grading.reports import write_reports

    full = {
        "test_discounted_return": "",
        "test_recycling_robot": "",
        "test_epsilon_soft_policy": "",
        "test_mc_value_estimate": "",
    }
    results = [_student(f"s{i}", **{**full, "test_discounted_return": _named()}) for i in range(3)]
    results.append(_student("s3", **{**full, "test_recycling_robot": "NameError: name 'P'"}))
    results.append(_student("s4", **full))
    results.append(StudentResult("s5", Path("s5.ipynb"), notes=["s5.ipynb: not a notebook"]))
    import shutil

    from rlcourse.grading.late import LatePolicy
    from rlcourse.grading.results import snapshot_path

    url = _gradebook(tmp_path, results)
    snapshot = snapshot_path(tmp_path, A, "source")
    snapshot.parent.mkdir(parents=True)
    shutil.copyfile(ROOT / "solutions" / A / f"{A}.ipynb", snapshot)
    write_reports(tmp_path, A, ROOT, url, policy=LatePolicy(), decisions=[], problems=[])
    summary = (tmp_path / f"summary-{A}.html").read_text(encoding="utf-8")
    text = "".join(_page(summary).text)
    section = text[text.index("What went wrong, by question") : text.index("Submissions with")]
    assert "1. The discounted return (test_discounted_return)" in section
    assert f"3 students: {OFF_BY_ONE}" in section
    assert "2. The arrays of a small MDP (test_recycling_robot)1 of 5 students" in section
    assert "1 student: NameError" in section
    assert "All 5 students passed." in section  # the questions nobody failed are said to be so
    assert "1 submission did not run at all" in section
    assert "<script" not in summary and "http" not in summary
