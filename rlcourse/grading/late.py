"""Late work: the due date and the penalty of one assignment, kept with its grading state.

``rlcourse grade --due 2026-03-01T23:59+01:00 --late-penalty 10 --late-zero-after 3`` stores
the policy in ``<out>/results/<assignment>/policy.json``; every later run applies it until new
values are given, so a re-run without the options never blanks the late marks. Dates are ISO
8601 only (``03/01/2026`` is refused: month or day first?); one without a zone is UTC, and a date
alone means the end of that day; the policy as understood is printed.

The penalty is points off the student's score: ``late_penalty`` percent of the assignment's
maximum for each day or part of a day late, and all of it after ``zero_after`` days. It goes
into nbgrader's gradebook as the submission's ``late_submission_penalty``.
"""

from __future__ import annotations

import html
import json
import math
from dataclasses import asdict, dataclass
from datetime import UTC, datetime, time, timedelta
from pathlib import Path

from rlcourse.grading.errors import UserError
from rlcourse.grading.results import write_atomic

#: Where a student's feedback page says it was late, and what the instructor gave or wrote by
#: hand (written again on every run).
BANNER_START, BANNER_END = "<!-- rlcourse:late -->", "<!-- /rlcourse:late -->"


@dataclass(frozen=True)
class LatePolicy:
    """An assignment's due date (ISO 8601, with its zone) and penalty; empty: none."""

    due: str = ""
    late_penalty: float = 0.0  # percent of the maximum per day or part of a day
    zero_after: float | None = None  # days; later work scores 0

    @property
    def due_at(self) -> datetime | None:
        return datetime.fromisoformat(self.due) if self.due else None

    def describe(self) -> str:
        if not self.due:
            return "no due date: nothing is marked late"
        rule = (
            f"{self.late_penalty:g}% of the maximum off per day or part of a day late"
            if self.late_penalty
            else "late work is marked, with no penalty"
        )
        if self.zero_after is not None:
            rule += f"; 0 points after {self.zero_after:g} days"
        return f"due {self.due_at.isoformat(sep=' ')}; {rule}"

    def lateness(self, submitted_at: str) -> timedelta | None:
        """How late ``submitted_at`` (ISO 8601) is; ``None`` when on time or unknown."""
        if not self.due or not submitted_at:
            return None
        stamp = datetime.fromisoformat(submitted_at)
        if stamp.tzinfo is None:
            stamp = stamp.replace(tzinfo=UTC)
        late = stamp - self.due_at
        return late if late > timedelta(0) else None

    def penalty(self, score: float, max_score: float, submitted_at: str) -> float:
        """Points taken off ``score`` (never more than it)."""
        late = self.lateness(submitted_at)
        if late is None:
            return 0.0
        days = math.ceil(late / timedelta(days=1))
        if self.zero_after is not None and late > timedelta(days=self.zero_after):
            return score
        return min(score, max_score * self.late_penalty / 100 * days)


def parse_due(text: str) -> str:
    """``text`` as an ISO 8601 date and time with a zone (UTC if it gives none; a date alone
    is the end of that day); a :class:`UserError` for anything else."""
    try:
        if len(text.strip()) == 10:  # a date alone: the whole of that day counts
            day = datetime.fromisoformat(text.strip()).date()
            stamp = datetime.combine(day, time(23, 59, 59))
        else:
            stamp = datetime.fromisoformat(text.strip())
    except ValueError:
        raise UserError(
            f"--due {text!r} is not an ISO 8601 date: write e.g. 2026-03-01T23:59+01:00 "
            "(year-month-day, a time, and the zone; UTC if no zone is given)"
        ) from None
    if stamp.tzinfo is None:
        stamp = stamp.replace(tzinfo=UTC)
    return stamp.isoformat()


def _path(out: Path, assignment: str) -> Path:
    return out / "results" / assignment / "policy.json"


def current_policy(
    out: Path,
    assignment: str,
    *,
    due: str | None = None,
    late_penalty: float | None = None,
    zero_after: float | None = None,
) -> LatePolicy:
    """The policy of ``assignment``: the stored one, with the values given now replacing its
    own (and stored in their turn)."""
    path = _path(out, assignment)
    try:
        stored = LatePolicy(**json.loads(path.read_text(encoding="utf-8")))
    except (OSError, ValueError, TypeError):
        stored = LatePolicy()
    if late_penalty is not None and not 0 <= late_penalty <= 100:
        raise UserError(f"--late-penalty {late_penalty:g} is not a percentage from 0 to 100")
    if zero_after is not None and zero_after < 0:
        raise UserError(f"--late-zero-after {zero_after:g} is not a number of days >= 0")
    policy = LatePolicy(
        due=stored.due if due is None else due,
        late_penalty=stored.late_penalty if late_penalty is None else late_penalty,
        zero_after=stored.zero_after if zero_after is None else zero_after,
    )
    if (policy.late_penalty or policy.zero_after is not None) and not policy.due:
        raise UserError("a late penalty needs a due date: give --due as well")
    if policy != stored:
        write_atomic(path, json.dumps(asdict(policy), indent=1) + "\n")
    return policy


def describe_lateness(late: timedelta) -> str:
    """``late`` as a person says it (``2 days 3 h``, ``40 min``)."""
    minutes = math.ceil(late.total_seconds() / 60)
    days, rest = divmod(minutes, 24 * 60)
    hours, mins = divmod(rest, 60)
    parts = [f"{days} day{'s' if days != 1 else ''}"] if days else []
    if hours:
        parts.append(f"{hours} h")
    if mins and not days:
        parts.append(f"{mins} min")
    return " ".join(parts) or "under a minute"


def mark_feedback(page: Path, lines: list[str]) -> None:
    """Put ``lines`` (or nothing, when there are none) at the top of a feedback page, in place
    of what an earlier run put there."""
    try:
        body = page.read_text(encoding="utf-8")
    except OSError:
        return
    start, end = body.find(BANNER_START), body.find(BANNER_END)
    if start >= 0 and end > start:
        body = body[:start] + body[end + len(BANNER_END) :]
    if lines:
        paragraphs = "".join(f"<p>{html.escape(line)}</p>" for line in lines)
        banner = (
            f'{BANNER_START}<div style="border:2px solid #c44;padding:0 .5em;font-weight:bold">'
            f"{paragraphs}</div>{BANNER_END}"
        )
        at = body.find(">", body.find("<body")) + 1 if "<body" in body else 0
        body = body[:at] + banner + body[at:]
    write_atomic(page, body)
