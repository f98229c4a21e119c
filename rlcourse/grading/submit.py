"""``rlcourse submit``: pack a student's notebook into the one file they hand in.

The file is the notebook itself, named ``<assignment>--<student>.ipynb``; ``rlcourse grade``
takes the student from that name (the upload's name, as the course collected it). The
assignment, student id and submission time are also written into its metadata: the time
picks the newest of two files, and a student id there that differs from the name is
reported, never obeyed (nbgrader's ``zip_collect`` mis-parses some time stamps, so the time
travels inside the file).

A file of that name already there is an earlier hand-in: it is kept unless the student asks
for it to be replaced (``replace``). It is not renamed beside the new one: a folder of hand-ins
is graded by the ``<assignment>--*.ipynb`` glob, so any second name of that form would be
graded as another student. A blank or failing notebook is still written; the command says so
(:func:`unanswered`, and the visible tests run by ``rlcourse check``'s own code).
"""

from __future__ import annotations

import json
import re
from dataclasses import dataclass
from datetime import UTC, datetime
from pathlib import Path

import nbformat
from nbformat.notebooknode import NotebookNode

from rlcourse.grading.course import find_root
from rlcourse.grading.errors import UserError
from rlcourse.grading.notebooks import METADATA_KEY, read_notebook, require_assignment_notebook

_STUDENT_RE = re.compile(r"^[A-Za-z0-9][A-Za-z0-9_.@+-]{0,127}$")
#: The line the release puts in every answer cell; a student's own ``raise
#: NotImplementedError("...")`` with a message of theirs is an answer, not this.
_PLACEHOLDER_RE = re.compile(r"^[ \t]*raise NotImplementedError(\(\))?[ \t]*(#.*)?$", re.M)


def valid_student_id(student: str) -> bool:
    """Ids are letters, digits, ``_``, ``.``, ``-``, ``@`` and ``+`` (they become folder names;
    e-mail logins are ids too)."""
    return bool(_STUDENT_RE.match(student)) and ".." not in student


def student_from_filename(path: Path, assignment: str) -> str | None:
    """The student id of a file named ``<assignment>--<student>.ipynb``, else ``None``."""
    prefix = f"{assignment}--"
    if path.name.startswith(prefix) and path.suffix == ".ipynb":
        return path.stem[len(prefix) :] or None
    return None


@dataclass
class HandIn:
    """A hand-in file about to be written: the student's notebook, whose it is, where it goes,
    and when the earlier hand-in it replaces was written (``None``: there is none)."""

    notebook: NotebookNode
    assignment: str
    student: str
    dest: Path
    replaces: str | None = None


def prepare(
    path: Path,
    student: str | None,
    out: Path | None = None,
    *,
    replace: bool = False,
    course: Path | None = None,
) -> HandIn:
    """Check everything that can stop a hand-in, before any test runs.

    Raises
    ------
    UserError
        No or an invalid student id; ``path`` is not an exercise notebook; or the hand-in
        file exists and ``replace`` is False (the earlier hand-in is kept).
    """
    if not student or not student.strip():
        raise UserError("a student id is needed: rlcourse submit NOTEBOOK --student ID")
    student = student.strip()
    if not valid_student_id(student):
        raise UserError(
            f"student id {student!r} is not valid: use letters, digits, '_', '.' or '-'"
        )
    nb = read_notebook(path)
    assignment = require_assignment_notebook(nb, find_root(path.parent, given=course), path, None)
    dest = (out or Path.cwd()) / f"{assignment}--{student}.ipynb"
    earlier = None
    if dest.exists():
        earlier = written_at(dest)
        if not replace:
            raise UserError(
                f"{dest} exists: your earlier hand-in (written {earlier}) is kept; add "
                f"--replace to replace it, or --out DIR to write the new one elsewhere"
            )
    return HandIn(nb, assignment, student, dest, earlier)


def write(hand_in: HandIn) -> Path:
    """Write the hand-in file, stamped with the time now, and return its path."""
    nb = hand_in.notebook
    nb.metadata[METADATA_KEY] = {
        "assignment": hand_in.assignment,
        "student": hand_in.student,
        "submitted_at": datetime.now(UTC).isoformat(timespec="seconds"),
    }
    hand_in.dest.parent.mkdir(parents=True, exist_ok=True)
    nbformat.write(nb, hand_in.dest)
    return hand_in.dest


def submit(
    path: Path, student: str | None, out: Path | None = None, *, replace: bool = False
) -> Path:
    """Write the hand-in file for the notebook at ``path`` and return its path."""
    return write(prepare(path, student, out, replace=replace))


def written_at(path: Path) -> str:
    """When the hand-in at ``path`` was written: the time inside it, else the file's time."""
    try:
        meta = json.loads(path.read_text(encoding="utf-8"))["metadata"][METADATA_KEY]
        return str(meta["submitted_at"])
    except Exception:  # not one of ours, or damaged: the file system still knows
        stamp = datetime.fromtimestamp(path.stat().st_mtime, UTC)
        return stamp.isoformat(timespec="seconds")


def unanswered(nb: NotebookNode) -> list[str]:
    """The grade ids of the answer cells that still hold the release's
    ``raise NotImplementedError()``, in notebook order."""
    found = []
    for cell in nb.cells:
        meta = cell.get("metadata", {}).get("nbgrader", {})
        if cell.cell_type != "code" or not meta.get("solution"):
            continue
        if _PLACEHOLDER_RE.search(cell.source):
            found.append(str(meta.get("grade_id")))
    return found
