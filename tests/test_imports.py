"""The package's imports point one way: no cycle, and no algorithm that loads the views.

A trainer's progress bar asks :mod:`rlcourse.book_build` whether the book is being built, not
the slider module; the two renderings of a slider panel share :mod:`rlcourse.slider_parts`
instead of importing each other; :mod:`rlcourse.prediction` does not re-export the random-walk
experiments that are built on it. The cycle check reads every module's imports, those inside
functions too: moving an import into a function hides a cycle from Python, not from a reader.
"""

from __future__ import annotations

import ast
import json
import subprocess
import sys
from collections.abc import Iterator
from pathlib import Path

import pytest

from tests.conftest import ROOT

PACKAGE = ROOT / "rlcourse"


def _module_name(path: Path) -> str:
    name = ".".join(path.relative_to(ROOT).with_suffix("").parts)
    return name.removesuffix(".__init__")


MODULES: dict[str, Path] = {_module_name(p): p for p in sorted(PACKAGE.rglob("*.py"))}


def _imported(module: str, *, everywhere: bool = True) -> set[str]:
    """The ``rlcourse`` modules that ``module`` imports: at its top level, or anywhere in it.

    ``from a.b import c`` counts ``a.b`` and, when it is a module, ``a.b.c``; importing a
    module also runs its packages' ``__init__`` (``a.b`` for ``a.b.c``), which counts too,
    except for the packages ``module`` lives in (and ``rlcourse`` itself, which every module
    is inside).
    """
    tree = ast.parse(MODULES[module].read_text(encoding="utf-8"))
    nodes = ast.walk(tree) if everywhere else _outside_functions(tree)
    names: set[str] = set()
    for node in nodes:
        if isinstance(node, ast.Import):
            names |= {alias.name for alias in node.names}
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            names.add(node.module)
            names |= {f"{node.module}.{alias.name}" for alias in node.names}
    found = set()
    for name in names:
        parts = name.split(".")
        for i in range(2, len(parts) + 1):
            target = ".".join(parts[:i])
            if target in MODULES and target != module and not module.startswith(target + "."):
                found.add(target)
    return found


def _outside_functions(node: ast.AST) -> Iterator[ast.AST]:
    """The nodes that run when the module is imported: a class body or a guarded import
    (``if``, ``try``) does, a function body does not."""
    for child in ast.iter_child_nodes(node):
        if not isinstance(child, ast.FunctionDef | ast.AsyncFunctionDef | ast.Lambda):
            yield child
            yield from _outside_functions(child)


def _cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """The strongly connected components of more than one module (Tarjan's algorithm)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    found: list[list[str]] = []

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        on_stack.add(v)
        for w in sorted(graph[v]):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            component = []
            while True:
                w = stack.pop()
                on_stack.discard(w)
                component.append(w)
                if w == v:
                    break
            if len(component) > 1:
                found.append(sorted(component))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return found


def test_no_module_of_the_package_is_in_an_import_cycle() -> None:
    graph = {module: _imported(module) for module in MODULES}
    assert _cycles(graph) == []


def test_the_cycle_check_finds_a_cycle_and_sees_imports_inside_functions() -> None:
    graph = {"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}
    assert _cycles(graph) == [["a", "b", "c"]]
    # interactive_figure imports the live panel when it makes one
    assert "rlcourse.live_panel" in _imported("rlcourse.widgets")
    assert "rlcourse.live_panel" not in _imported("rlcourse.widgets", everywhere=False)


def test_the_two_slider_renderings_do_not_import_each_other() -> None:
    # The live panel never imports the entry point; the entry point loads the live panel (and
    # anywidget with it) only when a live panel is asked for.
    assert "rlcourse.widgets" not in _imported("rlcourse.live_panel")
    assert "rlcourse.live_panel" not in _imported("rlcourse.widgets", everywhere=False)
    for module in ("rlcourse.widgets", "rlcourse.live_panel"):
        assert "rlcourse.slider_parts" in _imported(module, everywhere=False), module


def _loaded_by(module: str) -> set[str]:
    """The modules a fresh interpreter holds after ``import module``."""
    code = f"import json, sys, {module}; print(json.dumps(sorted(sys.modules)))"
    proc = subprocess.run(
        [sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True, check=True
    )
    return set(json.loads(proc.stdout.splitlines()[-1]))


@pytest.mark.parametrize(
    ("module", "not_loaded"),
    [
        # every trainer imports the progress bar
        (
            "rlcourse.progress",
            {"rlcourse.widgets", "rlcourse.slider_parts", "rlcourse.live_panel"},
        ),
        ("rlcourse.live_panel", {"rlcourse.widgets"}),
        ("rlcourse.widgets", {"rlcourse.live_panel", "anywidget"}),
        (
            "rlcourse.prediction",
            {"rlcourse.random_walk_experiments", "rlcourse.random_walk_engine"},
        ),
    ],
)
def test_importing_a_module_loads_nothing_that_points_back(module, not_loaded) -> None:
    loaded = _loaded_by(module)
    assert module in loaded
    assert not_loaded & loaded == set()
