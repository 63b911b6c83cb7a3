"""Unbounded kernel output is cut at grading (course_lib.grader.outputs): on synthetic
messages (cheap), and once for real: a cell of the small fixture course that prints
hundreds of MB (generated in the kernel)."""

from __future__ import annotations

import os
import resource
import shutil
import tempfile
from pathlib import Path
from unittest import mock

import nbformat
import pytest

from course_lib.grader import outputs
from tools.course import autograde, key, release, sandbox, submissions
from tools.nbtools import ROOT

pytestmark = pytest.mark.grading

FIXTURE = ROOT / "tests" / "fixtures" / "course"
FIXTURE_NB = FIXTURE / "00_fixture.ipynb"
STEM = "00_fixture"
HAVE_BWRAP = sandbox.available() is not None


def _msg(kind: str, **content) -> dict:
    return {"msg_type": kind, "header": {"msg_type": kind}, "content": content,
            "parent_header": {"msg_id": "m"}}  # fmt: skip


def test_outputs_are_capped_as_they_arrive():
    ex = outputs.CappedExecute()
    ex.reset_execution_trackers()  # as nbclient does before executing
    ex.clear_before_next_output = False  # as nbclient does before each cell
    outs: list = []
    for i in range(300):  # many prints: one merged stream output
        ex.output(outs, _msg("stream", name="stdout", text=f"line {i}\n"), None, 0)
    assert len(outs) == 1 and outs[0]["text"].count("\n") == 300
    big = "x" * 1_000_000
    for _ in range(50):  # 50 MB: cut at the cell's limit, with one note
        ex.output(outs, _msg("display_data", data={"text/plain": big}, metadata={}), None, 0)
    chars = sum(len(o.get("text", "")) + sum(map(len, o.get("data", {}).values())) for o in outs)
    assert chars <= outputs.MAX_CELL_CHARS + 10_000
    assert [o for o in outs if outputs.NOTE in o.get("text", "")] == [outs[-1]]
    # after the cut, one error is still kept (its text cut), nothing else
    err = _msg("error", ename="ValueError", evalue="e" * 10**6, traceback=["t" * 10**6] * 100)
    ex.output(outs, err, None, 0)
    ex.output(outs, err, None, 0)
    assert [o["output_type"] for o in outs[-2:]] == ["stream", "error"]
    assert len(outs[-1]["evalue"]) <= 4000 and len(outs[-1]["traceback"]) <= 20
    # another cell starts afresh; many small outputs stop at MAX_OUTPUTS
    other: list = []
    for i in range(500):
        ex.output(other, _msg("display_data", data={"text/plain": str(i)}, metadata={}), None, 1)
    assert len(other) == outputs.MAX_OUTPUTS + 1 and outputs.NOTE in other[-1]["text"]


FLOOD = """
import sys
_chunk = "x" * 1_000_000
for _ in range(300):  # 300 MB, made here in the kernel
    sys.stdout.write(_chunk)
sys.stdout.flush()
"""


def test_a_cell_printing_hundreds_of_mb_is_graded_with_a_note():
    (ROOT / "build").mkdir(exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix="test-outputs-", dir=ROOT / "build"))
    try:
        plain = FIXTURE / "answers.toml"
        student_key = tmp / "answers_check.json"
        student_key.write_text(key.render(plain, [FIXTURE_NB]))
        env = {
            "COURSE_CELL_TIMEOUT": "120",
            "COURSE_LIB_ANSWERS": str(plain),
            "COURSE_LIB_KEY": str(student_key),
        }
        c = tmp / "course"
        with mock.patch.dict(os.environ, env):
            assert release.release(c, [FIXTURE_NB], 120, FIXTURE / "points.toml") == {STEM: "ok"}
            full = submissions.solved(c, STEM)
            flood = submissions.with_code(full, "answer-FX-total", FLOOD, append=True)
            submissions.submit(c, "flood", STEM, flood)
            submissions.submit(c, "full", STEM, full)
            out = {o.student: o for o in autograde.autograde(c, jobs=1, sandboxed=HAVE_BWRAP)}
        assert out["flood"].score == out["full"].score > 0, (out["flood"].faults,)
        graded = c / "autograded" / "flood" / STEM / f"{STEM}.ipynb"
        assert graded.stat().st_size < 2 * outputs.MAX_CELL_CHARS
        nb = nbformat.read(graded, as_version=4)
        notes = [o for cell in nb.cells for o in cell.get("outputs", [])
                 if outputs.NOTE in o.get("text", "")]  # fmt: skip
        assert len(notes) == 1
        page = next((c / "feedback" / "flood" / STEM).glob("*.html")).read_text()
        assert outputs.NOTE in page and len(page) < 3 * outputs.MAX_CELL_CHARS
        peak_mb = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss / 1024
        print(f"largest child process peak RSS: {peak_mb:.0f} MB")
        assert peak_mb < 1500  # the 300 MB were never all kept by nbgrader
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
