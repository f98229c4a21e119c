"""Where the course lives: its root, its assignments and nbgrader's directory layout.

This module is the one definition of the layout and the time limits: ``nbgrader_config.py``
(for the plain ``nbgrader`` command and the JupyterHub exchange) and the ``rlcourse`` command
both build their configuration with :func:`nbgrader_config`.
"""

from __future__ import annotations

import hashlib
import json
import os
import sys
from pathlib import Path

from traitlets.config import Config

from rlcourse.grading.errors import UserError

SOURCE_DIR = "solutions"
RELEASE_DIR = "exercises"
COURSE_ID = "rlcourse"
#: Grading state (gradebook, submitted/, autograded/, feedback/) inside the course folder.
STATE_DIR = "grading"
#: Seconds one cell may run: the integrative tasks train for up to ~20 s on a loaded machine.
CELL_TIMEOUT = 30
#: Seconds a whole notebook may run; later cells then fail at once.
NOTEBOOK_TIMEOUT = 180
#: The environment a student's kernel gets for its maths libraries: one thread each, as in the
#: grader's sandbox. A multithreaded BLAS only slows the exercises' small products on a shared
#: machine, so ``rlcourse check`` would otherwise time a notebook differently from grading.
ONE_THREAD_ENV = {"OPENBLAS_NUM_THREADS": "1", "OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1"}


def is_course(folder: Path) -> bool:
    """Does ``folder`` hold a course (``nbgrader_config.py`` and ``solutions/``)?"""
    return (folder / "nbgrader_config.py").is_file() and (folder / SOURCE_DIR).is_dir()


def find_root(
    start: Path | None = None, *, given: Path | None = None, writes: bool = False
) -> Path:
    """Return the course root.

    ``given`` (``--course``) is used as it is, if it is a course. Otherwise the nearest folder
    at or above ``start`` (the current folder) that is a course. Outside any course, a command
    that only reads (``check``, ``submit``) falls back to the checkout holding this package (an
    editable install); one that ``writes`` into the course (``grade``, ``release``) refuses:
    it would otherwise rewrite another folder than the one the instructor works in.
    """
    if given is not None:
        folder = given.expanduser().resolve()
        if not folder.is_dir():
            raise UserError(f"--course {given}: no such folder")
        if not is_course(folder):
            raise UserError(
                f"--course {given}: not a course folder (it needs nbgrader_config.py and "
                f"{SOURCE_DIR}/)"
            )
        return folder
    here = (start or Path.cwd()).resolve()
    for folder in (here, *here.parents):
        if is_course(folder):
            return folder
    package_root = Path(__file__).resolve().parents[2]
    if is_course(package_root) and not writes:
        return package_root
    hint = f" (the package's own course is {package_root}: pass --course {package_root})"
    raise UserError(
        f"{here} is not inside a course folder (one with nbgrader_config.py and {SOURCE_DIR}/): "
        "run this in the course folder, or name it with --course DIR"
        + (hint if is_course(package_root) else "")
    )


def assignments(root: Path) -> list[str]:
    """Names of the assignments in ``root/solutions``, sorted."""
    source = root / SOURCE_DIR
    return sorted(
        p.name for p in source.iterdir() if p.is_dir() and (p / f"{p.name}.ipynb").is_file()
    )


def require_assignment(root: Path, name: str) -> str:
    """Return ``name`` if it is an assignment of the course, else raise a :class:`UserError`."""
    known = assignments(root)
    if name not in known:
        raise UserError(f"unknown assignment {name!r}; known: {', '.join(known) or 'none'}")
    return name


def ensure_tools_on_path() -> None:
    """Put this interpreter's ``bin/`` first on PATH.

    A new gradebook shells out to ``alembic``, and kernels start from ``PATH``; without this,
    a venv that is not activated leaves the database half made.
    """
    bindir = str(Path(sys.executable).parent)
    parts = os.environ.get("PATH", "").split(os.pathsep)
    if parts[:1] != [bindir]:
        os.environ["PATH"] = os.pathsep.join([bindir, *parts])


def nbgrader_config(
    root: Path,
    *,
    state: Path,
    release: Path | None = None,
    cell_timeout: int = CELL_TIMEOUT,
    notebook_timeout: int = NOTEBOOK_TIMEOUT,
) -> Config:
    """An nbgrader :class:`~traitlets.config.Config` for the course at ``root``.

    ``state`` holds the gradebook and the submitted/autograded/feedback steps; ``release`` is
    where generated exercises go (``root/exercises`` unless given).
    """
    state = state.resolve()
    c = Config()
    c.CourseDirectory.root = str(root)
    c.CourseDirectory.course_id = COURSE_ID
    c.CourseDirectory.source_directory = str(root / SOURCE_DIR)
    c.CourseDirectory.release_directory = str((release or root / RELEASE_DIR).resolve())
    c.CourseDirectory.submitted_directory = str(state / "submitted")
    c.CourseDirectory.autograded_directory = str(state / "autograded")
    c.CourseDirectory.feedback_directory = str(state / "feedback")
    c.CourseDirectory.db_url = f"sqlite:///{state / 'gradebook.db'}"
    c.BoundedExecute.timeout = cell_timeout
    c.BoundedExecute.notebook_timeout = notebook_timeout
    # The plain ``nbgrader autograde`` uses nbgrader's own Execute: give it the same limit.
    c.Execute.timeout = cell_timeout
    return c


def source_notebook_path(root: Path, assignment: str) -> Path:
    """The instructor's notebook of ``assignment`` (solutions and hidden tests)."""
    return root / SOURCE_DIR / assignment / f"{assignment}.ipynb"


def release_notebook_path(root: Path, assignment: str) -> Path:
    """The released (student) notebook of ``assignment``."""
    return root / RELEASE_DIR / assignment / f"{assignment}.ipynb"


#: The key, in a released notebook's ``rlcourse`` metadata, of the digest of the source it was
#: made from (written by :func:`rlcourse.grading.release.generate`).
SOURCE_DIGEST_KEY = "source_digest"


def source_digest(root: Path, assignment: str) -> str:
    """A digest of the instructor's notebook of ``assignment`` as JSON (its layout on disk
    does not count): any change of a test, its points, a hidden test or the text changes it."""
    data = json.loads(source_notebook_path(root, assignment).read_text(encoding="utf-8"))
    canonical = json.dumps(data, sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(canonical.encode()).hexdigest()[:20]


def release_problem(root: Path, assignment: str) -> str:
    """Why ``exercises/<assignment>`` is not what ``solutions/<assignment>`` makes now, with the
    command that fixes it ('' when it is current)."""
    path = release_notebook_path(root, assignment)
    fix = f"run `rlcourse release {assignment}` in {root}"
    try:
        meta = json.loads(path.read_text(encoding="utf-8"))["metadata"].get("rlcourse", {})
    except (OSError, ValueError, KeyError):
        return f"{path} is missing or unreadable: {fix}"
    if meta.get(SOURCE_DIGEST_KEY) != source_digest(root, assignment):
        return (
            f"{RELEASE_DIR}/{assignment} was not made from the current {SOURCE_DIR}/{assignment} "
            f"(a test, its points or the text changed since it was released): {fix}"
        )
    return ""
