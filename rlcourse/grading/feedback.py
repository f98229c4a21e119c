"""The feedback page a student gets back: their graded notebook as HTML, with scores.

nbgrader's feedback template, filled from the grader's own result (not re-read from the
gradebook, which holds the same numbers), and fixed where it reads badly: the index names
each question instead of "Test cell" five times, long error lines wrap instead of being
clipped, hidden-test source and the tracebacks quoting it are removed, and the maths is
MathML, converted from the TeX when the page is written (:func:`tex_to_mathml`), so that a
page renders alone, with no script and no folder beside it: browsers typeset MathML Core
themselves. A formula that cannot be converted is shown as its TeX source in ``<code>``.
"""

from __future__ import annotations

import copy
import functools
import html
import re
import unicodedata
from pathlib import Path
from xml.etree import ElementTree

import nbgrader
from jinja2 import pass_context
from jinja2.runtime import Context
from latex2mathml.converter import convert_to_element
from nbconvert.exporters import HTMLExporter, TemplateExporter
from nbconvert.filters.highlight import Highlight2HTML
from nbconvert.filters.markdown_mistune import IPythonRenderer, MarkdownWithMath, MathInlineParser
from nbconvert.filters.widgetsdatatypefilter import WidgetsDataTypeFilter
from nbconvert.preprocessors import CSSHTMLHeaderPreprocessor
from nbformat.notebooknode import NotebookNode
from traitlets.config import Config

from rlcourse.grading.mistakes import question_titles
from rlcourse.grading.preprocessors import GradingNotes, HideHiddenTests
from rlcourse.grading.results import StudentResult, write_atomic

_TEMPLATES = Path(nbgrader.__file__).parent / "server_extensions" / "formgrader"
_BOOTSTRAP = _TEMPLATES / "static" / "node_modules" / "bootstrap" / "dist" / "css"
_CDN_SCRIPT = re.compile(r"<script[^>]*src=\"https?://[^\"]*\"[^>]*>\s*</script>", re.I)
# what nbgrader's template puts in for MathJax: a CDN script and its inline configuration
_MATHJAX_BLOCK = re.compile(
    r"<!-- Loading mathjax macro -->.*?<!-- End of mathjax configuration -->", re.S
)
_IMG_WITHOUT_ALT = re.compile(r"<img(?![^>]*\balt=)", re.I)
_LATEX_OUTPUT = re.compile(r'(<div class="output_latex output_subarea[^"]*">)(.*?)(</div>)', re.S)
_WRAP_CSS = (
    "<style>div.output_area pre, div.output_text pre, div.output_error pre "
    "{white-space: pre-wrap; word-break: break-word;}"
    # MathML Core leaves out mtable's alignment attributes, which latex2mathml writes for
    # align and cases, and Chromium aligns a cell's maths by the -webkit- values only (its
    # own default is -webkit-center): the same alignment, the column pairs 2em apart
    "mtd[columnalign=left]{text-align:left;text-align:-webkit-left;padding-left:0}"
    "mtd[columnalign=right]{text-align:right;text-align:-webkit-right;padding-right:0}"
    "mtd[columnalign=left]+mtd[columnalign=right]{padding-left:2em}"
    "mtd[columnalign=left]+mtd[columnalign=left]{padding-left:1em}"
    # the fonts with the OpenType MATH table that stretchy brackets and large operators need,
    # as Windows, macOS and Linux name them: the generic "math" may find none of them
    'math{font-family:"Cambria Math","STIX Two Math","Latin Modern Math",'
    '"DejaVu Math TeX Gyre",math}'
    "math[display=block]{margin:.5em 0;overflow-x:auto}"
    "code.tex.display{display:block;white-space:pre-wrap;margin:.5em 0}</style>"
)
# TeX that latex2mathml does not know, said in TeX that it does and typeset the same
_TEX_SHIMS = (
    (re.compile(r"\\arg(?![A-Za-z])"), r"\\operatorname{arg}"),
    (re.compile(r"\\(begin|end)\{aligned\}"), r"\\\1{align*}"),
)
# latex2mathml writes an unknown command as its own name, and an & outside an environment as
# a bare character: either is a formula it did not understand, though it raised nothing
_NOT_CONVERTED = re.compile(r"\\[A-Za-z]|^&$")
# the operators whose subscript TeX sets below them in display maths (latex2mathml: beside)
_LIMITS = frozenset({"max", "min", "sup", "inf", "lim"})
# the elements whose first child is what they are built on, and those that lay out a row
_SCRIPTED = frozenset({"msub", "msup", "msubsup", "munder", "mover", "munderover"})
_ROWS = frozenset({"math", "mrow", "mtd", "mstyle", "msqrt", "mpadded", "menclose"})
_WORD = re.compile(r"[A-Za-z]{2,}")
_PRIMES = frozenset("\u2032\u2033\u2034\u2057")
_LARGE_OPERATORS = frozenset("\u2211\u220f\u222b\u22c3\u22c2")
_THIN = "0.1667em"
# symbols MathML makes operators and TeX ordinary (\nabla, \partial, |), and closing brackets:
# TeX puts a thin space between them and a named operator
_ORDINARY = ("\u2207", "\u2202", "|", "\u2016")
_CLOSING = (")", "]", "}", "\u27e9", "\u230b", "\u2309")
# a mathvariant's name in Unicode's where it is not the MathML name in capitals
_ALPHABETS = {
    "bold-italic": "BOLD ITALIC",
    "bold-script": "BOLD SCRIPT",
    "bold-fraktur": "BOLD FRAKTUR",
    "bold-sans-serif": "SANS-SERIF BOLD",
    "sans-serif-italic": "SANS-SERIF ITALIC",
    "sans-serif-bold-italic": "SANS-SERIF BOLD ITALIC",
}
# maths in plain text, as MathJax found it: a question's title, a text/latex output
_TEX_IN_TEXT = re.compile(
    r"(?<!\\)\$\$(?P<d1>.+?)(?<!\\)\$\$|\\\[(?P<d2>.+?)\\\]"
    r"|(?P<env>\\begin\{(?P<name>[A-Za-z]+\*?)\}.*?\\end\{(?P=name)\})"
    r"|(?<![\\$])\$(?P<i1>[^$]+?)(?<!\\)\$|\\\((?P<i2>.+?)\\\)",
    re.S,
)


@functools.cache
def _styled(char: str, variant: str) -> str:
    """``char`` in the Unicode alphabet of a MathML ``mathvariant`` (bold z: 𝐳), else itself.

    MathML Core draws ``\\mathbf``, ``\\mathcal`` and ``\\mathbb`` only as these
    characters: Chromium ignores the attribute, and the set 𝒜 would read as the advantage A.
    """
    letter = re.sub(
        r"^(?:LATIN|GREEK) (CAPITAL|SMALL) LETTER ", r"\1 ", unicodedata.name(char, "")
    )
    alphabet = _ALPHABETS.get(variant, variant.upper())
    # Unicode's older letters (ℝ, ℬ, ℋ) fill the holes of its mathematical alphabets
    for name in (f"MATHEMATICAL {alphabet} {letter}", f"{alphabet} {letter}"):
        try:
            return unicodedata.lookup(name)
        except KeyError:
            pass
    return char


@functools.lru_cache(maxsize=4096)  # a class's pages share the exercise's formulas
def tex_to_mathml(tex: str, *, display: bool = False) -> str | None:
    """The MathML of one TeX formula, or None where latex2mathml does not understand it.

    Parameters
    ----------
    tex : str
        The formula without its delimiters (``\\gamma^k``, not ``$\\gamma^k$``).
    display : bool
        Display maths (``$$...$$``), set as a block, rather than inline maths.

    Returns
    -------
    str or None
        A ``<math>`` element without a namespace (an HTML parser gives it its own), whose
        characters are Unicode rather than references; None if the conversion raised or
        left a TeX command or a stray ``&`` in its output.
    """
    for pattern, replacement in _TEX_SHIMS:
        tex = pattern.sub(replacement, tex)
    try:
        math = convert_to_element(tex, display="block" if display else "inline")
    except Exception:  # its own errors, and the IndexError of a brace left open
        return None
    math.attrib.pop("xmlns", None)
    for el in math.iter():
        if el.tag == "merror" or _NOT_CONVERTED.search(el.text or ""):
            return None
        if el.text:
            # latex2mathml keeps symbols as references ("&#x003B3;") and unescapes its whole
            # string at the end, which also lets a "<" of \text{} through raw: decoded here,
            # the tree is escaped once, when it is written
            el.text = html.unescape(el.text)
            variant = el.get("mathvariant", "normal")
            if variant != "normal":
                el.text = "".join(_styled(c, variant) for c in el.text)
        if display and el.tag == "msub" and el[0].tag == "mo" and el[0].text in _LIMITS:
            el.tag = "munder"
    _space_like_tex(math)
    return ElementTree.tostring(math, encoding="unicode")


def _core(el: ElementTree.Element) -> ElementTree.Element:
    """The operator an ``msub``, ``munder``... is built on (MathML's embellished operator)."""
    while el.tag in _SCRIPTED and len(el):
        el = el[0]
    return el


def _space_like_tex(math: ElementTree.Element) -> None:
    """Give latex2mathml's output the spacing TeX gives the same formula.

    MathML Core spaces an operator by its dictionary, or by a thick space either side where
    the dictionary does not know it; TeX by the classes of its neighbours. Where the two
    differ visibly: a named operator (``\\operatorname{clip}(d)``, ``\\ln t``, ``\\arg\\max``)
    has a thin space next to an ordinary symbol and none before a bracket; ``|`` is an
    ordinary symbol; and a prime, a superscript-sized character already, is not raised and
    shrunk again (``s'`` would read as a speck).
    """
    for el in list(math.iter()):
        if el.tag in ("msup", "msubsup") and _prime(el[-1]):
            prime = ElementTree.Element("mo", lspace="0", rspace="0")
            prime.text = _prime(el[-1])
            primed = ElementTree.Element("mrow")
            primed.extend([el[0], prime])
            scripts = list(el)[1:-1]
            el[:] = [primed, *scripts]
            el.tag = "msub" if scripts else "mrow"
        elif el.tag == "mi" and "mathvariant" not in el.attrib and _WORD.fullmatch(el.text or ""):
            el.tag = "mo"  # \log, \ln, \exp: spaced as the named operators below
        elif el.tag == "mo" and el.text in ("|", "\u2016") and "lspace" not in el.attrib:
            el.set("lspace", "0")
            el.set("rspace", "0")
    for row in math.iter():
        if row.tag not in _ROWS:
            continue
        cores = [_core(child) for child in row]
        for i, core in enumerate(cores):
            if core.tag != "mo" or not _WORD.fullmatch(core.text or ""):
                continue
            before = cores[i - 1] if i else None
            after = cores[i + 1] if i + 1 < len(cores) else None
            operator_before = (
                before is None or before.tag == "mo" and before.text not in _ORDINARY + _CLOSING
            )
            symbol_after = after is None or (
                after.tag == "mo" and not _is_op(after) and after.text not in _ORDINARY
            )
            core.set("lspace", "0" if operator_before else _THIN)
            core.set("rspace", "0" if symbol_after else _THIN)


def _prime(el: ElementTree.Element) -> str | None:
    """The primes a superscript is made of (``s'``, ``a^{\\prime}``), if that is all it is."""
    while el.tag == "mrow" and len(el) == 1:
        el = el[0]
    text = el.text or ""
    return text if el.tag in ("mi", "mo") and text and set(text) <= _PRIMES else None


def _is_op(el: ElementTree.Element) -> bool:
    """Whether TeX puts a thin space between a named operator and ``el`` (``\\log\\sum``)."""
    return bool(_WORD.fullmatch(el.text or "")) or (el.text or "") in _LARGE_OPERATORS


def typeset(tex: str, *, display: bool = False) -> str:
    """One formula for the page: its MathML, or else its TeX source in ``<code class="tex">``.

    Parameters
    ----------
    tex : str
        The formula without its delimiters.
    display : bool
        Display maths rather than inline maths.

    Returns
    -------
    str
        HTML: a ``<math>`` element, or a ``<code>`` one that shows the source as it was
        written, so that a formula the converter cannot read is never dropped.
    """
    tex = tex.strip()
    mathml = tex_to_mathml(tex, display=display)
    if mathml is not None:
        return mathml
    kind = "tex display" if display else "tex"
    return f'<code class="{kind}">{html.escape(tex)}</code>'


def typeset_text(text: str) -> str:
    """Plain text as HTML, escaped, with each delimited formula in it typeset.

    For the maths outside markdown that MathJax used to find: a question's title in the
    page's index, and a ``text/latex`` output (``IPython.display.Math``, sympy).
    """

    def formula(match: re.Match) -> str:
        if match["env"]:
            return typeset(match["env"], display=True)
        display = match["d1"] is not None or match["d2"] is not None
        return typeset(next(g for g in match.group("d1", "d2", "i1", "i2") if g), display=display)

    parts, last = [], 0
    for match in _TEX_IN_TEXT.finditer(text):
        parts += [html.escape(text[last : match.start()]), formula(match)]
        last = match.end()
    return "".join(parts) + html.escape(text[last:])


class _MathInline(MathInlineParser):
    """nbconvert's maths in markdown, with ``\\(...\\)`` and ``\\[...\\]`` also read with
    one backslash, as JupyterLab, where the notebook was written, reads them (nbconvert
    wants two, and its markdown took the one backslash for an escaped bracket)."""

    SPECIFICATION = {
        **MathInlineParser.SPECIFICATION,
        "block_math_latex": r"(?s:(?<!\\)\\\\?\[(?P<math_block_latex>.*?)(?<!\\)\\\\?\])",
        "inline_math_latex": r"(?s:(?<!\\)\\\\?\((?P<math_inline_latex>.*?)(?<!\\)\\\\?\))",
    }


class _MathMLRenderer(IPythonRenderer):
    """nbconvert's markdown renderer, with each formula as MathML instead of TeX for MathJax.

    Only what nbconvert's markdown parser reads as maths is converted: a ``$`` in a code span,
    a fenced block or an escaped ``\\$`` stays a dollar sign.
    """

    def inline_math(self, body: str) -> str:
        return typeset(body)

    def block_math(self, body: str) -> str:
        return typeset(body, display=True)

    def latex_environment(self, name: str, body: str) -> str:
        return typeset(f"\\begin{{{name}}}{body}\\end{{{name}}}", display=True)


@pass_context
def markdown_with_mathml(context: Context, source: str) -> str:
    """The feedback template's ``markdown2html``: nbconvert's, with the maths as MathML.

    It is the exporter's configuration, not a method of :class:`_FeedbackExporter`, so that
    an exporter made from that configuration renders the same page.
    """
    renderer = _MathMLRenderer(
        escape=False,
        attachments=context.get("cell", {}).get("attachments", {}),
        path=context.get("resources", {}).get("metadata", {}).get("path", ""),
    )
    return MarkdownWithMath(renderer=renderer, inline=_MathInline(hard_wrap=False)).render(source)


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
    c.HTMLExporter.filters = {"markdown2html": markdown_with_mathml}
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
        label = f"{titles[gid]}: {gid}" if gid in titles else gid
        return f'<a href="#{gid}">{typeset_text(label)}</a>'

    body = re.sub(r'<a href="#([^"]+)">Test cell</a>', name, body)
    body = _LATEX_OUTPUT.sub(
        lambda m: m[1] + typeset_text(html.unescape(m[2]).strip()) + m[3], body
    )
    body = _CDN_SCRIPT.sub("", _MATHJAX_BLOCK.sub("", body, count=1))
    body = body.replace("</head>", _WRAP_CSS + "</head>", 1)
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
