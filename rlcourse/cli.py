"""The ``rlcourse`` command: ``check``, ``submit``, ``grade`` and ``release``.

Each wraps one step of the nbgrader workflow (FIELD-NOTES has the traps it avoids). Bad input
gives one line on stderr and exit status 2, never a traceback.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from rlcourse.grading.errors import UserError


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> None:  # one line, not the usage block
        raise UserError(f"{message} (see `rlcourse {self.prog.split()[-1]} --help`)")


def _table(rows: list[list[str]], header: list[str]) -> str:
    widths = [max(len(str(x)) for x in col) for col in zip(header, *rows, strict=False)]
    line = "  ".join("{:<" + str(w) + "}" for w in widths)
    out = [line.format(*header), line.format(*("-" * w for w in widths))]
    out += [line.format(*map(str, row)) for row in rows]
    return "\n".join(out)


def _check(args: argparse.Namespace) -> int:
    from rlcourse.grading.check import run_check

    assignment, results, notes = run_check(
        Path(args.notebook), cell_timeout=args.timeout, notebook_timeout=args.notebook_timeout
    )
    rows = [
        [r.grade_id, f"{r.score:g}/{r.max_score:g}", "pass" if not r.message else r.message]
        for r in results
    ]
    print(f"{assignment}: {args.notebook}")
    print(_table(rows, ["test", "points", "result"]))
    total = sum(r.score for r in results)
    possible = sum(r.max_score for r in results)
    print(f"\ntotal: {total:g}/{possible:g} (visible tests only; hidden tests run at grading)")
    for note in notes:
        print(f"note: {note}")
    return 0 if results and all(r.score == r.max_score for r in results) else 1


def _submit(args: argparse.Namespace) -> int:
    from rlcourse.grading.submit import submit

    path = submit(Path(args.notebook), args.student, Path(args.out) if args.out else None)
    print(path)
    return 0


def _grade(args: argparse.Namespace) -> int:
    from rlcourse.grading.course import find_root
    from rlcourse.grading.grade import grade

    root = find_root()
    out = Path(args.out) if args.out else root / "grading"
    results, problems = grade(
        root,
        args.assignment,
        [Path(f) for f in args.files],
        out,
        cell_timeout=args.timeout,
        notebook_timeout=args.notebook_timeout,
    )
    rows = [
        [r.student, f"{r.score:g}/{r.max_score:g}", "; ".join(r.notes) or "-"]
        for r in sorted(results, key=lambda r: r.student)
    ]
    print(_table(rows, ["student", "score", "notes"]))
    print(f"\ngrades: {out / 'grades.csv'}\nfeedback: {out / 'feedback'}/<student>/")
    for problem in problems:
        print(f"not graded: {problem}", file=sys.stderr)
    return 1 if problems else 0


def _release(args: argparse.Namespace) -> int:
    from rlcourse.grading.course import find_root
    from rlcourse.grading.release import release

    for path in release(find_root(), args.assignments or None):
        print(path)
    return 0


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of the ``rlcourse`` command."""
    parser = _Parser(prog="rlcourse", description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="command", parser_class=_Parser)
    p = sub.add_parser("check", help="run a notebook's visible tests and show the points")
    p.add_argument("notebook")
    p.add_argument("--timeout", type=int, default=30, help="seconds per cell (default 30)")
    p.add_argument("--notebook-timeout", type=int, default=180, help="seconds in all")
    p.set_defaults(run=_check)
    p = sub.add_parser("submit", help="write the file to hand in")
    p.add_argument("notebook")
    p.add_argument("--student", help="your student id")
    p.add_argument("--out", help="folder for the file (default: the current folder)")
    p.set_defaults(run=_submit)
    p = sub.add_parser("grade", help="autograde submissions, write feedback and grades.csv")
    p.add_argument("assignment")
    p.add_argument("files", nargs="*", metavar="FILE")
    p.add_argument("--out", help="grading folder (default: grading/ in the course)")
    p.add_argument("--timeout", type=int, default=30, help="seconds per cell (default 30)")
    p.add_argument("--notebook-timeout", type=int, default=180, help="seconds per notebook")
    p.set_defaults(run=_grade)
    p = sub.add_parser("release", help="regenerate exercises/ from solutions/")
    p.add_argument("assignments", nargs="*")
    p.set_defaults(run=_release)
    return parser


def main(argv: list[str] | None = None) -> int:
    """Entry point; returns the exit status."""
    try:
        args = build_parser().parse_args(argv)
        if not getattr(args, "run", None):
            raise UserError("choose a command: check, submit, grade or release (see --help)")
        if args.command == "grade" and not args.files:
            raise UserError("no submissions given: rlcourse grade ASSIGNMENT FILE...")
        return args.run(args)
    except UserError as err:
        print(f"rlcourse: error: {err}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("rlcourse: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
