"""The book builds strictly (warnings as errors, every chapter executed) and is self-contained:
no page loads anything from off the site."""

from __future__ import annotations

import re
from pathlib import Path

import pytest
import yaml

from tests.conftest import ROOT

pytestmark = pytest.mark.xdist_group("book")


def toc_files() -> list[str]:
    toc = yaml.safe_load((ROOT / "book" / "_toc.yml").read_text())
    files = [toc["root"]]
    for part in toc["parts"]:
        files += [entry["file"] for entry in part["chapters"]]
    return files


def test_every_page_is_built(built_book: Path) -> None:
    for page in toc_files():
        assert (built_book / f"{page}.html").is_file(), f"{page} was not built"


def test_chapters_are_executed_and_have_figures(built_book: Path) -> None:
    chapters = [p for p in toc_files() if p.startswith("chapters/")]
    assert len(chapters) >= 2
    for page in chapters:
        text = (built_book / f"{page}.html").read_text(encoding="utf-8")
        assert 'class="cell_output' in text, f"{page} shows no executed output"
        assert "<img" in text, f"{page} has no figure"
        assert "Traceback" not in text, f"{page} shows a traceback"


def test_exercise_pages_show_the_release_unexecuted(built_book: Path) -> None:
    pages = [p for p in toc_files() if p.startswith("exercises/")]
    assert pages, "the exercises appear in the book"
    for page in pages:
        text = (built_book / f"{page}.html").read_text(encoding="utf-8")
        assert "YOUR CODE HERE" in text
        assert "BEGIN SOLUTION" not in text and "HIDDEN TESTS" not in text
        assert 'class="cell_output' not in text, f"{page} must not be executed"


def test_each_chapter_links_its_exercise(built_book: Path) -> None:
    for page in toc_files():
        if page.startswith("chapters/"):
            text = (built_book / f"{page}.html").read_text(encoding="utf-8")
            assert re.search(r'href="\.\./exercises/ex\d\d-[\w-]+/ex\d\d-[\w-]+\.html', text), (
                f"{page} does not link its exercise"
            )


def test_no_page_loads_anything_from_off_the_site(built_book: Path) -> None:
    loaders = re.compile(r"<(script|link|img|iframe|source)\b[^>]*\b(src|href)=\"([^\"]+)\"")
    for html in built_book.rglob("*.html"):
        for _tag, _attr, url in loaders.findall(html.read_text(encoding="utf-8")):
            assert not re.match(r"(https?:)?//", url), f"{html.name} loads {url}"
    assert (built_book / "_static" / "mathjax" / "tex-mml-chtml.js").is_file()
    assert (built_book / "_static" / "require.min.js").is_file()
