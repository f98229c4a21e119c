"""The course's own implementation of what an exercise asks for is not there when it is graded.

The package a student imports holds reference versions of most exercise functions
(``rlcourse.advantages.gae``, ``rlcourse.dqn.double_dqn_targets``,
``rlcourse.planning.value_iteration``...). A notebook that calls them instead of writing them
would pass every test. At grading, the student's kernel sees a copy of the package in which
each library function named like one of the exercise's answer functions raises instead
(:func:`redacted_package`); the copy is bound over the package in the student's sandbox, so
the real source is not there to read. The trusted kernel keeps the real package. The error
names what was called, so the feedback and the batch summary say why the test failed.
"""

from __future__ import annotations

import ast
import compileall
import functools
import hashlib
import os
import shutil
import tempfile
from pathlib import Path

from nbformat.notebooknode import NotebookNode

import rlcourse
from rlcourse.grading.notebooks import top_level

#: Marks the message of a call of a function the exercise asks the student to write.
MARKER = "OwnWorkError"
#: Parts of the package a student never calls for an exercise function.
SKIP = ("grading", "figures", "experiments", "engines")


def _package() -> Path:
    return Path(rlcourse.__file__).resolve().parent


@functools.cache
def library_functions() -> dict[str, list[str]]:
    """Top-level function name -> the package's modules (dotted) that define it (read once
    per process: parsing the package costs a few tenths of a second)."""
    found: dict[str, list[str]] = {}
    root = _package()
    for path in sorted(root.rglob("*.py")):
        rel = path.relative_to(root)
        if rel.parts[0] in SKIP or "__pycache__" in rel.parts:
            continue
        module = ".".join(("rlcourse", *rel.with_suffix("").parts)).removesuffix(".__init__")
        for node in ast.parse(path.read_text(encoding="utf-8")).body:
            if isinstance(node, ast.FunctionDef) and not node.name.startswith("_"):
                found.setdefault(node.name, []).append(module)
    return found


def own_work(source: NotebookNode) -> list[tuple[str, str]]:
    """``(module, function)`` of the package that share a name with a function the exercise's
    answer cells define, less those the exercise's metadata lists under
    ``rlcourse.library_allowed`` (a name its own set-up code needs)."""
    allowed = set(source.metadata.get("rlcourse", {}).get("library_allowed", []))
    library = library_functions()
    pairs = []
    for node in top_level(source, answers=True):
        if isinstance(node, ast.FunctionDef) and node.name not in allowed:
            pairs += [(m, node.name) for m in library.get(node.name, [])]
    return sorted(set(pairs))


def _stub(module: str, name: str) -> str:
    message = (
        f"{MARKER}: the exercise asks you to write {name} yourself; {module}.{name} is not "
        "available when your notebook is graded"
    )
    return (
        f"\n\ndef {name}(*args, **kwargs):  # the grader's copy: see rlcourse.grading.own_work\n"
        f"    raise RuntimeError({message!r})\n"
    )


@functools.cache
def _redacted(pairs: tuple[tuple[str, str], ...], cache: Path | None) -> Path | None:
    return _make_redacted(list(pairs), cache)


def redacted_package(pairs: list[tuple[str, str]], cache: Path | None = None) -> Path | None:
    """A copy of the package with each of ``pairs`` replaced by a function that raises
    (``None`` when there is nothing to hide); made once per process and list (see
    ``_make_redacted``)."""
    return _redacted(tuple(pairs), cache)


def _make_redacted(pairs: list[tuple[str, str]], cache: Path | None = None) -> Path | None:
    """A copy of the package with each of ``pairs`` replaced by a function that raises
    (``None`` when there is nothing to hide). Made once per package version and list, and
    compiled, so a kernel's imports cost what they cost with the real package."""
    if not pairs:
        return None
    root = _package()
    h = hashlib.sha256(repr(pairs).encode())
    for path in sorted(root.rglob("*.py")):
        stat = path.stat()
        h.update(f"{path.relative_to(root)}:{stat.st_mtime_ns}:{stat.st_size}".encode())
    cache = cache or Path(tempfile.gettempdir())
    dest = cache / f"rlcourse-graded-{h.hexdigest()[:16]}" / "rlcourse"
    if dest.is_dir():
        return dest
    work = Path(tempfile.mkdtemp(prefix=".rlcourse-graded-", dir=cache))
    copy = work / "rlcourse"
    shutil.copytree(root, copy, ignore=shutil.ignore_patterns("__pycache__", "*.pyc"))
    by_module: dict[str, list[str]] = {}
    for module, name in pairs:
        by_module.setdefault(module, []).append(name)
    for module, names in by_module.items():
        rel = Path(*module.split(".")[1:])
        path = copy / rel / "__init__.py" if (copy / rel).is_dir() else copy / f"{rel}.py"
        with path.open("a", encoding="utf-8") as f:
            f.writelines(_stub(module, n) for n in names)
    compileall.compile_dir(copy, quiet=1, workers=1)
    for path in [work, *work.rglob("*")]:  # readable by the sandbox's unprivileged uid
        path.chmod(0o755 if path.is_dir() else 0o644)
    try:
        os.rename(work, dest.parent)
    except OSError:  # another worker made it first
        shutil.rmtree(work, ignore_errors=True)
    return dest
