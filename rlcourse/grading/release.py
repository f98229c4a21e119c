"""``rlcourse release``: regenerate ``exercises/`` from ``solutions/`` with nbgrader.

A new gradebook is made here, in this process, before nbgrader opens it: nbgrader makes one
by running ``alembic heads`` as a subprocess (a Python start-up that imports all of nbgrader:
seconds of CPU) only to learn a revision id that alembic can read in-process.
"""

from __future__ import annotations

import logging
import tempfile
from pathlib import Path

import nbformat
from nbgrader.api import Base
from nbgrader.converters import GenerateAssignment
from nbgrader.coursedir import CourseDirectory
from nbgrader.dbutil import ALEMBIC_DIR
from sqlalchemy import create_engine, text

from rlcourse.grading.course import (
    RELEASE_DIR,
    SOURCE_DIGEST_KEY,
    assignments,
    ensure_tools_on_path,
    nbgrader_config,
    require_assignment,
    source_digest,
)
from rlcourse.grading.errors import UserError


def create_gradebook(db: Path) -> None:
    """Make an empty nbgrader gradebook at ``db``, as ``nbgrader.api.Gradebook`` makes one:
    its tables and the alembic revision they are at (so nbgrader's migrations know it)."""
    from alembic.script import ScriptDirectory

    head = ScriptDirectory(ALEMBIC_DIR).get_current_head()
    engine = create_engine(f"sqlite:///{db}")
    try:
        with engine.begin() as conn:
            Base.metadata.create_all(bind=conn)
            conn.execute(text("CREATE TABLE alembic_version (version_num VARCHAR(32) NOT NULL)"))
            stamp = text("INSERT INTO alembic_version (version_num) VALUES (:v)")
            conn.execute(stamp, {"v": head})
    finally:
        engine.dispose()


def generate(
    root: Path, names: list[str] | None = None, *, release: Path | None = None, state: Path
) -> list[Path]:
    """Run ``nbgrader generate_assignment --force`` for ``names`` (all by default).

    ``state`` holds the gradebook that generation fills in (the assignment, its notebooks and
    its graded cells), which is what autograding reads afterwards.
    """
    ensure_tools_on_path()
    names = names or assignments(root)
    for name in names:
        require_assignment(root, name)
    release = (release or root / RELEASE_DIR).resolve()
    state.mkdir(parents=True, exist_ok=True)
    if not (state / "gradebook.db").exists():
        create_gradebook(state / "gradebook.db")
    config = nbgrader_config(root, state=state, release=release)
    written = []
    for name in names:
        coursedir = CourseDirectory(config=config)
        coursedir.assignment_id = name
        app = GenerateAssignment(coursedir=coursedir, config=config)
        app.force = True
        app.create_assignment = True
        app.log.setLevel(logging.ERROR)
        try:
            app.start()
        except Exception as err:
            raise UserError(f"generating {name} failed: {err}") from None
        path = release / name / f"{name}.ipynb"
        _stamp(path, source_digest(root, name))
        written.append(path)
    return written


def _stamp(path: Path, digest: str) -> None:
    """Record in the released notebook which source it was made from: ``grade`` and ``check``
    then tell a stale release at once, without generating it again."""
    nb = nbformat.read(path, as_version=4)
    nb.metadata.setdefault("rlcourse", {})[SOURCE_DIGEST_KEY] = digest
    nbformat.write(nb, path)


def release(root: Path, names: list[str] | None = None) -> list[Path]:
    """Regenerate the committed release ``exercises/`` (the gradebook used is thrown away)."""
    with tempfile.TemporaryDirectory(prefix="rlcourse-release-") as tmp:
        return generate(root, names, state=Path(tmp))
