"""``rlcourse release``: regenerate ``exercises/`` from ``solutions/`` with nbgrader."""

from __future__ import annotations

import logging
import tempfile
from pathlib import Path

from nbgrader.converters import GenerateAssignment
from nbgrader.coursedir import CourseDirectory

from rlcourse.grading.course import (
    RELEASE_DIR,
    assignments,
    ensure_tools_on_path,
    nbgrader_config,
    require_assignment,
)
from rlcourse.grading.errors import UserError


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
        written.append(release / name / f"{name}.ipynb")
    return written


def release(root: Path, names: list[str] | None = None) -> list[Path]:
    """Regenerate the committed release ``exercises/`` (the gradebook used is thrown away)."""
    with tempfile.TemporaryDirectory(prefix="rlcourse-release-") as tmp:
        return generate(root, names, state=Path(tmp))
