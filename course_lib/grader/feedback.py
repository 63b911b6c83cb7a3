"""Feedback without answers: preprocessors for ``nbgrader generate_feedback``.

The autograded notebook holds the restored hidden tests (second-way code) and their
outputs, whose tracebacks and assertion messages can show the instructor's code or a
reference value. In the feedback every test cell shows only its visible line (the
student's ``check``) and one line of outcome: passed, or failed with the reason
(the answer does not match the key; the second-way check failed; the student's
code raised earlier, e.g. a ``NameError``). Answer cells keep the student's own code
and outputs. :class:`SubmissionNotes` puts at the top what grading dropped from the
submission or repaired in it (:mod:`course_lib.grader.state`).
"""

from __future__ import annotations

from pathlib import Path

import nbformat
from nbgrader.preprocessors import ClearHiddenTests, NbGraderPreprocessor
from traitlets import Unicode

from . import state

__all__ = ["RedactTests", "SubmissionNotes"]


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


class RedactTests(NbGraderPreprocessor):
    """Test cells: visible line plus one outcome line; hidden tests removed."""

    def preprocess(self, nb, resources):
        hide = ClearHiddenTests()
        for cell in nb.cells:
            meta = cell.get("metadata", {}).get("nbgrader", {})
            if cell.cell_type != "code" or not meta.get("grade") or meta.get("solution"):
                continue
            reason = _reason(cell)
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


class SubmissionNotes(NbGraderPreprocessor):
    """A first cell listing what grading dropped or repaired (nothing when all is well)."""

    root = Unicode("", help="The course folder, where the notes are kept.").tag(config=True)

    def preprocess(self, nb, resources):
        nbg = resources["nbgrader"]
        lines = state.notes(Path(self.root), nbg["student"], nbg["assignment"]) if self.root else []
        if lines:
            text = "**Notes from grading your submission**\n\n" + "\n".join(
                "- " + _escape(ln) for ln in lines
            )
            nb.cells.insert(0, nbformat.v4.new_markdown_cell(text))
        return nb, resources
