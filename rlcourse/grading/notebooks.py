"""Reading exercise notebooks with clear errors, and repairing what students break.

A submission can arrive in any state: not JSON, JSON but no notebook, a notebook of another
assignment, with a test cell deleted or a cell split or copied (so that its nbgrader id appears
twice). :func:`read_notebook` turns the first kinds into one-line :class:`UserError` messages;
:func:`repair` fixes the last kinds against the released exercise and says what it did, so the
rest of the notebook is graded normally.
"""

from __future__ import annotations

import ast
import functools
import json
import uuid
from collections.abc import Iterable
from copy import deepcopy
from pathlib import Path

import nbformat
from nbformat.notebooknode import NotebookNode

from rlcourse.grading.course import RELEASE_DIR, SOURCE_DIR, assignments, source_notebook_path
from rlcourse.grading.errors import UserError

METADATA_KEY = "rlcourse"


def read_notebook(path: str | Path) -> NotebookNode:
    """Read ``path`` as a version-4 notebook or raise a one-line :class:`UserError`."""
    path = Path(path)
    if not path.is_file():
        raise UserError(f"{path}: no such file")
    try:
        text = path.read_text(encoding="utf-8")
    except UnicodeDecodeError:
        raise UserError(f"{path}: not a notebook (the file is not UTF-8 text)") from None
    try:
        data = json.loads(text)
    except json.JSONDecodeError as err:
        kind = "a notebook file" if path.suffix == ".ipynb" else "a notebook"
        raise UserError(
            f"{path}: not {kind} with valid JSON (line {err.lineno}, column {err.colno}: "
            f"{err.msg})"
        ) from None
    if not isinstance(data, dict) or not isinstance(data.get("cells"), list):
        raise UserError(f"{path}: valid JSON but not a Jupyter notebook (it has no 'cells' list)")
    try:
        nb = nbformat.reads(text, as_version=4)
    except Exception as err:  # nbformat raises several types for damaged notebooks
        first = str(err).strip().splitlines()[0] if str(err).strip() else type(err).__name__
        raise UserError(f"{path}: not a readable notebook ({first})") from None
    return nb


def grade_id(cell: NotebookNode) -> str | None:
    """The nbgrader id of a graded, solution or locked cell, else ``None``."""
    meta = cell.get("metadata", {}).get("nbgrader", {})
    if meta.get("grade") or meta.get("solution") or meta.get("locked") or meta.get("task"):
        return meta.get("grade_id")
    return None


def is_test_cell(cell: NotebookNode) -> bool:
    """True for an autograded code cell (a test cell with points)."""
    meta = cell.get("metadata", {}).get("nbgrader", {})
    return cell.cell_type == "code" and bool(meta.get("grade")) and not meta.get("solution")


def top_level(nb: NotebookNode, *, answers: bool) -> list[ast.stmt]:
    """The top-level statements of ``nb``'s answer cells (``answers=True``) or of its locked
    non-test code cells (``answers=False``); a cell that does not parse contributes none."""
    found: list[ast.stmt] = []
    for cell in nb.cells:
        meta = cell.get("metadata", {}).get("nbgrader", {})
        if cell.cell_type != "code" or is_test_cell(cell):
            continue
        if bool(meta.get("solution")) != answers:
            continue
        try:
            found += ast.parse(cell.source).body
        except SyntaxError:
            continue
    return found


def test_cells(nb: NotebookNode) -> list[NotebookNode]:
    """The test cells of ``nb``, in order."""
    return [cell for cell in nb.cells if is_test_cell(cell)]


def release_notebook(root: Path, assignment: str) -> NotebookNode:
    """The released (student) version of ``assignment``."""
    path = root / RELEASE_DIR / assignment / f"{assignment}.ipynb"
    if not path.is_file():
        raise UserError(f"{path} is missing; run `rlcourse release` first")
    return read_notebook(path)


def source_notebook(root: Path, assignment: str) -> NotebookNode:
    """The source (solution) version of ``assignment``."""
    return read_notebook(root / SOURCE_DIR / assignment / f"{assignment}.ipynb")


def _ids(nb: NotebookNode) -> set[str]:
    return {gid for gid in (grade_id(c) for c in nb.cells) if gid}


@functools.cache
def _ids_of_file(path: Path, version: tuple[int, int]) -> frozenset[str]:
    """The grade ids of the notebook at ``path`` as it was at ``version`` (its time and size):
    read once per process, not once per submission."""
    return frozenset(_ids(read_notebook(path)))


def assignment_of(nb: NotebookNode, root: Path) -> str | None:
    """The assignment ``nb`` belongs to, by its cells: the exercise whose nbgrader cell ids
    it shares most. Its ``rlcourse`` metadata (which a student can edit) only decides when no
    cell id matches; ``None`` if neither says."""
    ids = _ids(nb)
    best, best_overlap = None, 0
    for name in assignments(root):
        path = source_notebook_path(root, name)
        st = path.stat()
        overlap = len(ids & _ids_of_file(path, (st.st_mtime_ns, st.st_size)))
        if overlap > best_overlap:
            best, best_overlap = name, overlap
    if best is not None:
        return best
    named = nb.metadata.get(METADATA_KEY, {}).get("assignment")
    return str(named) if named else None


def require_assignment_notebook(nb: NotebookNode, root: Path, path: Path, expected: str | None):
    """Return the assignment of ``nb`` or raise a :class:`UserError` saying what is wrong."""
    found = assignment_of(nb, root)
    if found is None or not any(grade_id(c) for c in nb.cells):
        raise UserError(
            f"{path}: not an rlcourse exercise (no graded cells); open the notebook from "
            f"exercises/ and work in it"
        )
    if expected is not None and found != expected:
        raise UserError(f"{path}: this is a notebook of assignment {found!r}, not {expected!r}")
    return found


def repair(nb: NotebookNode, reference: NotebookNode) -> tuple[NotebookNode, list[str]]:
    """Undo the damage that would stop nbgrader from grading ``nb``; return it with notes.

    - Adjacent answer cells with one id (a split cell) are joined back into one.
    - A cell whose nbgrader id appears more than once otherwise (a copied cell) keeps its id on
      the first copy only; the others stay in the notebook as ordinary cells and still run.
    - A graded, solution or locked cell of ``reference`` that is missing (deleted, or its
      metadata removed) is put back where the exercise had it, with the exercise's contents.
    """
    nb = deepcopy(nb)
    notes: list[str] = []
    nb.cells, joined = _join_split_answers(nb.cells)
    for gid, parts in joined:
        notes.append(
            f"answer cell {gid!r} was split in {parts} parts (its id was in each); they were "
            "joined back and graded as one cell"
        )
    seen: dict[str, int] = {}
    for cell in nb.cells:
        gid = grade_id(cell)
        if gid is None:
            continue
        seen[gid] = seen.get(gid, 0) + 1
        if seen[gid] > 1:
            # nbgrader's own de-duplication keeps the last copy and then trips over the ids
            # (issue #1083); the first copy is the one the student most likely edited.
            del cell.metadata["nbgrader"]
            cell.metadata.pop("deletable", None)
            cell.metadata.pop("editable", None)
    for gid, count in seen.items():
        if count > 1:
            notes.append(
                f"cell {gid!r} appeared {count} times (a split or copied cell): the first copy "
                f"was graded, the others ran as ordinary code"
            )

    present = _ids(nb)
    cell_ids: set[str] = set()
    ref_cells = [c for c in reference.cells if grade_id(c)]
    for index, ref in enumerate(ref_cells):
        gid = grade_id(ref)
        if gid in present:
            continue
        position = 0
        for prev in reversed(ref_cells[:index]):
            prev_id = grade_id(prev)
            where = _position_of(nb.cells, prev_id)
            if where is not None:
                position = where + 1
                break
        nb.cells.insert(position, deepcopy(ref))
        present.add(gid)
        kind = "test cell" if is_test_cell(ref) else "cell"
        if ref.get("metadata", {}).get("nbgrader", {}).get("solution"):
            kind = "answer cell"
        notes.append(f"{kind} {gid!r} was missing and was restored from the exercise")
    # A copied cell also copies its notebook cell id, which nbformat would rename noisily.
    for cell in nb.cells:
        if cell.get("id") in cell_ids or "id" not in cell:
            cell["id"] = uuid.uuid4().hex[:8]
        cell_ids.add(cell["id"])
    return nb, notes


def _join_split_answers(cells: list[NotebookNode]) -> tuple[list[NotebookNode], list]:
    """Join runs of adjacent code cells carrying the same answer cell's id.

    JupyterLab's split command copies the cell's metadata into both halves, so a student who
    splits an answer cell (perhaps mid-function) leaves two cells with one id; joined in
    order they are the code the student wrote.
    """
    out: list[NotebookNode] = []
    joined: dict[str, int] = {}
    for cell in cells:
        meta = cell.get("metadata", {}).get("nbgrader", {})
        prev = out[-1] if out else None
        if (
            prev is not None
            and cell.cell_type == "code"
            and prev.cell_type == "code"
            and meta.get("solution")
            and grade_id(cell) is not None
            and grade_id(cell) == grade_id(prev)
        ):
            prev.source = prev.source.rstrip("\n") + "\n" + cell.source
            joined[grade_id(cell)] = joined.get(grade_id(cell), 1) + 1
            continue
        out.append(cell)
    return out, list(joined.items())


def _position_of(cells: Iterable[NotebookNode], gid: str | None) -> int | None:
    for i, cell in enumerate(cells):
        if grade_id(cell) == gid:
            return i
    return None
