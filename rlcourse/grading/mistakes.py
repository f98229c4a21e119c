"""What went wrong, by question: the failures of a class counted from its result files.

A score says how many students lost a question's points; the messages say why. Each failed
test cell's message (``message`` (:class:`~rlcourse.grading.results.CellResult`)) falls under one
cause:

- a **named mistake**: the check recognised the value returned as the one a known mistake
  produces and said so on a ``Likely mistake: ...`` line
  (:data:`~rlcourse.grading.checks.MISTAKE_PREFIX`); the cause is that mistake's text;
- a wrong value no mistake is named for (any other :class:`AssertionError`):
  :data:`WRONG_VALUE`;
- a stub left in place (:data:`NOT_ANSWERED`), a time limit (:data:`TIMED_OUT`), any other
  exception by its type (``NameError``, ``TypeError``, ...), or why the cell did not run
  (the kernel died, the notebook stopped).

:func:`tally` counts the students under each cause per test cell, most common first, and
keeps each cause's distinct first lines of message with the students who got them: a wrong
value that several students share, and that no ``wrong=`` entry names yet, is the next
mistake worth naming in the test. :func:`section_html` renders that for the summary page.
"""

from __future__ import annotations

import html
import re
from collections import defaultdict
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass

from nbformat.notebooknode import NotebookNode

from rlcourse.grading.checks import MISTAKE_PREFIX
from rlcourse.grading.notebooks import is_test_cell
from rlcourse.grading.results import StudentResult

__all__ = [
    "NOT_ANSWERED",
    "TIMED_OUT",
    "WRONG_VALUE",
    "Cause",
    "Failure",
    "QuestionTally",
    "classify",
    "question_titles",
    "section_html",
    "tally",
]

WRONG_VALUE = "wrong value (no named mistake)"
NOT_ANSWERED = "not answered (NotImplementedError)"
TIMED_OUT = "timed out"
NO_MESSAGE = "failed without a message"

#: ``Name: text`` or a bare ``Name``: how the grader writes a test cell's exception.
_EXCEPTION_RE = re.compile(r"([A-Za-z_][A-Za-z0-9_]*)(?::\s|$)")
#: The points a question heading ends with: "(2 points)", "(2 + 1 points)".
_POINTS_RE = re.compile(r"\s*\((?:[\d.]+\s*\+\s*)*[\d.]+\s+points?\)\s*$")
_HEADING_RE = re.compile(r"#{1,6}\s+(.*\S)")
#: Characters of a message line shown on the page: a numpy error can run to pages.
_SHOWN = 300


@dataclass(frozen=True)
class Failure:
    """Why one test cell failed for one student.

    Attributes
    ----------
    cause : str
        The named mistake's text, or the kind of failure (:data:`WRONG_VALUE`, an
        exception's type, ...).
    named : bool
        True when ``cause`` is a mistake the check recognised from the value returned.
    detail : str
        The message's first line (what was tested, expected and returned, or the
        exception's text); ``""`` when it would only repeat ``cause``.
    """

    cause: str
    named: bool
    detail: str


@dataclass(frozen=True)
class Cause:
    """The students whose test cell failed for one reason.

    Attributes
    ----------
    label : str
        See :attr:`Failure.cause`.
    named : bool
        See :attr:`Failure.named`.
    students : tuple of str
        The distinct students, sorted.
    messages : tuple of (str, tuple of str)
        Each distinct :attr:`Failure.detail` with the students who got it, the most common
        first.
    """

    label: str
    named: bool
    students: tuple[str, ...]
    messages: tuple[tuple[str, tuple[str, ...]], ...]


@dataclass(frozen=True)
class QuestionTally:
    """What went wrong in one test cell across the class.

    Attributes
    ----------
    grade_id : str
        The test cell's nbgrader id.
    ran : int
        Students with a result for this cell (their notebook ran).
    failed : int
        Of those, the students who lost points.
    causes : tuple of Cause
        Most students first; the counts can add up to more than ``failed`` only if a
        student has two results for one cell.
    """

    grade_id: str
    ran: int
    failed: int
    causes: tuple[Cause, ...]


def _first_line(text: str) -> str:
    return text.strip().splitlines()[0].strip() if text.strip() else ""


def classify(message: str) -> Failure:
    """Say why a test cell failed, from the message the grader recorded for it.

    Parameters
    ----------
    message : str
        A failed cell's ``message`` (:class:`~rlcourse.grading.results.CellResult`): its exception
        as ``Name: text`` or one of the grader's own sentences (a time limit, a stopped
        notebook).

    Returns
    -------
    Failure
    """
    text = message.strip()
    if not text:
        return Failure(NO_MESSAGE, False, "")
    first = _first_line(text)
    # The named mistake is the last part of the message and a hint may span lines: take all
    # that follows the marker, with its line breaks folded.
    for i, line in enumerate(text.splitlines()):
        if line.startswith(MISTAKE_PREFIX):
            rest = [line[len(MISTAKE_PREFIX) :], *text.splitlines()[i + 1 :]]
            mistake = " ".join(" ".join(rest).split())
            if mistake:
                return Failure(mistake, True, _strip_name(first))
    if text.startswith("timed out"):
        return Failure(TIMED_OUT, False, "")
    own = re.search(r"OwnWorkError: .*?; (rlcourse[\w.]+) is not available", text)
    if own:  # the course's implementation called instead of the student's own
        return Failure(f"called the course's own {own.group(1)} instead of writing it", True, "")
    match = _EXCEPTION_RE.match(text)
    if text.startswith("NotImplementedError"):
        # the release's stub raises it bare; a text of the student's own is worth keeping
        bare = match is None or text in ("NotImplementedError", "NotImplementedError:")
        return Failure(NOT_ANSWERED, False, "" if bare or "not answered" in first else first)
    if match is None:  # the grader's own sentence: the kernel died, the notebook stopped
        # "the notebook stopped running: <its error>" is one cause whatever the error was
        head, sep, _ = first.partition(": ")
        return Failure(head, False, first) if sep else Failure(first, False, "")
    if match.group(1) == "AssertionError":
        return Failure(WRONG_VALUE, False, _strip_name(first))
    return Failure(match.group(1), False, first)


def _strip_name(line: str) -> str:
    """An assertion's line without ``AssertionError:``: the check's own sentence."""
    name, sep, rest = line.partition(": ")
    return rest.strip() if sep and name == "AssertionError" else line


def _ranked(groups: Mapping[str, set[str]]) -> list[tuple[str, tuple[str, ...]]]:
    return sorted(
        ((key, tuple(sorted(who))) for key, who in groups.items()),
        key=lambda item: (-len(item[1]), item[0]),
    )


def tally(results: Iterable[StudentResult], grade_ids: Sequence[str] = ()) -> list[QuestionTally]:
    """Count, per test cell, the students under each cause of failure.

    Parameters
    ----------
    results : iterable of StudentResult
        One assignment's results, one per student; a result without cells (a file that
        could not be run) counts in no question.
    grade_ids : sequence of str
        The test cells in the order to report them (the notebook's); cells found only in
        ``results`` (an exercise changed since they were graded) follow, sorted.

    Returns
    -------
    list of QuestionTally
        One per test cell, also those nobody failed.
    """
    ran: dict[str, set[str]] = defaultdict(set)
    failed: dict[str, set[str]] = defaultdict(set)
    # grade id -> cause -> detail -> students
    found: dict[str, dict[tuple[str, bool], dict[str, set[str]]]] = defaultdict(
        lambda: defaultdict(lambda: defaultdict(set))
    )
    for result in results:
        for cell in result.cells:
            ran[cell.grade_id].add(result.student)
            if cell.score >= cell.max_score:
                continue
            failed[cell.grade_id].add(result.student)
            why = classify(cell.message)
            found[cell.grade_id][(why.cause, why.named)][why.detail].add(result.student)
    order = list(dict.fromkeys(grade_ids))
    order += sorted(set(ran) - set(order))
    tallies = []
    for gid in order:
        causes = []
        for (label, named), details in found.get(gid, {}).items():
            students = set().union(*details.values())
            causes.append(Cause(label, named, tuple(sorted(students)), tuple(_ranked(details))))
        causes.sort(key=lambda c: (-len(c.students), not c.named, c.label))
        tallies.append(QuestionTally(gid, len(ran[gid]), len(failed[gid]), tuple(causes)))
    return tallies


def question_titles(nb: NotebookNode) -> dict[str, str]:
    """Each test cell's question: the last markdown heading above it, without its points.

    Parameters
    ----------
    nb : NotebookNode
        The exercise's source notebook.

    Returns
    -------
    dict
        Test cell grade id to title; a test cell with no heading above it is left out.
    """
    titles: dict[str, str] = {}
    heading = ""
    for cell in nb.cells:
        if cell.cell_type == "markdown":
            for line in cell.source.splitlines():
                match = _HEADING_RE.fullmatch(line.strip())
                if match:
                    heading = _POINTS_RE.sub("", match.group(1)) or match.group(1)
        elif is_test_cell(cell) and heading:
            titles[cell.metadata.nbgrader["grade_id"]] = heading
    return titles


def _students(n: int) -> str:
    return f"{n} student" if n == 1 else f"{n} students"


def _shown(line: str) -> str:
    return line if len(line) <= _SHOWN else line[: _SHOWN - 1] + "…"


def _cause_html(cause: Cause) -> str:
    label = html.escape(cause.label)
    label = label if cause.named else f"<em>{label}</em>"
    shared = len(cause.messages[0][1]) if cause.messages else 0
    if cause.label == WRONG_VALUE and shared > 1:
        # the same wrong answer from several students is a mistake waiting for a name
        label += f" ({shared} of them the same wrong answer)"
    parts = [f"<li><details><summary>{_students(len(cause.students))}: {label}</summary><ul>"]
    for detail, who in cause.messages:
        said = f"<code>{html.escape(_shown(detail))}</code> — " if detail else ""
        parts.append(f"<li>{said}{_students(len(who))}: {html.escape(', '.join(who))}</li>")
    return "".join(parts) + "</ul></details></li>"


def section_html(
    tallies: Sequence[QuestionTally], titles: Mapping[str, str], *, not_run: int = 0
) -> str:
    """The summary page's "What went wrong, by question" section (escaped HTML, no script).

    Parameters
    ----------
    tallies : sequence of QuestionTally
        From :func:`tally`.
    titles : mapping of str to str
        Grade id to the question's title (:func:`question_titles`); a cell without one is
        titled by its grade id.
    not_run : int
        Submissions that could not be run at all; they are in no question's counts.

    Returns
    -------
    str
    """
    parts = [
        '<section class="mistakes"><h2>What went wrong, by question</h2>'
        "<p>Each test cell's failures by cause, the most students first; open one to see "
        "the messages and the students. A named mistake is one the test recognised from "
        "the value returned (a <code>wrong=[(value, hint)]</code> of its check). A wrong "
        "value that several students share but no <code>wrong=</code> names yet is a "
        "candidate for one.</p>"
    ]
    if not_run:
        what = "1 submission" if not_run == 1 else f"{not_run} submissions"
        parts.append(
            f"<p>{what} did not run at all and {'is' if not_run == 1 else 'are'} counted in "
            "no question (see the notes below).</p>"
        )
    for t in tallies:
        title = titles.get(t.grade_id)
        head = f"<code>{html.escape(t.grade_id)}</code>"
        if title:
            head = f"{html.escape(title)} ({head})"
        if not t.failed:
            verdict = f"All {_students(t.ran)} passed." if t.ran else "No notebook reached it."
        else:
            verdict = f"{t.failed} of {_students(t.ran)} lost points."
        causes = "".join(_cause_html(c) for c in t.causes)
        parts.append(f"<h3>{head}</h3><p>{verdict}</p>{f'<ul>{causes}</ul>' if causes else ''}")
    return "".join(parts) + "</section>"
