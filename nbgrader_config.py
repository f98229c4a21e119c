"""nbgrader's configuration for this course: ``solutions/`` is the source, ``exercises/`` the
release, and all grading state lives under the ignored ``grading/`` folder.

The ``rlcourse`` command (``rlcourse release``, ``rlcourse grade``) builds the same layout
through nbgrader's Python API; this file lets the plain ``nbgrader`` command work too.
"""

from pathlib import Path

c = get_config()  # noqa: F821 -- injected by nbgrader when it loads this file

_root = Path(__file__).resolve().parent
# SQLite cannot create the gradebook in a folder that does not exist yet.
(_root / "grading").mkdir(exist_ok=True)
c.CourseDirectory.root = str(_root)
c.CourseDirectory.course_id = "rlcourse"
c.CourseDirectory.source_directory = "solutions"
c.CourseDirectory.release_directory = "exercises"
c.CourseDirectory.submitted_directory = "grading/submitted"
c.CourseDirectory.autograded_directory = "grading/autograded"
c.CourseDirectory.feedback_directory = "grading/feedback"
c.CourseDirectory.db_url = f"sqlite:///{_root / 'grading' / 'gradebook.db'}"
c.Execute.timeout = 60
