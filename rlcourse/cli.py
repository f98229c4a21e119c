"""The ``rlcourse`` command: ``check``, ``submit``, ``grade`` and ``release``.

Each wraps one step of the nbgrader workflow (the docstrings of rlcourse/grading say which
nbgrader traps each avoids). Bad input
gives one line on stderr and exit status 2, never a traceback.
"""

from __future__ import annotations

import argparse
import re
import shutil
import sys
import textwrap
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING

from rlcourse.grading.course import CELL_TIMEOUT, NOTEBOOK_TIMEOUT
from rlcourse.grading.errors import UserError

if TYPE_CHECKING:
    from rlcourse.grading.results import CellResult

SUBMIT_HELP = """\
Write the file to hand in, <assignment>--<student>.ipynb (your notebook, with your id and the
time inside), and print its path. First it runs the visible tests as `rlcourse check` does
(--no-check skips them) and says your points and which questions are not answered yet; the
file is written even when tests fail. If the file is already there (an earlier hand-in), it
is kept and nothing is written: --replace replaces it, and says so."""


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> None:  # one line, not the usage block
        raise UserError(f"{message} (see `rlcourse {self.prog.split()[-1]} --help`)")


def _table(rows: list[list[str]], header: list[str]) -> str:
    widths = [max(len(str(x)) for x in col) for col in zip(header, *rows, strict=False)]
    line = "  ".join("{:<" + str(w) + "}" for w in widths)
    out = [line.format(*header), line.format(*("-" * w for w in widths))]
    out += [line.format(*map(str, row)).rstrip() for row in rows]
    return "\n".join(out)


def _wrapped(text: str, indent: str = "    ") -> str:
    """``text`` whole, every line wrapped to the terminal (numpy arrays keep their rows)."""
    width = max(40, shutil.get_terminal_size((100, 24)).columns - 1)
    lines = []
    for raw in text.splitlines() or [""]:
        lines += textwrap.wrap(
            raw,
            width,
            initial_indent=indent,
            subsequent_indent=indent + "  ",
            replace_whitespace=False,
            drop_whitespace=False,
        ) or [indent]
    return "\n".join(line.rstrip() for line in lines)


def _headline(message: str) -> str:
    """The error's name (``ValueError``), or a message's first line when it has no name."""
    first = message.splitlines()[0] if message else ""
    named = re.match(r"[A-Za-z_][\w.]*(?=:)", first)
    return named.group(0) if named else first


def _progress(heading: str) -> Callable[[CellResult], None]:
    """A printer of one line per test cell, as each ends, under ``heading``.

    On stderr, as ``grade``'s progress: stdout is the report (for ``submit``, the hand-in's
    path alone). Flushed at once, since a trainer's test can take seconds.
    """
    started = False

    def show(result: CellResult) -> None:
        nonlocal started
        if not started:
            print(heading, file=sys.stderr, flush=True)
            started = True
        line = f"  {result.grade_id} ... {result.score:g}/{result.max_score:g}"
        if result.message:
            line += f" {_headline(result.message)}"
        print(line, file=sys.stderr, flush=True)

    return show


def _check(args: argparse.Namespace) -> int:
    from rlcourse.grading.selfcheck import run_check

    course = _course(args, Path(args.notebook).parent)
    assignment, results, notes = run_check(
        Path(args.notebook),
        cell_timeout=args.timeout,
        notebook_timeout=args.notebook_timeout,
        on_test=_progress("running the visible tests (one line per test as it ends):"),
        course=course,
    )
    print(f"{assignment}: {args.notebook}")
    answer_notes = [n for n in notes if n.startswith("answer cell")]
    for note in answer_notes:  # the cause comes before the failures it causes
        print("error in your code:")
        print(_wrapped(note))
    rows = [
        [r.grade_id, f"{r.score:g}/{r.max_score:g}", "pass" if not r.message else "FAIL"]
        for r in results
    ]
    print(_table(rows, ["test", "points", "result"]))
    failed = [r for r in results if r.message]
    for r in failed:
        print(f"\n{r.grade_id}:")
        print(_wrapped(r.message))
    total = sum(r.score for r in results)
    possible = sum(r.max_score for r in results)
    print(f"\ntotal: {total:g}/{possible:g} (visible tests only; hidden tests run at grading)")
    for note in notes:
        if note not in answer_notes:
            print(_wrapped(f"note: {note}", indent=""))
    return 0 if results and all(r.score == r.max_score for r in results) else 1


def _submit(args: argparse.Namespace) -> int:
    from rlcourse.grading.submit import prepare, unanswered, write

    notebook = Path(args.notebook)
    out = Path(args.out) if args.out else None
    course = _course(args, notebook.parent)
    hand_in = prepare(notebook, args.student, out, replace=args.replace, course=course)
    lines, passed = ([], True) if args.no_check else _visible_tests(notebook, course)
    missing = unanswered(hand_in.notebook)
    if missing:
        lines.append(
            f"not answered yet: {', '.join(map(repr, missing))} "
            "(still `raise NotImplementedError()`)"
        )
    path = write(hand_in)
    if hand_in.replaces is not None:
        lines.append(f"replaced your earlier hand-in (written {hand_in.replaces})")
    if missing or not passed:
        lines.append(
            "the file is written all the same; to hand in a better one, fix the notebook and "
            "run this again with --replace"
        )
    for line in lines:
        print(_wrapped(line, indent=""), file=sys.stderr)
    print(path)  # alone on stdout: what a script or the student copies
    return 0


def _visible_tests(notebook: Path, course: Path) -> tuple[list[str], bool]:
    """Run the notebook's visible tests as ``check`` does: what ``submit`` says of them, and
    whether all of them passed."""
    from rlcourse.grading.selfcheck import run_check

    _, results, notes = run_check(
        notebook,
        on_test=_progress("running the visible tests first (--no-check skips them):"),
        course=course,
    )
    total = sum(r.score for r in results)
    possible = sum(r.max_score for r in results)
    lines = [f"visible tests: {total:g}/{possible:g} points (hidden tests run at grading)"]
    lines += [f"error in your code: {n}" for n in notes if n.startswith("answer cell")]
    failed = [r.grade_id for r in results if r.message]
    if failed:
        lines.append(f"failing: {', '.join(failed)} (`rlcourse check {notebook}` says why)")
    return lines, not failed and not any(n.startswith("answer cell") for n in notes)


def _grade(args: argparse.Namespace) -> int:
    from rlcourse.grading.course import STATE_DIR
    from rlcourse.grading.grade import grade

    root = _course(args, Path.cwd(), writes=True)
    out = Path(args.out) if args.out else root / STATE_DIR
    print(f"grading into: {out.resolve()}", file=sys.stderr)

    def progress(line: str) -> None:
        print(line, file=sys.stderr, flush=True)

    files = [Path(f) for f in args.files]
    if args.student:  # graded again from the files kept in the grading folder
        from rlcourse.grading.grade import kept_files

        files += kept_files(out, args.assignment, args.student)
    results, problems = grade(
        root,
        args.assignment,
        files,
        out,
        cell_timeout=args.timeout,
        notebook_timeout=args.notebook_timeout,
        jobs=args.jobs,
        isolation=args.isolation,
        force=args.force or bool(args.student),
        due=args.due,
        late_penalty=args.late_penalty,
        zero_after=args.late_zero_after,
        roster=Path(args.roster) if args.roster else None,
        progress=progress,
    )
    rows = [
        [r.student, f"{r.score:g}/{r.max_score:g}", "; ".join(r.notes) or "-"]
        for r in sorted(results, key=lambda r: r.student)
    ]
    width = max(60, shutil.get_terminal_size((100, 24)).columns - 1)
    print(
        _table(
            [[a, b, textwrap.shorten(c, max(20, width - 30))] for a, b, c in rows],
            ["student", "score", "notes"],
        )
    )
    a = args.assignment
    print(
        f"\ngrades: {out / 'grades.csv'} (per question: {out / f'grades-questions-{a}.csv'})"
        f"\nsummary: {out / f'summary-{a}.html'}\nfeedback: {out / 'feedback'}/<student>/"
    )
    for problem in problems:
        print(f"not graded: {problem}", file=sys.stderr)
    return 1 if problems else 0


def _release(args: argparse.Namespace) -> int:
    from rlcourse.grading.release import release

    for path in release(_course(args, Path.cwd(), writes=True), args.assignments or None):
        print(path)
    return 0


def _course(args: argparse.Namespace, start: Path, *, writes: bool = False) -> Path:
    """The course folder the command acts on (``--course``, else the one ``start`` is in),
    said on stderr: a command run from the wrong folder shows it at once."""
    from rlcourse.grading.course import find_root

    given = Path(args.course) if args.course else None
    root = find_root(start, given=given, writes=writes)
    print(f"course: {root}", file=sys.stderr)
    return root


def _positive(text: str) -> int:
    """An argparse type: a whole number of at least 1."""
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a whole number") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"{value} is not at least 1")
    return value


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of the ``rlcourse`` command."""
    parser = _Parser(prog="rlcourse", description=__doc__.splitlines()[0])
    common = _Parser(add_help=False)
    common.add_argument(
        "--course",
        metavar="DIR",
        help="the course folder (default: the one the current folder is in)",
    )
    sub = parser.add_subparsers(dest="command", parser_class=_Parser)
    p = sub.add_parser(
        "check", help="run a notebook's visible tests and show the points", parents=[common]
    )
    p.add_argument("notebook")
    p.add_argument("--timeout", type=_positive, default=CELL_TIMEOUT, help="seconds per cell")
    p.add_argument("--notebook-timeout", type=_positive, default=NOTEBOOK_TIMEOUT, help="in all")
    p.set_defaults(run=_check)
    p = sub.add_parser(
        "submit", help="write the file to hand in", description=SUBMIT_HELP, parents=[common]
    )
    p.add_argument("notebook")
    p.add_argument("--student", help="your student id")
    p.add_argument("--out", help="folder for the file (default: the current folder)")
    p.add_argument(
        "--replace", action="store_true", help="replace an earlier hand-in of the same name"
    )
    p.add_argument(
        "--no-check",
        action="store_true",
        help="do not run the visible tests first (you have just run `rlcourse check`)",
    )
    p.set_defaults(run=_submit)
    p = sub.add_parser(
        "grade", help="autograde submissions, write feedback and grades.csv", parents=[common]
    )
    p.add_argument("assignment")
    p.add_argument("files", nargs="*", metavar="FILE")
    p.add_argument("--out", help="grading folder (default: grading/ in the course)")
    p.add_argument("--timeout", type=_positive, default=CELL_TIMEOUT, help="seconds per cell")
    p.add_argument("--notebook-timeout", type=_positive, default=NOTEBOOK_TIMEOUT, help="in all")
    p.add_argument(
        "--jobs", "-j", type=_positive, default=None, help="parallel kernels (all cores)"
    )
    p.add_argument(
        "--isolation",
        choices=["auto", "bwrap", "none"],
        default="auto",
        help="sandbox for student code (auto: bubblewrap, refusing to run without it)",
    )
    p.add_argument("--force", action="store_true", help="regrade work already done")
    p.add_argument(
        "--student",
        action="append",
        metavar="ID",
        help="grade this student again from the file kept in the grading folder (manual "
        "scores and comments are kept); may be given more than once",
    )
    p.add_argument(
        "--due",
        help="due date and time, ISO 8601 (2026-03-01T23:59+01:00; UTC if no zone; a date "
        "alone is its end): kept for later runs",
    )
    p.add_argument(
        "--late-penalty",
        type=float,
        metavar="PERCENT",
        help="percent of the maximum off per day or part of a day late (kept)",
    )
    p.add_argument(
        "--late-zero-after", type=float, metavar="DAYS", help="0 points after DAYS late (kept)"
    )
    p.add_argument(
        "--roster",
        metavar="CSV",
        help="class list (id,name,email as an LMS exports it): rows for non-submitters, "
        "files of unknown ids named and not graded (kept)",
    )
    p.set_defaults(run=_grade)
    p = sub.add_parser("release", help="regenerate exercises/ from solutions/", parents=[common])
    p.add_argument("assignments", nargs="*")
    p.set_defaults(run=_release)
    return parser


def main(argv: list[str] | None = None) -> int:
    """Entry point; returns the exit status."""
    try:
        args = build_parser().parse_args(argv)
        if not getattr(args, "run", None):
            raise UserError("choose a command: check, submit, grade or release (see --help)")
        if args.command == "grade" and not args.files and not args.student:
            raise UserError(
                "no submissions given: rlcourse grade ASSIGNMENT FILE... (or --student ID)"
            )
        return args.run(args)
    except UserError as err:
        print(f"rlcourse: error: {err}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("rlcourse: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
