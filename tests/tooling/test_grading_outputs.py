"""Unbounded kernel output is cut at grading (course_lib.grader.outputs): on synthetic
messages (cheap), and once for real: a cell of the small fixture course that prints
hundreds of MB (generated in the kernel)."""

from __future__ import annotations

import os
import threading
from pathlib import Path
from unittest import mock

import nbformat
import pytest

from course_lib.grader import outputs
from tools.course import autograde, sandbox, submissions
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
_piece = "x" * 100_000
for _ in range(3000):  # 300 MB, made here in the kernel, sent as it is printed
    sys.stdout.write(_piece)
    sys.stdout.flush()
"""
# one 300 MB string printed once: a single message, which the kernel's memory limit
# stops in the kernel (course_lib.grader.sandbox.MEMORY_MB)
ONE_PIECE = """
_big = "z" * 300_000_000
print(_big)
del _big
"""
# a flood that ignores its interrupt: printed in small pieces, for ever
DEAF = """
import signal, sys
signal.signal(signal.SIGINT, signal.SIG_IGN)
_piece = "y" * 100_000
while True:
    sys.stdout.write(_piece)
    sys.stdout.flush()  # sent now (a busy kernel's own flushes may starve)
"""


class PeakRss:
    """The peak RSS (VmHWM) of this process's descendants while they run, in MB: the
    grading workers (children) apart from the kernels (ipykernel, deeper down)."""

    def __init__(self):
        self.peaks = {"grader": 0.0, "kernel": 0.0}
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True)

    def __enter__(self):
        self._thread.start()
        return self

    def __exit__(self, *exc):
        self._stop.set()
        self._thread.join()

    def _run(self):
        me = os.getpid()
        while not self._stop.wait(0.1):
            parents, status = {}, {}
            for proc in Path("/proc").iterdir():
                try:
                    text = (proc / "status").read_text()
                    cmd = (proc / "cmdline").read_bytes()
                except OSError:
                    continue
                fields = dict(line.split(":", 1) for line in text.splitlines() if ":" in line)
                pid = int(proc.name) if proc.name.isdigit() else None
                if pid is None:
                    continue
                parents[pid] = int(fields["PPid"])
                hwm = fields.get("VmHWM", "0 kB").split()[0]
                status[pid] = (int(hwm) / 1024, b"ipykernel" in cmd)
            for pid, (mb, is_kernel) in status.items():
                p = parents.get(pid)
                while p not in (None, 0, 1, me):
                    p = parents.get(p)
                if p == me:
                    kind = "kernel" if is_kernel else "grader"
                    self.peaks[kind] = max(self.peaks[kind], mb)


@pytest.mark.slow
def test_a_cell_printing_hundreds_of_mb_is_cut_and_stopped(fixture_release):
    """A 300 MB flood of prints is cut, its kernel interrupted, and the next cells'
    outputs kept; one 300 MB string printed once fails in the sandboxed kernel (its
    memory limit), and the rest of the notebook is graded;
    a flood that ignores its interrupt has its kernel stopped, and the later cells say
    that they were not run. The grading process's memory stays bounded."""
    with fixture_release.copied("outputs") as c:
        full = submissions.solved(c, STEM)
        cases = [("flood", FLOOD), ("deaf", DEAF)] + ([("one_piece", ONE_PIECE)] * HAVE_BWRAP)
        for student, code in cases:
            flooded = submissions.with_code(full, "answer-FX-total", code, append=True)
            submissions.submit(c, student, STEM, flooded)
        with mock.patch.dict(os.environ, fixture_release.env(timeout=30)), PeakRss() as rss:
            out = {o.student: o for o in autograde.autograde(c, jobs=2, sandboxed=HAVE_BWRAP)}
        print(f"peak RSS: grading process {rss.peaks['grader']:.0f} MB, "
              f"kernel {rss.peaks['kernel']:.0f} MB")  # fmt: skip
        flood, deaf = out["flood"], out["deaf"]
        assert flood.score == flood.max_score > 0, flood.faults  # its hand-ins all came
        graded = c / "autograded" / "flood" / STEM / f"{STEM}.ipynb"
        assert graded.stat().st_size < 2 * outputs.MAX_CELL_CHARS
        nb = nbformat.read(graded, as_version=4)
        texts = [o.get("text", "") for cell in nb.cells for o in cell.get("outputs", [])]
        assert len([t for t in texts if outputs.NOTE in t]) == 1
        assert any(t.startswith("stable:") for t in texts), texts[-3:]  # the last cell's
        page = next((c / "feedback" / "flood" / STEM).glob("*.html")).read_text()
        assert outputs.NOTE in page and len(page) < 3 * outputs.MAX_CELL_CHARS
        # the deaf flood: its cell cut and stopped, every later cell not run, and said so
        # (a test cell's outcome is the trusted grader's)
        nb = nbformat.read(c / "autograded" / "deaf" / STEM / f"{STEM}.ipynb", as_version=4)
        names = [[o.get("ename") for o in cell.get("outputs", [])] for cell in nb.cells]
        cut = next(i for i, cell in enumerate(nb.cells) if "OutputLimit" in names[i])
        later = [(cell, n) for cell, n in zip(nb.cells[cut + 1 :], names[cut + 1 :], strict=True)
                 if cell.cell_type == "code"]  # fmt: skip
        given = [n for cell, n in later if not cell.metadata.get("nbgrader", {}).get("grade")]
        assert given and all(n == ["CellNotRun"] for n in given), names
        assert 0 <= deaf.score < deaf.max_score
        assert any("OutputLimit" in f for f in deaf.faults), deaf.faults
        page = next((c / "feedback" / "deaf" / STEM).glob("*.html")).read_text()
        assert "CellNotRun" in page and "the kernel was stopped" in page
        if HAVE_BWRAP:  # the single 300 MB print failed in the kernel, which went on
            one = out["one_piece"]
            assert one.score == one.max_score, one.faults
        assert rss.peaks["grader"] < 400, rss.peaks  # the 300 MB never reached it
        # nor were the flood's all made; one_piece's kernel made its 300 MB (and copies),
        # within its limit
        kernel_cap = sandbox.memory_mb() if HAVE_BWRAP else 400
        assert rss.peaks["kernel"] < kernel_cap, rss.peaks


# --- a stalled grading kernel (course_lib.kernelwatch in CappedExecute) -----------------
# busy, and waiting for ever without computing (kind 3 of the watch)
BLOCKS = """
import threading
threading.Event().wait()
"""
# the kernel drops its reply to the FX.2 answer cell, a cell with no output (kind 2):
# the cell ends as a timed-out one with nothing else, so it is graded once more (where
# it stalls again, and stands)
LOSES_REPLY = """
_k = get_ipython().kernel
_send = _k.session.send
def _dropping(stream, msg_or_type, *a, **kw):
    parent = kw.get("parent", a[1] if len(a) > 1 else None) or {}
    if msg_or_type == "execute_reply" and "# FX" ".2" in parent.get("content", {}).get("code", ""):
        return {"content": kw.get("content", a[0] if a else None) or {}}  # as if sent
    return _send(stream, msg_or_type, *a, **kw)
_k.session.send = _dropping
"""


def _errors(nb, grade_id: str) -> list[tuple[str, str]]:
    cell = next(c for c in nb.cells if c.metadata.get("nbgrader", {}).get("grade_id") == grade_id)
    return [(o.ename, o.evalue) for o in cell.outputs if o.output_type == "error"]


def _said(nb) -> str:
    """Each code cell's grade id and the start of each of its outputs (a failure's note)."""
    return "\n".join(
        f"{cell.metadata.get('nbgrader', {}).get('grade_id', '')}: "
        + " | ".join(str(o.get("text") or o.get("evalue") or o.get("data", ""))[:90]
                     for o in cell.outputs)
        for cell in nb.cells if cell.cell_type == "code"
    )  # fmt: skip


def test_a_stalled_grading_kernel_ends_its_cell_as_a_timeout_with_the_reason(fixture_release):
    """Under a 300 s cell limit and the watch's limits of 3 s (silence, no CPU) and 6 s
    (busy): a cell that blocks without computing is interrupted and graded with the
    reason, the rest of the notebook graded; a lost reply on a cell with no output leaves
    the timeout alone in that cell, which autograde grades once more (and there the
    second stall stands), the reason in the feedback. In the sandbox when bwrap is here
    (the kernel's CPU read through bwrap's pid namespace)."""
    with fixture_release.copied("stalls") as c:
        full = submissions.solved(c, STEM)
        for student, code in [("blocks", BLOCKS), ("loses", LOSES_REPLY)]:
            stalls = submissions.with_code(full, "answer-FX-total", code, append=True)
            submissions.submit(c, student, STEM, stalls)
        env = fixture_release.env(timeout=300) | {
            "NOTEBOOK_STALL_SECONDS": "3", "NOTEBOOK_STALL_BUSY_SECONDS": "6",
        }  # fmt: skip
        with mock.patch.dict(os.environ, env):
            out = {o.student: o for o in autograde.autograde(c, jobs=2, sandboxed=HAVE_BWRAP)}
        path = {s: c / "autograded" / s / STEM / f"{STEM}.ipynb" for s in out}
        graded = {s: nbformat.read(p, as_version=4) for s, p in path.items()}
        # blocked: interrupted (its KeyboardInterrupt), the reason its timeout's text
        blocks = _errors(graded["blocks"], "answer-FX-total")
        assert [e for e, _ in blocks] == ["KeyboardInterrupt", "CellTimeoutError"], blocks
        assert blocks[1][1].startswith("the kernel stalled (the kernel was busy for"), blocks
        assert "computed nothing in the last" in blocks[1][1]
        assert "cell answer-FX-total timed out" in out["blocks"].faults
        assert autograde.stalled_cells(path["blocks"]) == []  # the student's own wait
        assert out["blocks"].score == out["blocks"].max_score > 0, out["blocks"].faults
        # the lost reply: the timeout alone in its cell (graded once more), and the cell
        # before, whose reply came, untouched
        loses = _errors(graded["loses"], "answer-FX-roots")
        assert loses == [("CellTimeoutError", "the kernel stalled (the kernel was done but "
                          "its reply did not come in 3 s); the cell was ended before its "
                          "time limit")], loses  # fmt: skip
        assert _errors(graded["loses"], "answer-FX-total") == []
        assert autograde.stalled_cells(path["loses"]) == ["answer-FX-roots"]
        assert out["loses"].faults == ["cell answer-FX-roots timed out"]
        assert out["loses"].score == out["loses"].max_score > 0, _said(graded["loses"])
        for s in out:
            page = next((c / "feedback" / s / STEM).glob("*.html")).read_text()
            assert "the kernel stalled (the kernel was" in page, s
