"""Bounded kernel output at grading: a cell that prints hundreds of MB cannot flood
nbgrader's memory (nor the autograded notebook, nor the feedback page).

:class:`CappedExecute` is nbgrader's ``Execute`` (same settings, ``c.Execute.*``) whose
outputs are bounded *as they arrive* from the kernel, before nbclient keeps them: each
cell at most :data:`MAX_OUTPUTS` outputs and :data:`MAX_CELL_CHARS` characters, the
notebook :data:`MAX_NOTEBOOK_CHARS`. Consecutive stream outputs are merged on arrival
(as nbclient's ``coalesce_streams`` does at the cell's end), so a long loop of prints
is one output. The excess is dropped and replaced by one note, which the feedback
shows; one error output (its text cut) is still kept after it, so the report can say
that the cell raised. The grade is unaffected: it comes from the hand-ins only
(:mod:`course_lib.grader.trusted`), and the hand-in limit
(:data:`course_lib.handin.MAX_HAND_IN_CHARS`) fits within a cell's limit.
"""

from __future__ import annotations

from typing import Any

from nbformat import v4
from nbgrader.preprocessors import Execute

from ..handin import MAX_HAND_IN_CHARS

__all__ = ["CappedExecute", "MAX_CELL_CHARS", "MAX_NOTEBOOK_CHARS", "MAX_OUTPUTS", "NOTE"]

MAX_OUTPUTS = 100
MAX_CELL_CHARS = 2 * MAX_HAND_IN_CHARS
MAX_NOTEBOOK_CHARS = 16_000_000
#: the start of the note that replaces a cell's excess output
NOTE = "[grading] output cut here"
_ERROR_CHARS = 4000


def _size(content: dict[str, Any]) -> int:
    """Characters of one output message's content (text, data, traceback)."""
    n = len(str(content.get("text", "")))
    for v in (content.get("data") or {}).values():
        n += len(v) if isinstance(v, str) else len(str(v))
    n += sum(len(str(x)) for x in content.get("traceback") or [])
    return n + len(str(content.get("evalue", "")))


def note(cell_chars: int, count: int) -> Any:
    """The note that stands for a cell's dropped output."""
    text = (
        f"\n{NOTE}: this cell printed more than the grader keeps ({MAX_OUTPUTS} outputs, "
        f"{MAX_CELL_CHARS // 1_000_000} MB a cell, {MAX_NOTEBOOK_CHARS // 1_000_000} MB a "
        f"notebook; it had reached {count} outputs, {cell_chars:,} characters). The rest "
        "is not shown; the grade does not depend on it.\n"
    )
    return v4.new_output("stream", name="stderr", text=text)


def _cut_error(out: Any) -> Any:
    out["evalue"] = str(out.get("evalue", ""))[:_ERROR_CHARS]
    out["traceback"] = [str(x)[:_ERROR_CHARS] for x in (out.get("traceback") or [])[-20:]]
    return out


class CappedExecute(Execute):
    """``Execute`` with each cell's outputs bounded on arrival (see the module)."""

    def _counts(self) -> dict[str, Any]:
        nb_id = id(getattr(self, "nb", None))
        state = getattr(self, "_cap_state", None)
        if state is None or state["nb"] != nb_id:
            state = {"nb": nb_id, "total": 0, "cells": {}}
            self._cap_state = state
        return state

    def output(self, outs, msg, display_id, cell_index):
        state = self._counts()
        cell = state["cells"].setdefault(cell_index, {"chars": 0, "capped": False, "errors": 0})
        content = msg.get("content") or {}
        size = _size(content)
        if cell["capped"]:
            if msg.get("msg_type") == "error" and cell["errors"] == 0:
                cell["errors"] += 1
                out = super().output(outs, _small_error(msg), None, cell_index)
                return out
            return None
        over = (
            len(outs) >= MAX_OUTPUTS
            or cell["chars"] + size > MAX_CELL_CHARS
            or state["total"] + size > MAX_NOTEBOOK_CHARS
        )
        if over:
            cell["capped"] = True
            outs.append(note(cell["chars"] + size, len(outs) + 1))
            return None
        cell["chars"] += size
        state["total"] += size
        hooked = self.output_hook_stack[msg["parent_header"].get("msg_id")]
        if _merges(outs, msg) and not hooked and not self.clear_before_next_output:
            outs[-1]["text"] += content.get("text", "")
            return outs[-1]
        return super().output(outs, msg, display_id, cell_index)

    def _update_display_id(self, display_id, msg):
        if _size(msg.get("content") or {}) > MAX_CELL_CHARS:
            return  # an update as large as a cell's whole allowance is dropped
        super()._update_display_id(display_id, msg)


def _merges(outs, msg) -> bool:
    """A stream message that continues the cell's last output (same stream)."""
    if msg.get("msg_type") != "stream" or not outs:
        return False
    last = outs[-1]
    name = (msg.get("content") or {}).get("name")
    return last.get("output_type") == "stream" and last.get("name") == name


def _small_error(msg: dict[str, Any]) -> dict[str, Any]:
    content = dict(msg.get("content") or {})
    _cut_error(content)
    return {**msg, "content": content}
