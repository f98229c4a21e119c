"""Feedback that travels: a student's page carries its maths as MathML, with no script and no
folder beside it, so that it renders when it is uploaded alone; every formula of the
exercises converts; the summary's charts write each bar's count as a number."""

from __future__ import annotations

import re
import shutil
from collections import Counter
from pathlib import Path

import bs4
import nbformat
import pytest
from nbconvert.filters.markdown_mistune import IPythonRenderer, MarkdownWithMath

from rlcourse.grading.feedback import _MathInline, markdown_with_mathml, write_feedback
from rlcourse.grading.notebooks import grade_id
from rlcourse.grading.notebooks import test_cells as graded_cells
from rlcourse.grading.reports import _bars
from rlcourse.grading.results import CellResult, StudentResult
from tests.conftest import ROOT
from tests.grading_helpers import solution

A = "ex01-mdp"
HEAVY = "ex04-mc-td"  # an aligned environment, \mathbf, and maths in its questions' titles
MAX_FALLBACKS = 3  # formulas of the exercises allowed to show as TeX source
TEX_LEFT = re.compile(r"\$|\\\(|\\\[|\\begin\{")
OUTPUT_TEXT = "a price of $5, and $x$ as the student printed it\n"


class _Counting(IPythonRenderer):
    """A renderer that only counts the formulas the feedback's markdown parser finds."""

    def __init__(self) -> None:
        super().__init__(escape=False)
        self.found: list[str] = []

    def inline_math(self, body: str) -> str:
        self.found.append(body)
        return ""

    block_math = inline_math

    def latex_environment(self, name: str, body: str) -> str:
        self.found.append(body)
        return ""


def _formulas(source: str) -> list[str]:
    counting = _Counting()
    MarkdownWithMath(renderer=counting, inline=_MathInline(hard_wrap=False)).render(source)
    return counting.found


def _graded_page(out: Path, assignment: str) -> Path:
    """The feedback page of ``assignment``'s solution, every test passed, with outputs a
    graded notebook has: printed text with dollar signs in it, and a ``text/latex`` result."""
    nb = solution(assignment)
    first = next(c for c in nb.cells if c.cell_type == "code")
    first.outputs = [
        nbformat.v4.new_output("stream", name="stdout", text=OUTPUT_TEXT),
        nbformat.v4.new_output(
            "display_data", data={"text/latex": r"$\hat q(s, a) = \gamma^2$", "text/plain": "q"}
        ),
    ]
    points = {grade_id(c): float(c.metadata.nbgrader["points"]) for c in graded_cells(nb)}
    cells = [CellResult(gid, p, p) for gid, p in points.items()]
    total = sum(c.score for c in cells)
    result = StudentResult("s1", out / "s1.ipynb", total, total, cells, graded=True)
    page = write_feedback(nb, result, out, assignment)
    assert result.notes == [], "the full page was made, not the plain one"
    return page


def _prose(fragment: str) -> str:
    """The text of an HTML fragment without its maths and code."""
    soup = bs4.BeautifulSoup(fragment, "html.parser")
    for el in soup.find_all(["math", "code", "pre"]):
        el.decompose()
    return soup.get_text()


@pytest.mark.parametrize("assignment", [A, HEAVY])
def test_a_feedback_page_carries_its_maths(tmp_path: Path, assignment: str) -> None:
    page = _graded_page(tmp_path, assignment)
    body = page.read_text(encoding="utf-8")
    soup = bs4.BeautifulSoup(body, "html.parser")
    formulas = sum(
        len(_formulas(c.source)) for c in solution(assignment).cells if c.cell_type == "markdown"
    )
    assert formulas > 10
    # every formula of the markdown, and the text/latex output
    assert len(soup.select("div.text_cell_render math")) == formulas
    assert soup.select("div.output_latex math"), "a text/latex output is typeset too"
    assert "<script" not in body.lower(), "the page runs no script"
    assert "mathjax" not in body.lower()
    assert sorted(p.name for p in (tmp_path / "feedback").iterdir()) == ["s1"], "no _assets"
    left = TEX_LEFT.findall("".join(_prose(str(d)) for d in soup.select("div.text_cell_render")))
    assert left == [], f"TeX delimiters left in the markdown text: {left}"
    # a program's output is its text: its dollar signs are not maths
    printed = [pre.get_text() for pre in soup.select("div.output_text pre, div.output_stream pre")]
    assert any(OUTPUT_TEXT.strip() in text for text in printed), printed


def test_the_index_typesets_the_maths_in_question_titles(tmp_path: Path) -> None:
    soup = bs4.BeautifulSoup(
        _graded_page(tmp_path, HEAVY).read_text(encoding="utf-8"), "html.parser"
    )
    title = soup.find("a", href="#test_td_lambda_episode")
    assert title is not None and title.find("math") is not None, title
    assert "$" not in title.get_text()


def test_markdown_maths_is_converted_and_nothing_else() -> None:
    source = (
        "Costs \\$5 or \\$6, `code $x$ stays`, $a^2$, \\(b_1\\), \\\\(c_1\\\\), $$d = 1$$ and\n\n"
        "\\[e_1\\]\n\n```\nprint('$f$')\n```\n\n"
        "\\begin{aligned} g &= 1 \\\\ h &\\leftarrow 2 \\end{aligned}\n"
    )
    out = markdown_with_mathml({}, source)
    soup = bs4.BeautifulSoup(out, "html.parser")
    assert len(soup.find_all("math")) == 6, out
    assert len(soup.find_all("math", display="block")) == 3
    assert soup.find("mtable") is not None, "aligned is set as a table (latex2mathml: align*)"
    assert "Costs $5 or $6" in soup.get_text()
    assert [c.get_text() for c in soup.find_all("code")] == ["code $x$ stays", "print('$f$')\n"]


def test_a_formula_that_cannot_be_converted_shows_its_source() -> None:
    out = markdown_with_mathml({}, "Known $x$, unknown $\\frobnicate{y}$ and $$\\frobnicate{z}$$.")
    soup = bs4.BeautifulSoup(out, "html.parser")
    assert len(soup.find_all("math")) == 1
    assert [c.get_text() for c in soup.select("code.tex")] == [
        "\\frobnicate{y}",
        "\\frobnicate{z}",
    ]


def test_letters_keep_their_alphabet_and_text_is_escaped() -> None:
    """MathML Core ignores mathvariant: \\mathcal A must be 𝒜 itself, not A in a font."""
    out = markdown_with_mathml(
        {}, "$\\mathcal A \\ne \\hat A$, $\\mathbb R^n$, $\\mathbf w$, $\\text{a<b}$"
    )
    soup = bs4.BeautifulSoup(out, "html.parser")
    letters = [mi.get_text() for mi in soup.find_all("mi")]
    assert {"𝒜", "ℝ", "𝐰"} <= set(letters), letters
    assert "a&lt;b" in out and "a<b" not in out


def test_every_formula_of_every_exercise_converts() -> None:
    """Each formula of the exercises' markdown becomes MathML, or (a handful at most) its TeX
    source in <code>; none is dropped and no delimiter is left in the text."""
    sources = {
        c.source: f"{path.parent.name} cell {i}"
        for folder in ("solutions", "exercises")
        for path in sorted((ROOT / folder).glob("*/*.ipynb"))
        for i, c in enumerate(nbformat.read(path, 4).cells)
        if c.cell_type == "markdown"
    }
    total, fallbacks, problems = 0, [], []
    for source, where in sources.items():
        found = _formulas(source)
        soup = bs4.BeautifulSoup(markdown_with_mathml({}, source), "html.parser")
        shown = [c.get_text() for c in soup.select("code.tex")]
        fallbacks += [f"{where}: {tex}" for tex in shown]
        if len(soup.find_all("math")) + len(shown) != len(found):
            problems.append(f"{where}: {len(found)} formulas, {len(soup.find_all('math'))} shown")
        if TEX_LEFT.search(_prose(str(soup))):
            problems.append(f"{where}: TeX left in the text")
        total += len(found)
    assert total > 300, total
    assert problems == []
    assert len(fallbacks) <= MAX_FALLBACKS, "shown as TeX:\n" + "\n".join(fallbacks)


def test_a_page_renders_its_maths_alone_in_chromium(tmp_path: Path, browser) -> None:  # noqa: ANN001
    """The page copied alone into an empty folder: it asks for nothing else, and its maths is
    laid out by the browser (a sum's index below it in display maths, not beside it)."""
    alone = tmp_path / "alone" / "page.html"
    alone.parent.mkdir()
    shutil.copy(_graded_page(tmp_path, "ex02-dp"), alone)
    context = browser.new_context()
    try:
        page = context.new_page()
        asked: list[str] = []
        page.on("request", lambda request: asked.append(request.url))
        page.goto(alone.as_uri())
        boxes = page.evaluate(
            "[...document.querySelectorAll('math')].map(m => m.getBoundingClientRect())"
            ".map(r => [r.width, r.height])"
        )
        below = page.evaluate(
            "[...document.querySelectorAll('math[display=block] munder')].map(u => "
            "u.children[1].getBoundingClientRect().top >= "
            "u.children[0].getBoundingClientRect().bottom - 2)"
        )
    finally:
        context.close()
    assert asked == [alone.as_uri()]
    assert len(boxes) > 20 and all(w > 0 and h > 0 for w, h in boxes)
    assert below and all(below), below


def test_the_summary_charts_write_their_counts() -> None:
    """Each bar has its count as text above it (the tooltip is not shown on paper)."""
    svg = _bars(Counter({0.0: 3, 1.0: 1, 2.0: 12}), 2.0)
    soup = bs4.BeautifulSoup(svg, "html.parser")
    for title in soup.find_all("title"):
        title.decompose()
    counts = soup.find_all("text", class_="count")
    assert [t.get_text() for t in counts] == ["3", "1", "12"]
    for text, rect in zip(counts, soup.find_all("rect"), strict=True):
        assert 0 < float(text["y"]) <= float(rect["y"]), "the count is above its bar, inside"
    assert "3 scored 0, 1 scored 1, 12 scored 2" == soup.svg["aria-label"]
    # a score nobody got still shows its 0
    empty = bs4.BeautifulSoup(_bars(Counter({0.0: 5}), 2.0), "html.parser")
    assert [t.get_text() for t in empty.find_all("text", class_="count")] == ["5", "0"]
