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
from datetime import datetime
from pathlib import Path

from nbgrader.api import Gradebook

from rlcourse.grading.mistakes import question_titles, section_html, tally
from rlcourse.grading.notebooks import read_notebook, test_cells
from rlcourse.grading.results import load_result, result_path, snapshot_path, write_atomic


def _rows(url: str, assignment: str, questions: list[str], due: datetime | None):  # noqa: ANN202
    rows = []
    with Gradebook(url) as gb:
        for sub in gb.find_assignment(assignment).submissions:
            points = {}
            for notebook in sub.notebooks:
                for g in notebook.grades:
                    points[g.name] = (float(g.score), float(g.max_score))
            stamp = sub.timestamp
            late = bool(due is not None and stamp is not None and stamp > due.replace(tzinfo=None))
            rows.append(
                {
                    "student": sub.student.id,
                    "submitted_at": stamp.isoformat(timespec="seconds") if stamp else "",
                    "late": "yes" if late else ("no" if due is not None else ""),
                    "points": points,
                    "score": float(sub.score),
                    "max_score": float(sub.max_score),
                }
            )
    return sorted(rows, key=lambda r: r["student"])


def _bars(counts: Counter, max_points: float, width: int = 220, height: int = 60) -> str:
    """A tiny SVG bar chart: how many students got each score of one question."""
    values = sorted(set(counts) | {0.0, max_points})
    top = max(counts.values(), default=1)
    bar = width / max(len(values), 1)
    parts = [f'<svg width="{width}" height="{height + 14}" role="img">']
    for i, v in enumerate(values):
        h = height * counts.get(v, 0) / top
        x = i * bar
        parts.append(
            f'<rect x="{x + 2:.1f}" y="{height - h:.1f}" width="{bar - 4:.1f}" height="{h:.1f}" '
            f'fill="#4c72b0"><title>{counts.get(v, 0)} scored {v:g}</title></rect>'
            f'<text x="{x + bar / 2:.1f}" y="{height + 12}" font-size="10" '
            f'text-anchor="middle">{v:g}</text>'
        )
    return "".join(parts) + "</svg>"


def write_reports(
    out: Path,
    assignment: str,
    root: Path,
    url: str,
    *,
    due: datetime | None,
    decisions: list[str],
    problems: list[str],
) -> None:
    """Write ``grades-questions.csv`` and ``summary.html`` for ``assignment`` into ``out``."""
    source = read_notebook(snapshot_path(out, assignment, "source"))  # as graded
    questions = [c.metadata.nbgrader["grade_id"] for c in test_cells(source)]
    rows = _rows(url, assignment, questions, due)
    buffer = io.StringIO()
    writer = csv.writer(buffer, lineterminator="\n")
    writer.writerow(
        ["student", "assignment", "submitted_at", "late", *questions, "score", "max_score"]
    )
    for r in rows:
        writer.writerow(
            [r["student"], assignment, r["submitted_at"], r["late"]]
            + [f"{r['points'].get(q, (0.0, 0.0))[0]:g}" for q in questions]
            + [f"{r['score']:g}", f"{r['max_score']:g}"]
        )
    write_atomic(out / f"grades-questions-{assignment}.csv", buffer.getvalue())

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
        question_titles(source),
        not_run=sum(1 for result in results.values() if result is not None and not result.cells),
    )
    flagged = []
    for r in rows:
        result = results[r["student"]]
        notes = result.notes if result else []
        if notes or (r["late"] == "yes"):
            why = "; ".join(notes) + (" (late)" if r["late"] == "yes" else "")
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
        f"<p>Due: {due.isoformat() if due else 'not given'}. Mean score "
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
