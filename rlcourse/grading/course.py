"""Where the course lives: its root, its assignments and nbgrader's directory layout.

This module is the one definition of the layout and the time limits: ``nbgrader_config.py``
(for the plain ``nbgrader`` command and the JupyterHub exchange) and the ``rlcourse`` command
both build their configuration with :func:`nbgrader_config`.
"""

from __future__ import annotations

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


def find_root(start: Path | None = None) -> Path:
    """Return the course root: the nearest folder above ``start`` holding ``nbgrader_config.py``
    and ``solutions/``, else the checkout that holds this package (an editable install)."""
    here = (start or Path.cwd()).resolve()
    for folder in (here, *here.parents):
        if (folder / "nbgrader_config.py").is_file() and (folder / SOURCE_DIR).is_dir():
            return folder
    package_root = Path(__file__).resolve().parents[2]
    if (package_root / SOURCE_DIR).is_dir():
        return package_root
    raise UserError(
        "cannot find the course folder (one with nbgrader_config.py and solutions/); "
        "run this inside the rlcourse checkout"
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
