"""Who handed in what: a submission's identity comes from how it was collected.

A file is attributed by its *name* (``<assignment>--<student>.ipynb``, what ``rlcourse submit``
writes) or by its *place* (``<student>/<assignment>/<assignment>.ipynb``, what nbgrader's
``collect`` gathers from the exchange, with its ``timestamp.txt``). What the notebook says about
itself (the ``rlcourse`` metadata) is something a student can edit: it is compared, and a
mismatch is reported, but it never decides whose grade a file is.

Two files for one student: the newest by submission time (the exchange's timestamp, else the
time ``rlcourse submit`` wrote into the file, else the file's modification time) is graded; the
other is named in the report and left alone.
"""

from __future__ import annotations

import json
import re
from dataclasses import dataclass, field
from datetime import UTC, datetime
from pathlib import Path

import dateutil.parser
import dateutil.tz

from rlcourse.grading.notebooks import METADATA_KEY
from rlcourse.grading.roster import Member, match, suggestion
from rlcourse.grading.submit import student_from_filename, valid_student_id


@dataclass
class Submission:
    """One file to grade, with the identity its collection gives it."""

    student: str
    path: Path
    submitted_at: str
    notes: list[str] = field(default_factory=list)


def parse_utc(text: str) -> datetime:
    """A time stamp as a naive UTC datetime, read as nbgrader reads one.

    nbgrader's ``utils.parse_utc`` (the exchange's ``2026-03-01 12:00:00.5 UTC``, or
    anything dateutil reads), kept here because importing it imports all of nbgrader, seconds
    that a re-run with nothing to do should not pay.
    """
    parts = text.split(" ")
    if len(parts) == 3:
        zone: object = parts[2]
        try:
            zone = int(parts[2])
        except ValueError:
            zone = dateutil.tz.gettz(parts[2])
        stamp = dateutil.parser.parse(" ".join([*parts[:2], "TZ"]), tzinfos={"TZ": zone})
    else:
        stamp = dateutil.parser.parse(text)
    if stamp.tzinfo is not None:
        stamp = (stamp - stamp.utcoffset()).replace(tzinfo=None)
    return stamp


def _metadata(path: Path) -> dict:
    """The notebook's ``rlcourse`` metadata, read as plain JSON (a full notebook read, with
    schema validation, costs 30 times as much and is done later, for the files graded)."""
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
        return dict(data["metadata"].get(METADATA_KEY, {}) or {})
    except Exception:  # an unreadable file is graded (to 0) with its reason later
        return {}


def _iso(value: object) -> str:
    try:
        return parse_utc(str(value).strip()).replace(tzinfo=UTC).isoformat(timespec="seconds")
    except Exception:  # a stamp we cannot read counts as no stamp
        return ""


def _collected_student(path: Path, assignment: str) -> str | None:
    """``<student>/<assignment>/<assignment>.ipynb`` (nbgrader's submitted/ layout)."""
    if path.name == f"{assignment}.ipynb" and path.parent.name == assignment:
        return path.parent.parent.name or None
    return None


def expand(paths: list[Path], assignment: str) -> list[Path]:
    """Files given on the command line; a folder stands for the collected notebooks in it."""
    files: list[Path] = []
    for path in paths:
        if path.is_dir():
            files += sorted(path.glob(f"*/{assignment}/{assignment}.ipynb"))
            # as rlcourse submit names them, or as an LMS hands them back (a prefix of its own)
            files += sorted(path.glob(f"*{assignment}--*.ipynb"))
        else:
            files.append(path)
    return files


_COPY_RE = re.compile(r" \(\d+\)$")


def _downloaded_student(path: Path, assignment: str) -> str | None:
    """The id in a hand-in's name as an LMS or a browser gives it back: what follows
    ``<assignment>--`` anywhere in the name (Canvas and Moodle put the student's name and
    numbers before it), without the `` (1)`` of a second download."""
    marker = f"{assignment}--"
    if path.suffix != ".ipynb" or marker not in path.stem:
        return None
    return _COPY_RE.sub("", path.stem.rsplit(marker, 1)[1]).strip() or None


def identify(path: Path, assignment: str) -> tuple[Submission | None, str]:
    """The submission a file is, or ``None`` and why it belongs to nobody."""
    student = (
        student_from_filename(path, assignment)
        or _collected_student(path, assignment)
        or _downloaded_student(path, assignment)
    )
    if student and not valid_student_id(student):
        student = _downloaded_student(path, assignment)
    if not student or not valid_student_id(student):
        return None, (
            f"{path}: no student id in its name or folder (expected {assignment}--ID.ipynb, "
            f"or ID/{assignment}/{assignment}.ipynb as nbgrader's collect writes)"
        )
    notes: list[str] = []
    stamp = ""
    stamp_file = path.parent / "timestamp.txt"
    if _collected_student(path, assignment) and stamp_file.is_file():
        stamp = _iso(stamp_file.read_text(encoding="utf-8", errors="replace"))
    meta = _metadata(path)
    claimed = meta.get("student")
    if claimed and str(claimed) != student:
        notes.append(
            f"the notebook's metadata names student {str(claimed)!r}; it was graded as "
            f"{student!r}, whose file it is"
        )
    named = meta.get("assignment")
    if named and str(named) != assignment:
        notes.append(
            f"the notebook's metadata says assignment {str(named)!r}; it was graded as "
            f"{assignment!r}, as it was handed in (its cells decide whether it is one)"
        )
    stamp = stamp or _iso(meta.get("submitted_at", ""))
    if not stamp:
        stamp = datetime.fromtimestamp(path.stat().st_mtime, UTC).isoformat(timespec="seconds")
    return Submission(student, path, stamp, notes), ""


def choose(
    paths: list[Path], assignment: str, roster: dict[str, Member] | None = None
) -> tuple[list[Submission], list[str], list[str]]:
    """Attribute ``paths``; return the submissions to grade (one per student, in order of
    student id), the files that belong to nobody (or, with a ``roster``, to nobody on it),
    and what was decided about duplicates."""
    chosen: dict[str, Submission] = {}
    others: dict[str, list[Submission]] = {}
    problems: list[str] = []
    for path in expand(paths, assignment):
        sub, why = identify(path, assignment)
        if sub is None:
            problems.append(why)
            continue
        if roster is not None:
            member = match(sub.student, roster)
            if member is None:
                problems.append(
                    f"{path}: student {sub.student!r} is not on the roster"
                    f"{suggestion(sub.student, roster)}; not graded (rename the file, or add "
                    "the student to the roster)"
                )
                continue
            sub.student = member
        old = chosen.get(sub.student)
        if old is None:
            chosen[sub.student] = sub
            continue
        newer, older = (sub, old) if sub.submitted_at > old.submitted_at else (old, sub)
        chosen[sub.student] = newer
        others.setdefault(sub.student, []).append(older)
    decisions = []
    for student, older in others.items():
        kept = chosen[student]
        for sub in older:
            line = (
                f"{student}: two submissions; graded {kept.path} (submitted {kept.submitted_at}), "
                f"kept {sub.path} (submitted {sub.submitted_at}) on record, not graded"
            )
            decisions.append(line)
            kept.notes.append(
                f"you handed in more than one file; the newest ({kept.path.name}, "
                f"{kept.submitted_at}) was graded"
            )
    return [chosen[s] for s in sorted(chosen)], problems, decisions
