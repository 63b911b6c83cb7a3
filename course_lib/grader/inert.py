"""Markdown that a submission brings is shown, never run, in every page made from it.

nbgrader's Formgrader and feedback templates (``formgrade``, ``feedback``) render a
Markdown cell as ``cell.source | markdown2html``, without the sanitiser that
``HTMLExporter.sanitize_html`` applies elsewhere (outputs, raw cells). A student's
Markdown cell (or an edited one of the problem's) with ``<script>`` or ``<img
onerror=...>`` would then run in the instructor's browser, on the Formgrader's own
origin, with the instructor's rights over the server. :class:`InertMarkdown`, in the
autograde chain (:func:`course_lib.grader.trusted.configure`), replaces each Markdown
cell of the autograded notebook by its rendering, sanitised (nbconvert's
``markdown2html`` and ``clean_html``): the same text, headings, emphasis, lists,
tables, links and math, without scripts, event handlers or ``javascript:`` links.

Examples
--------
>>> inert_markdown("**x** <script>alert(1)</script>")
'<p><strong>x</strong> &lt;script&gt;alert(1)&lt;/script&gt;</p>'
>>> inert_markdown('<img src=x onerror="alert(1)"> [a](javascript:alert(2))')
'<p><img src="x"> <a>a</a></p>'
"""

from __future__ import annotations

from nbconvert.filters import markdown2html
from nbconvert.preprocessors import Preprocessor
from traitlets import Bool
from turbohtml.clean import Policy, Sanitizer  # nbconvert's own sanitiser

__all__ = ["InertMarkdown", "inert_markdown"]

#: what a rendered Markdown cell may hold: text structure, links (http, https, mailto,
#: relative) and images; no script, style, frame, form or event handler
_POLICY = Policy(
    tags=frozenset(
        "a abbr b blockquote br code del div em h1 h2 h3 h4 h5 h6 hr i img li ol p pre "
        "span strong sub sup table tbody td th thead tr ul".split()
    ),
    attributes={
        "a": frozenset({"href", "title"}),
        "img": frozenset({"src", "alt"}),
        "*": frozenset({"class", "id"}),
    },  # fmt: skip
)
_SANITIZER = Sanitizer(_POLICY)


def inert_markdown(source: str) -> str:
    """A Markdown cell's source as sanitised HTML (which Markdown keeps as it is)."""
    return _SANITIZER.sanitize(markdown2html(source)).strip()


class InertMarkdown(Preprocessor):
    """Every Markdown cell's source replaced by :func:`inert_markdown` of it."""

    enabled = Bool(True, help="on wherever it is listed (nbconvert's default is off)").tag(
        config=True
    )

    def preprocess_cell(self, cell, resources, index):
        if cell.cell_type == "markdown" and cell.source.strip():
            cell.source = inert_markdown(cell.source)
        return cell, resources
