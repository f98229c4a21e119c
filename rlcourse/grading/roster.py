"""The class list: who should hand in, with names and e-mails for the LMS exports.

``rlcourse grade ... --roster FILE`` reads a CSV as an LMS exports it: a header row and one row
per student, with an id column (``id``, ``student``, ``login``, ``username``, ``sis login id``
or ``e-mail``: the first found), and, if present, ``name`` (or ``first name`` and ``last
name``) and ``email``. The roster is kept with the grading state (``<out>/roster.csv``) and used
by later runs until another is given. With a roster, a student who handed in nothing gets a row
with 0 and "no submission", and a file whose id is not on it is named and not graded.
"""

from __future__ import annotations

import csv
import difflib
import io
import shutil
from dataclasses import dataclass
from pathlib import Path

from rlcourse.grading.errors import UserError
from rlcourse.grading.submit import valid_student_id

ID_COLUMNS = ("id", "student", "student id", "login", "login id", "username", "sis login id")
EMAIL_COLUMNS = ("email", "e-mail", "mail", "email address")


@dataclass(frozen=True)
class Member:
    """One student on the roster."""

    id: str
    name: str = ""
    email: str = ""

    @property
    def first_last(self) -> tuple[str, str]:
        first, _, last = self.name.rpartition(" ")
        return (first, last) if first else (self.name, "")


def read_roster(path: Path) -> dict[str, Member]:
    """The roster at ``path`` by student id; a :class:`UserError` naming the line at fault."""
    try:
        text = path.read_text(encoding="utf-8-sig")
    except OSError as err:
        raise UserError(f"--roster {path}: {err.strerror or err}") from None
    rows = list(csv.reader(io.StringIO(text)))
    if not rows:
        raise UserError(f"--roster {path} is empty: it needs a header row (id,name,email)")
    header = [h.strip().lower() for h in rows[0]]

    def column(names: tuple[str, ...]) -> int | None:
        return next((header.index(n) for n in names if n in header), None)

    ident = column(ID_COLUMNS) if column(ID_COLUMNS) is not None else column(EMAIL_COLUMNS)
    if ident is None:
        raise UserError(
            f"--roster {path}: no id column in its header {rows[0]} (name one of: "
            f"{', '.join(ID_COLUMNS)}, or email)"
        )
    name, email = column(("name", "student name", "full name")), column(EMAIL_COLUMNS)
    first, last = column(("first name", "first")), column(("last name", "last", "surname"))
    members: dict[str, Member] = {}
    for number, row in enumerate(rows[1:], start=2):
        if not any(cell.strip() for cell in row):
            continue

        def get(i: int | None, row: list[str] = row) -> str:
            return row[i].strip() if i is not None and i < len(row) else ""

        sid = get(ident)
        if not valid_student_id(sid):
            raise UserError(f"--roster {path}, line {number}: {sid!r} is not a usable student id")
        if sid in members:
            raise UserError(f"--roster {path}, line {number}: student {sid!r} is listed twice")
        full = get(name) or " ".join(p for p in (get(first), get(last)) if p)
        members[sid] = Member(sid, full, get(email))
    if not members:
        raise UserError(f"--roster {path} lists no students")
    return members


def kept_roster(out: Path, given: Path | None) -> dict[str, Member] | None:
    """The roster for this run: ``given`` (then kept in ``out``), else the one kept there."""
    kept = out / "roster.csv"
    if given is not None:
        members = read_roster(given)
        if given.resolve() != kept.resolve():
            shutil.copyfile(given, kept)
        return members
    return read_roster(kept) if kept.is_file() else None


def match(student: str, roster: dict[str, Member]) -> str | None:
    """The roster id a file's id stands for: itself, or itself without the ``-1`` an LMS adds
    to a resubmission; ``None`` when neither is on the roster."""
    if student in roster:
        return student
    base, dash, number = student.rpartition("-")
    if dash and number.isdigit() and base in roster:
        return base
    return None


def suggestion(student: str, roster: dict[str, Member]) -> str:
    close = difflib.get_close_matches(student, list(roster), n=1)
    return f" (did you mean {close[0]!r}?)" if close else ""
