"""The feedback page a student gets back: their graded notebook as HTML, with scores.

nbgrader's feedback template, filled from the grader's own result (not re-read from the
gradebook, which holds the same numbers), and fixed where it reads badly: the index names
each question instead of "Test cell" five times, long error lines wrap instead of being
clipped, hidden-test source and the tracebacks quoting it are removed, and math is typeset
by a local copy of MathJax (``feedback/_assets``), never a CDN.
"""

from __future__ import annotations

import copy
import functools
import html
import re
import shutil
from pathlib import Path

import nbgrader
from nbconvert.exporters import HTMLExporter, TemplateExporter
from nbconvert.filters.highlight import Highlight2HTML
from nbconvert.filters.widgetsdatatypefilter import WidgetsDataTypeFilter
from nbconvert.preprocessors import CSSHTMLHeaderPreprocessor
from nbformat.notebooknode import NotebookNode
from traitlets.config import Config

from rlcourse.grading.notebooks import grade_id, is_test_cell
from rlcourse.grading.preprocessors import GradingNotes, HideHiddenTests
from rlcourse.grading.results import StudentResult, write_atomic

_TEMPLATES = Path(nbgrader.__file__).parent / "server_extensions" / "formgrader"
_BOOTSTRAP = _TEMPLATES / "static" / "node_modules" / "bootstrap" / "dist" / "css"
_MATHJAX = Path(__file__).resolve().parents[2] / "book" / "_vendor" / "mathjax"
_CDN_SCRIPT = re.compile(r"<script[^>]*src=\"https?://[^\"]*\"[^>]*>\s*</script>", re.I)
_IMG_WITHOUT_ALT = re.compile(r"<img(?![^>]*\balt=)", re.I)
_WRAP_CSS = (
    "<style>div.output_area pre, div.output_text pre, div.output_error pre "
    "{white-space: pre-wrap; word-break: break-word;}</style>"
)


def question_titles(nb: NotebookNode) -> dict[str, str]:
    """grade id of each test cell -> the heading of the question it belongs to."""
    titles, heading = {}, ""
    for cell in nb.cells:
        if cell.cell_type == "markdown":
            for line in cell.source.splitlines():
                if line.startswith("#"):
                    heading = line.lstrip("#").strip()
                    break
        elif is_test_cell(cell):
            gid = grade_id(cell)
            titles[gid] = f"{heading}: {gid}" if heading else gid
    return titles


def _assets(out: Path) -> str:
    """Copy MathJax next to the feedback once; return its URL relative to a feedback page."""
    target = out / "feedback" / "_assets" / "mathjax"
    if not (target / "tex-mml-chtml.js").is_file():
        if not (_MATHJAX / "tex-mml-chtml.js").is_file():
            return ""
        tmp = target.with_name(f".mathjax-{id(target)}")
        shutil.copytree(_MATHJAX, tmp, dirs_exist_ok=True)
        try:
            tmp.replace(target)
        except OSError:  # another worker copied it first
            shutil.rmtree(tmp, ignore_errors=True)
    return "../../_assets/mathjax/tex-mml-chtml.js"


class _CachedHighlight(Highlight2HTML):
    """nbconvert's code highlighting, remembered per source: the exercise's own cells (tests,
    set-up, the questions' code) are the same on every page of a class, and highlighting
    them again was two thirds of a feedback page's CPU."""

    def __call__(self, source, language=None, metadata=None):  # noqa: ANN001, ANN204
        magics = (metadata or {}).get("magics_language")
        return self._cached(source, language or self.pygments_lexer, magics)

    @functools.lru_cache(maxsize=1024)  # noqa: B019 -- one highlighter per worker
    def _cached(self, source: str, language: str | None, magics: str | None) -> str:
        meta = {"magics_language": magics} if magics else None
        return super().__call__(source, language, meta)


class _FeedbackExporter(HTMLExporter):
    """nbconvert's HTML exporter without its final BeautifulSoup pass.

    That pass re-parses the whole page (some 190 kB, most of it inline CSS) to give images
    an alt text and cells of the JupyterLab template a tab index: 0.45 s of CPU a page, as
    much as the rest of the page together. The feedback template is the classic one, whose
    cells have no such classes, so only the alt text is kept, added by a regular expression.
    """

    def from_notebook_node(  # type: ignore[override]
        self, nb: NotebookNode, resources: dict | None = None, **kw
    ) -> tuple[str, dict]:
        lang = nb.metadata.get("language_info", {})
        lexer = lang.get("pygments_lexer", lang.get("name", None))
        highlight = self.filters.get("highlight_code") or self._highlighter(lexer)
        resources = self._init_resources(resources)
        data_types = WidgetsDataTypeFilter(
            notebook_metadata=self._nb_metadata, parent=self, resources=resources
        )
        self.register_filter("highlight_code", highlight)
        self.register_filter("filter_data_type", data_types)
        body, resources = TemplateExporter.from_notebook_node(self, nb, resources, **kw)
        alt = '<img alt="No description has been provided for this image"'
        return _IMG_WITHOUT_ALT.sub(alt, body), resources

    def _highlighter(self, lexer: str | None) -> _CachedHighlight:
        made = self.__dict__.setdefault("_highlighters", {})
        if lexer not in made:
            made[lexer] = _CachedHighlight(pygments_lexer=lexer, parent=self)
        return made[lexer]


@functools.cache
def _exporter() -> HTMLExporter:
    """nbgrader's feedback template, made once per process: a new exporter compiles its
    templates again, which cost more CPU than rendering a page."""
    c = Config()
    c.HTMLExporter.template_name = "feedback"
    c.HTMLExporter.extra_template_basedirs = [str(_TEMPLATES / "templates")]
    c.HTMLExporter.extra_template_paths = [str(_BOOTSTRAP)]
    return _FeedbackExporter(config=c)


def _feedback_path(out: Path, assignment: str, student: str) -> Path:
    return out / "feedback" / student / assignment / f"{assignment}.html"


def write_feedback(nb: NotebookNode, result: StudentResult, out: Path, assignment: str) -> Path:
    """Write the feedback page of a graded notebook; on failure, the plain page with why."""
    try:
        return _write_feedback(nb, result, out, assignment)
    except Exception as err:  # the student still gets a page, and the notes say why
        result.notes.append(
            f"the full feedback page could not be made ({type(err).__name__}: {err})"
        )
        return write_plain_feedback(result, out, assignment)


def _write_feedback(nb: NotebookNode, result: StudentResult, out: Path, assignment: str) -> Path:
    scores = {c.grade_id: c for c in result.cells}
    nb = copy.deepcopy(nb)
    for cell in nb.cells:
        meta = cell.get("metadata", {}).get("nbgrader")
        if not meta:
            continue
        meta["comment"] = None
        gid = meta.get("grade_id")
        if gid in scores:
            meta["score"] = scores[gid].score
            meta["points"] = scores[gid].max_score
    c = Config()
    c.GradingNotes.notes = {result.student: result.notes}
    resources = {
        "config_dir": str(out / "feedback" / "_assets"),  # no custom.css is looked up there
        "nbgrader": {
            "notebook": assignment,
            "assignment": assignment,
            "student": result.student,
            "score": result.score,
            "max_score": result.max_score,
            "late_penalty": 0,
        },
    }
    for pre in (HideHiddenTests(), GradingNotes(config=c), CSSHTMLHeaderPreprocessor()):
        nb, resources = pre.preprocess(nb, resources)
    body, _ = _exporter().from_notebook_node(nb, resources=resources)
    titles = question_titles(nb)

    def name(match: re.Match) -> str:
        gid = match.group(1)
        return f'<a href="#{gid}">{html.escape(titles.get(gid, gid))}</a>'

    body = re.sub(r'<a href="#([^"]+)">Test cell</a>', name, body)
    mathjax = _assets(out)
    local = (
        "<script>window.MathJax = {tex: {inlineMath: [['$', '$'], ['\\\\(', '\\\\)']]}};"
        f'</script><script src="{mathjax}"></script>'
        if mathjax
        else ""
    )
    body = _CDN_SCRIPT.sub(lambda _: local, body, count=1)
    body = _CDN_SCRIPT.sub("", body).replace("</head>", _WRAP_CSS + "</head>", 1)
    path = _feedback_path(out, assignment, result.student)
    write_atomic(path, body)
    return path


def write_plain_feedback(result: StudentResult, out: Path, assignment: str) -> Path:
    """A short page for a submission that could not be run: the score and the reasons."""
    notes = "".join(f"<li>{html.escape(n)}</li>" for n in result.notes)
    path = _feedback_path(out, assignment, result.student)
    write_atomic(
        path,
        f"<!DOCTYPE html><html><head><meta charset='utf-8'><title>{assignment}: "
        f"{html.escape(result.student)}</title></head><body><h1>{assignment}: feedback for "
        f"{html.escape(result.student)}</h1><p>Score: {result.score:g} / "
        f"{result.max_score:g}</p><p>Your submission could not be run, so every test scored "
        f"0:</p><ul>{notes}</ul></body></html>\n",
    )
    return path
