"""Feedback without answers: preprocessors for ``nbgrader generate_feedback``.

The autograded notebook holds the restored hidden tests and their outputs, whose
tracebacks and assertion messages can show the instructor's code or a reference value.
In the feedback every test cell shows only its visible line (the student's ``check``)
and one line of outcome: passed, or failed with the reason (the answer does not match
the key; the student's code raised earlier, e.g. a ``NameError``). Answer cells keep
the student's own code and outputs.

A method test calls the student's function on hidden inputs, in the kernel that runs
the student's code, which may keep them. Its test cell only names the function
(:func:`course_lib.handin.hand_in_later`); the grader sends the hidden inputs in one
last step after the notebook's last cell
(:meth:`course_lib.grader.outputs.CappedExecute.run_later`), whose outputs reach no
cell but the hand-ins. So every output in the notebook was made before any hidden input
entered the kernel, and the feedback shows them all. What the last step's results
decide is shown plainly: a failed method test gives only the answer's label, a fixed
phrase and how many hidden cases matched (the trusted grader's ``plain_reason``: never
an exception's or a type's name, a shape or a count the kernel chose), and names of
entries made at run time are in the report, not the feedback. Execution counts are the
grader's own (each code cell's rank among those that ran), not what the kernel was
told to show.

A course released before this (its test cells call ``_hand_in_results``, which hands
the inputs over in the test cell itself) keeps the earlier rule: from its first method
test on, no cell's output or execution count is shown, and every later test gets the
plain reason. :class:`SubmissionNotes` puts at the top what grading dropped from the
submission or repaired in it (:mod:`course_lib.grader.state`).
"""

from __future__ import annotations

import json
import re
from collections import OrderedDict
from pathlib import Path

import nbformat
from nbconvert.exporters import HTMLExporter, TemplateExporter
from nbconvert.filters.highlight import Highlight2HTML
from nbconvert.filters.widgetsdatatypefilter import WidgetsDataTypeFilter
from nbgrader.preprocessors import ClearHiddenTests, NbGraderPreprocessor
from traitlets import Unicode

from . import compiled, state

__all__ = ["FeedbackExporter", "RedactTests", "SubmissionNotes"]


def _reason(cell) -> str:
    errors = [o for o in cell.get("outputs", []) if o.get("output_type") == "error"]
    if not errors:
        return ""
    e = errors[-1]
    ename = e.get("ename", "")
    if ename == "AnswerMismatch":
        return f"AnswerMismatch: {e.get('evalue', '')}"
    if ename in ("NameError", "NotImplementedError", "TypeError", "AttributeError", "ValueError"):
        return f"{ename} (is the answer above computed? {e.get('evalue', '')[:200]})"
    if ename == "CellTimeoutError":
        return "the cell ran past the time limit"
    return f"{ename}: the hidden check failed"


#: where an old release's method test hands its hidden inputs to the kernel in its cell
METHOD_CALL = "_hand_in_results("
#: the output that stands for a cell's outputs after the first method test
AFTER_METHOD = (
    "(outputs of cells that run after the first test on hidden inputs are not shown in "
    "the feedback: they could carry those inputs; your own notebook has them)\n"
)


def _first_method_test(cells) -> int:
    """The index of the first cell that hands hidden inputs to the kernel (any copy of
    a method test: nbgrader restores every copy's hidden code), else len(cells)."""
    return next(
        (i for i, c in enumerate(cells) if c.cell_type == "code" and METHOD_CALL in c.source),
        len(cells),
    )


def _is_method(cell) -> bool:
    """A test cell whose outcome came from results on hidden inputs (the trusted
    grader's mark, in nbgrader's process)."""
    return bool(cell.get("metadata", {}).get("course_lib", {}).get("method"))


class RedactTests(NbGraderPreprocessor):
    """Test cells: visible line plus one outcome line; hidden tests removed; method
    tests with plain reasons only; execution counts the grader's own. (An old
    release's cells after its first in-cell method test: no outputs, plain reasons.)"""

    def preprocess(self, nb, resources):
        hide = ClearHiddenTests()
        first = _first_method_test(nb.cells)
        count = 0
        for i, cell in enumerate(nb.cells):
            if cell.cell_type == "code":
                # the kernel can set its count (a number of its choosing): the rank instead
                ran = cell.get("execution_count") is not None
                count += ran
                cell.execution_count = count if ran and i <= first else None
            meta = cell.get("metadata", {}).get("nbgrader", {})
            is_test = cell.cell_type == "code" and meta.get("grade") and not meta.get("solution")
            if not is_test:
                if i > first and cell.cell_type == "code" and cell.get("outputs"):
                    note = nbformat.v4.new_output("stream", name="stdout", text=AFTER_METHOD)
                    cell.outputs = [note]
                continue
            reason = _reason(cell)
            if reason and (i >= first or _is_method(cell)):  # results on hidden inputs
                plain = cell.get("metadata", {}).get("course_lib", {}).get("plain_reason")
                reason = f"AnswerMismatch: {plain}" if plain else "it does not match the key"
            hide._remove_hidden_test_region(cell)
            pts = meta.get("points", 0)
            text = (
                f"check passed ({pts:g} of {pts:g} points)\n"
                if not reason
                else (f"check failed (0 of {pts:g} points): {reason}\n")
            )
            cell.outputs = [nbformat.v4.new_output("stream", name="stdout", text=text)]
        return nb, resources


def _escape(text: str) -> str:
    """Plain text in Markdown: the characters that would format it escaped."""
    for ch in "\\`*_[]<>#":
        text = text.replace(ch, "\\" + ch)
    return text


_RUN_TIME = re.compile(r"^.*: removed after grading, (.{1,80}) made at run time$", re.DOTALL)


def _nameless(line: str) -> str:
    """A note on an entry that the student's code made at grading time, without its
    name (the kernel chose it, perhaps after a method test handed it hidden inputs);
    the report keeps the name for the instructor."""
    m = _RUN_TIME.match(line)
    return f"an entry made at run time was removed after grading ({m[1]})" if m else line


class SubmissionNotes(NbGraderPreprocessor):
    """A first cell listing what grading dropped or repaired (nothing when all is well)."""

    root = Unicode("", help="The course folder, where the notes are kept.").tag(config=True)

    def preprocess(self, nb, resources):
        nbg = resources["nbgrader"]
        lines = state.notes(Path(self.root), nbg["student"], nbg["assignment"]) if self.root else []
        lines = [_nameless(ln) for ln in lines]
        if lines:
            text = "**Notes from grading your submission**\n\n" + "\n".join(
                "- " + _escape(ln) for ln in lines
            )
            nb.cells.insert(0, nbformat.v4.new_markdown_cell(text))
        return nb, resources


#: the alternative text nbconvert's HTMLExporter gives an image that has none
NO_ALT = "No description has been provided for this image"
_IMG_WITHOUT_ALT = re.compile(r"<img(?![^>]*\salt=)(?=[\s/>])", re.IGNORECASE)


class FeedbackExporter(HTMLExporter):
    """nbconvert's ``HTMLExporter`` for the feedback pages, without its last pass.

    ``HTMLExporter.from_notebook_node`` (nbconvert 7.18) parses the whole rendered page
    with BeautifulSoup's pure-Python parser and writes it out again, only to add an
    ``alt`` to images that have none and a ``tabindex`` to JupyterLab's cells (which
    the feedback template, classic, does not have): half of a feedback page's time,
    a quarter of a grader's on 05 (py-spy). Here the same ``alt`` is added with one
    regular expression and the page is otherwise what the template wrote (sanitised by
    ``HTMLExporter.sanitize_html`` and :mod:`course_lib.grader.inert` before: the pass
    sanitised nothing). The course's config makes it ``GenerateFeedback``'s exporter
    (:func:`course_lib.grader.config.configure`); the Formgrader's pages are nbgrader's.

    Examples
    --------
    >>> _IMG_WITHOUT_ALT.sub(f'<img alt="{NO_ALT}"', '<img src="a.png"><img alt="x" src="b">')
    '<img alt="No description has been provided for this image" src="a.png"><img alt="x" src="b">'
    """

    def _create_environment(self):
        """nbconvert's Jinja environment, its compiled templates kept for the process
        (:mod:`course_lib.grader.compiled`): a grader makes one exporter per submission."""
        environment = super()._create_environment()
        environment.bytecode_cache = compiled.shared(self.enable_async)
        return environment

    def from_notebook_node(self, nb, resources=None, **kw):
        langinfo = nb.metadata.get("language_info", {})
        lexer = langinfo.get("pygments_lexer", langinfo.get("name", None))
        highlight_code = self.filters.get(
            "highlight_code", CachedHighlight(pygments_lexer=lexer, parent=self)
        )
        resources = self._init_resources(resources)
        filter_data_type = WidgetsDataTypeFilter(
            notebook_metadata=self._nb_metadata, parent=self, resources=resources
        )
        self.register_filter("highlight_code", highlight_code)
        self.register_filter("filter_data_type", filter_data_type)
        html, resources = TemplateExporter.from_notebook_node(self, nb, resources, **kw)
        return _IMG_WITHOUT_ALT.sub(f'<img alt="{NO_ALT}"', html), resources


#: the highlighted code kept per process (:class:`CachedHighlight`): at most this many
#: characters of source and HTML together, and no source longer than a tenth of it
HIGHLIGHT_CACHE_CHARS = 8_000_000
_HIGHLIGHTED: OrderedDict[tuple[str, ...], str] = OrderedDict()
_HIGHLIGHTED_CHARS = [0]


class CachedHighlight(Highlight2HTML):
    """nbconvert's ``highlight_code`` filter (pygments), its result kept for the same
    input: the code cells of the submissions of one assignment are mostly the same
    text (the given code, the tests' visible lines), and pygments took a tenth of a
    grader's CPU on them (py-spy). The key is everything the result depends on: the
    source, the language, the cell's ``magics_language`` and the formatter options.
    The kept text is bounded (:data:`HIGHLIGHT_CACHE_CHARS`, least recently used out).

    >>> h = CachedHighlight(pygments_lexer="python")
    >>> h("x = 1") == Highlight2HTML(pygments_lexer="python")("x = 1") == h("x = 1")
    True
    """

    def __call__(self, source, language=None, metadata=None):
        magics = (metadata or {}).get("magics_language")
        key = (
            source,
            str(language or self.pygments_lexer),
            str(magics),
            json.dumps(self.extra_formatter_options, sort_keys=True, default=repr),
        )
        html = _HIGHLIGHTED.get(key)
        if html is not None:
            _HIGHLIGHTED.move_to_end(key)
            return html
        html = super().__call__(source, language, metadata)
        size = len(source) + len(html)
        if size <= HIGHLIGHT_CACHE_CHARS // 10:
            _HIGHLIGHTED[key] = html
            _HIGHLIGHTED_CHARS[0] += size
            while _HIGHLIGHTED_CHARS[0] > HIGHLIGHT_CACHE_CHARS:
                (old_source, *_), old = _HIGHLIGHTED.popitem(last=False)
                _HIGHLIGHTED_CHARS[0] -= len(old_source) + len(old)
        return html
