"""What grading found: one test cell's outcome and one student's grade, as plain data.

Both are written as JSON beside the graded notebook (``results/<assignment>/<student>.json``),
which is what makes a grading run restartable: a result on disk is work already done. This
module imports nothing heavy: a re-run with nothing to do reads only these files.
"""

from __future__ import annotations

import hashlib
import json
import os
from dataclasses import asdict, dataclass, field
from pathlib import Path

#: Bump when a change of the grader may change a score: results on disk are then redone.
GRADER_VERSION = "3"


def digest(*parts: bytes | str) -> str:
    """A short hash of ``parts`` (the inputs that decide a result)."""
    h = hashlib.sha256()
    for part in parts:
        h.update(part.encode() if isinstance(part, str) else part)
        h.update(b"\0")
    return h.hexdigest()[:32]


def snapshot_path(out: Path, assignment: str, kind: str) -> Path:
    """The copy of the exercise (``kind``: ``source`` or ``release``) this run grades with:
    taken once at the start, so that editing or regenerating the exercise while a run is
    going never grades half the class against one version and half against another."""
    return out / "exercise" / assignment / f"{kind}.ipynb"


def submitted_path(out: Path, assignment: str, student: str) -> Path:
    """The copy of ``student``'s file kept in the grading folder (nbgrader's layout): what a
    later run grades again when the exercise changes, or for ``grade --student``."""
    return out / "submitted" / student / assignment / f"{assignment}.ipynb"


def result_path(out: Path, assignment: str, student: str) -> Path:
    return out / "results" / assignment / f"{student}.json"


@dataclass
class CellResult:
    """One test cell's outcome (``rlcourse check`` and ``rlcourse grade`` alike)."""

    grade_id: str
    score: float
    max_score: float
    message: str = ""


@dataclass
class StudentResult:
    """One student's grade, and why it is what it is."""

    student: str
    source: Path
    score: float = 0.0
    max_score: float = 0.0
    cells: list[CellResult] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)
    graded: bool = False
    feedback: Path | None = None
    submitted_at: str = ""
    digest: str = ""
    seconds: float = 0.0  # on the clock, the whole of grading this file
    kernel_cpu_seconds: float = 0.0  # CPU of the student's kernel (start-up, answers, tests)
    #: The version of the exercise and the grader this was graded with (see
    #: ``rlcourse.grading.grade``): a result whose version is not the current one is stale.
    exercise: str = ""

    def to_json(self) -> dict:
        data = asdict(self)
        data["source"] = str(self.source)
        data["feedback"] = str(self.feedback) if self.feedback else None
        return data

    @classmethod
    def from_json(cls, data: dict) -> StudentResult:
        data = dict(data)
        data["source"] = Path(data["source"])
        data["feedback"] = Path(data["feedback"]) if data.get("feedback") else None
        data["cells"] = [CellResult(**c) for c in data.get("cells", [])]
        return cls(**data)


def write_atomic(path: Path, text: str) -> None:
    """Write ``text`` to ``path`` so that a reader (or a crash) sees the old file or the new
    one, never half of either."""
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    with tmp.open("w", encoding="utf-8") as handle:
        handle.write(text)
        handle.flush()
        os.fsync(handle.fileno())
    tmp.replace(path)


def save_result(path: Path, result: StudentResult) -> None:
    write_atomic(path, json.dumps(result.to_json(), indent=1, sort_keys=True) + "\n")


def load_result(path: Path) -> StudentResult | None:
    try:
        return StudentResult.from_json(json.loads(path.read_text(encoding="utf-8")))
    except (OSError, ValueError, TypeError, KeyError):
        return None
