"""What an instructor uploads and reads after a grading run, made from the gradebook.

- ``grades-questions.csv``: one row per student with each question's points, the total, the
  submission time and whether it was late against the due date given to ``grade``.
- ``summary.html``: one page: the score distribution of each question as a small bar chart
  (inline SVG: no script, no network), what went wrong in each question (the named mistakes
  and the other failures, counted by :mod:`rlcourse.grading.mistakes`), and every submission
  that failed, or was graded with a note, and why.
"""

from __future__ import annotations

import csv
import html
import io
from collections import Counter
from datetime import UTC
from pathlib import Path

from nbgrader.api import Gradebook

from rlcourse.grading.late import LatePolicy, describe_lateness
from rlcourse.grading.mistakes import question_titles, section_html, tally
from rlcourse.grading.notebooks import read_notebook, test_cells
from rlcourse.grading.results import load_result, result_path, snapshot_path, write_atomic


def _rows(url: str, assignment: str, policy: LatePolicy):  # noqa: ANN202
    rows = []
    with Gradebook(url) as gb:
        for sub in gb.find_assignment(assignment).submissions:
            points = {}
            for notebook in sub.notebooks:
                for g in notebook.grades:
                    points[g.name] = (float(g.score), float(g.max_score))
            stamp = sub.timestamp
            submitted = stamp.replace(tzinfo=UTC).isoformat(timespec="seconds") if stamp else ""
            late = policy.lateness(submitted)
            penalty = float(sub.late_submission_penalty or 0.0)
            rows.append(
                {
                    "student": sub.student.id,
                    "name": " ".join(
                        p for p in (sub.student.first_name, sub.student.last_name) if p
                    ),
                    "email": sub.student.email or "",
                    "submitted_at": submitted,
                    "late": "yes" if late else ("no" if policy.due else ""),
                    "late_by": describe_lateness(late) if late else "",
                    "points": points,
                    "penalty": penalty,
                    "score": max(0.0, float(sub.score) - penalty),
                    "max_score": float(sub.max_score),
                }
            )
    return sorted(rows, key=lambda r: r["student"])


def _bars(counts: Counter, max_points: float, width: int = 220, height: int = 60) -> str:
    """A tiny SVG bar chart: how many students got each score of one question.

    Each bar has its count written above it (a tooltip alone is lost on a printed page, a
    screenshot or a touch screen) and its score below it; ``aria-label`` says both.
    """
    values = sorted(set(counts) | {0.0, max_points})
    top = max(counts.values(), default=1)
    bar = width / max(len(values), 1)
    label = 12  # room above the tallest bar for its count
    said = ", ".join(f"{counts.get(v, 0)} scored {v:g}" for v in values)
    parts = [
        f'<svg width="{width}" height="{label + height + 14}" role="img" '
        f'aria-label="{html.escape(said)}">'
    ]
    for i, v in enumerate(values):
        n = counts.get(v, 0)
        h = height * n / top
        x = i * bar
        parts.append(
            f'<rect x="{x + 2:.1f}" y="{label + height - h:.1f}" width="{bar - 4:.1f}" '
            f'height="{h:.1f}" fill="#4c72b0"><title>{n} scored {v:g}</title></rect>'
            f'<text class="count" x="{x + bar / 2:.1f}" y="{label + height - h - 2:.1f}" '
            f'font-size="10" text-anchor="middle">{n}</text>'
            f'<text x="{x + bar / 2:.1f}" y="{label + height + 12}" font-size="10" '
            f'text-anchor="middle" fill="#555">{v:g}</text>'
        )
    return "".join(parts) + "</svg>"


def write_reports(
    out: Path,
    assignment: str,
    root: Path,
    url: str,
    *,
    policy: LatePolicy,
    decisions: list[str],
    problems: list[str],
    manual: dict[str, list[str]] | None = None,
) -> None:
    """Write ``grades-questions.csv``, the LMS exports and ``summary.html`` for
    ``assignment`` into ``out``."""
    source = read_notebook(snapshot_path(out, assignment, "source"))  # as graded
    questions = [c.metadata.nbgrader["grade_id"] for c in test_cells(source)]
    rows = _rows(url, assignment, policy)
    titles = question_titles(source)
    buffer = io.StringIO()
    writer = csv.writer(buffer, lineterminator="\n")
    headings = [f"{titles[q]} ({q})" if q in titles else q for q in questions]
    writer.writerow(
        ["student", "assignment", "submitted_at", "late", "late_by", *headings]
        + ["late_penalty", "score", "max_score"]
    )
    for r in rows:
        writer.writerow(
            [r["student"], assignment, r["submitted_at"], r["late"], r["late_by"]]
            + [f"{r['points'].get(q, (0.0, 0.0))[0]:g}" for q in questions]
            + [f"{r['penalty']:g}", f"{r['score']:g}", f"{r['max_score']:g}"]
        )
    write_atomic(out / f"grades-questions-{assignment}.csv", buffer.getvalue())
    write_exports(out, url)

    charts = []
    for q in questions:
        counts = Counter(r["points"].get(q, (0.0, 0.0))[0] for r in rows)
        max_points = max((r["points"].get(q, (0.0, 0.0))[1] for r in rows), default=0.0)
        charts.append(
            f"<figure><figcaption><code>{html.escape(q)}</code> ({max_points:g} points)"
            f"</figcaption>{_bars(counts, max_points)}</figure>"
        )
    totals = Counter(r["score"] for r in rows)
    max_total = max((r["max_score"] for r in rows), default=0.0)
    results = {r["student"]: load_result(result_path(out, assignment, r["student"])) for r in rows}
    ran = [result for result in results.values() if result is not None and result.cells]
    mistakes = section_html(
        tally(ran, questions),
        titles,
        not_run=sum(1 for result in results.values() if result is not None and not result.cells),
    )
    flagged = []
    for r in rows:
        result = results[r["student"]]
        notes = [*(result.notes if result else []), *(manual or {}).get(r["student"], [])]
        if notes or (r["late"] == "yes"):
            late = f" (late by {r['late_by']}, {r['penalty']:g} points off)"
            why = "; ".join(notes) + (late if r["late"] == "yes" else "")
            flagged.append(
                f"<tr><td>{html.escape(r['student'])}</td><td>{r['score']:g}/{r['max_score']:g}"
                f"</td><td>{html.escape(why)}</td></tr>"
            )
    others = "".join(f"<li>{html.escape(p)}</li>" for p in [*problems, *decisions])
    page = (
        f"<!DOCTYPE html><html><head><meta charset='utf-8'><title>{assignment}: summary"
        "</title><style>body{font-family:sans-serif;max-width:60em;margin:1em auto}"
        "figure{display:inline-block;margin:0 1em 1em 0}td{padding:2px 8px;vertical-align:top}"
        ".mistakes h3{margin-bottom:.2em}.mistakes li{margin:.15em 0}"
        ".mistakes code{white-space:pre-wrap;overflow-wrap:anywhere}"
        "</style></head><body>"
        f"<h1>{assignment}: {len(rows)} submissions</h1>"
        f"<p>{html.escape(policy.describe().capitalize())}. Mean score "
        f"{sum(r['score'] for r in rows) / max(len(rows), 1):.2f} / {max_total:g}.</p>"
        f"<h2>Total</h2>{_bars(totals, max_total, width=440)}"
        f"<h2>Per question</h2>{''.join(charts)}"
        f"{mistakes}"
        f"<h2>Submissions with notes ({len(flagged)})</h2>"
        f"<table><tr><th>student</th><th>score</th><th>why</th></tr>{''.join(flagged)}</table>"
        f"<h2>Files not graded, and duplicates</h2><ul>{others or '<li>none</li>'}</ul>"
        "</body></html>\n"
    )
    write_atomic(out / f"summary-{assignment}.html", page)


def write_exports(out: Path, url: str) -> None:
    """Write every assignment of the gradebook, one column each, as the two common LMSs
    import a gradebook: ``grades-canvas.csv`` (Canvas: Student, ID, SIS User ID, SIS Login ID,
    Section, a "Points Possible" row, then a column per assignment headed with its points;
    the course's student id goes in both SIS columns) and ``grades-moodle.csv`` (Moodle: an
    identifier column, the e-mail when the roster gives every student one, else the id, which
    the import maps to the matching user field, then a column per assignment). Scores are
    after late penalties; a student with no submission has 0."""
    with Gradebook(url) as gb:
        names = [a.name for a in gb.assignments]
        maxima = {a.name: float(a.max_score) for a in gb.assignments}
        students = sorted(gb.students, key=lambda s: s.id)
        scores: dict[tuple[str, str], float] = {}
        for a in gb.assignments:
            for sub in a.submissions:
                penalty = float(sub.late_submission_penalty or 0.0)
                scores[(sub.student.id, a.name)] = max(0.0, float(sub.score) - penalty)
        people = [
            (s.id, " ".join(p for p in (s.last_name, s.first_name) if p), s.email or "")
            for s in students
        ]

    def cell(student: str, name: str) -> str:
        return f"{scores.get((student, name), 0.0):g}"

    canvas = io.StringIO()
    writer = csv.writer(canvas, lineterminator="\n")
    writer.writerow(
        ["Student", "ID", "SIS User ID", "SIS Login ID", "Section"]
        + [f"{n} ({maxima[n]:g})" for n in names]
    )
    writer.writerow(["Points Possible", "", "", "", ""] + [f"{maxima[n]:g}" for n in names])
    for sid, name, _ in people:
        writer.writerow([name or sid, "", sid, sid, ""] + [cell(sid, n) for n in names])
    write_atomic(out / "grades-canvas.csv", canvas.getvalue())

    moodle = io.StringIO()
    writer = csv.writer(moodle, lineterminator="\n")
    writer.writerow(["Email address" if all(e for _, _, e in people) else "ID number", *names])
    for sid, _, email in people:
        writer.writerow(
            [email if all(e for _, _, e in people) else sid, *(cell(sid, n) for n in names)]
        )
    write_atomic(out / "grades-moodle.csv", moodle.getvalue())
