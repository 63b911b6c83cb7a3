"""Executing notebooks in the tools (tools.nbtools.execute, used by the handout build and
``make regen``): a time limit per cell, and one retry of the whole notebook in a fresh
kernel when a cell times out or the kernel dies. The stalls are faked: a cell that sleeps
(or kills its kernel) on the first run only, seen through a marker file in the notebook's
folder, with a limit of a few seconds."""

from __future__ import annotations

from pathlib import Path

import nbformat
import pytest
from nbclient.exceptions import CellExecutionError, CellTimeoutError
from nbformat.v4 import new_code_cell, new_notebook

from course_lib import kernelwatch
from tools import handouts, nbtools, regen

LIMIT = 3  # s: the fake stall's cell limit (the cells themselves take milliseconds)
FIRST_RUN = """import pathlib
_marker = pathlib.Path("first-run")
first = not _marker.exists()
_marker.touch()
"""
STALL = FIRST_RUN + "if first:\n    import time; time.sleep(60)\nprint('ran, first run:', first)"
DIE = FIRST_RUN + "if first:\n    import os; os._exit(1)\nprint('ran, first run:', first)"


@pytest.fixture(autouse=True)
def _own_stall_log(tmp_path, monkeypatch):
    """The stalls faked here go to a log of their own, not build/stalls.log (the real
    ones' evidence)."""
    monkeypatch.setattr(nbtools, "STALL_LOG", tmp_path / "stalls.log")


def notebook(*sources: str) -> nbformat.NotebookNode:
    nb = new_notebook(cells=[new_code_cell(s) for s in sources])
    nb.metadata = nbformat.from_dict({"kernelspec": nbtools.KERNELSPEC})
    return nb


def printed(nb) -> str:
    return "".join(o.get("text", "") for c in nb.cells for o in c.get("outputs", []))


def retries_said(err: str) -> list[str]:
    return [ln for ln in err.splitlines() if "executing it again in a fresh kernel" in ln]


def test_a_cell_that_times_out_runs_the_notebook_again(tmp_path, capfd):
    """Through the handout build's execute: the stalled first run is dropped, the retry's
    outputs are the result, and the retry is said on stderr."""
    path = tmp_path / "stall.ipynb"
    nbformat.write(notebook(STALL, "print('second cell')"), path)
    nb, sliders, _, _ = handouts.execute(path, timeout=LIMIT)
    said = retries_said(capfd.readouterr().err)
    assert len(said) == 1 and "stall.ipynb: CellTimeoutError" in said[0], said
    assert "(retry 1 of 1)" in said[0]
    assert "ran, first run: False" in printed(nb) and "second cell" in printed(nb)
    assert sliders == []
    assert nbformat.read(path, as_version=4).cells[0].outputs == []  # the source untouched


def test_a_dead_kernel_runs_the_notebook_again(tmp_path, capfd):
    """Through ``make regen``: the notebook stored is the retry's."""
    path = tmp_path / "dies.ipynb"
    nbformat.write(notebook(DIE), path)
    regen.regen(path, timeout=LIMIT)
    said = retries_said(capfd.readouterr().err)
    assert len(said) == 1 and "dies.ipynb: DeadKernelError" in said[0], said
    assert "ran, first run: False" in printed(nbformat.read(path, as_version=4))


def test_a_second_timeout_is_raised(tmp_path, capfd):
    always = "import time\ntime.sleep(60)"
    with pytest.raises(CellTimeoutError):
        nbtools.execute(notebook(always), tmp_path, name="slow", timeout=LIMIT)
    assert len(retries_said(capfd.readouterr().err)) == 1


def test_an_error_in_a_cell_is_not_retried(tmp_path, capfd):
    with pytest.raises(CellExecutionError, match="ValueError"):
        nbtools.execute(notebook("raise ValueError('no')"), tmp_path, timeout=LIMIT)
    assert retries_said(capfd.readouterr().err) == []


# A real stall: once the first cell has finished, a signal handler blocks the kernel's
# main thread (the one that reads requests) while it idles, so it never reads the next
# request and says nothing for it, though it stays alive: what ipykernel's stall looks
# like. The signal comes 1 s after the first cell, the client waits 3 s before sending the
# next request (nbclient's hook), so the signal comes while the kernel idles, not while
# it runs a cell.
FREEZE = (
    FIRST_RUN
    + """import signal, time
if first:
    signal.signal(signal.SIGALRM, lambda *_: time.sleep(600))
    signal.setitimer(signal.ITIMER_REAL, 1.0)
print('ran, first run:', first)"""
)


def _pause_before_the_second_cell():
    """nbclient's on_cell_execute hook: 3 s before the second cell of the first run (the
    signal's run); the rerun, which sets no signal, goes on at once."""
    import time

    paused = []

    def hook(cell, cell_index):
        if cell_index == 1 and not paused:
            paused.append(cell_index)
            time.sleep(3.0)

    return hook


# The other stall: the kernel runs the cell and says idle, but its reply never comes.
# The first cell makes the kernel drop its next execute_reply (the cell's own is the
# first one after the patch).
LOSE_REPLY = (
    FIRST_RUN
    + """if first:
    _k = get_ipython().kernel
    _send, _replies = _k.session.send, []
    def _dropping(stream, msg_or_type, *a, **kw):
        if msg_or_type == "execute_reply":
            _replies.append(1)
            if len(_replies) == 2:
                return None
        return _send(stream, msg_or_type, *a, **kw)
    _k.session.send = _dropping
print('ran, first run:', first)"""
)


@pytest.mark.parametrize(
    ("first_cell", "hook", "why"),
    [
        (
            FREEZE,
            _pause_before_the_second_cell,
            "cell 1: the kernel sent nothing for 5 s (the request was not read)",
        ),
        (LOSE_REPLY, None, "cell 1: the kernel was done but its reply did not come in 5 s"),
    ],
    ids=["request-unread", "reply-lost"],
)
def test_a_stalled_kernel_is_caught_long_before_the_cell_limit(
    tmp_path, monkeypatch, capfd, first_cell, hook, why
):
    # 5 s: a loaded machine may take a second or two to start a cell (a false stall)
    monkeypatch.setenv("NOTEBOOK_STALL_SECONDS", "5")
    nb = nbtools.execute(
        notebook(first_cell, "print('second cell')", "print('third cell')"),
        tmp_path, name="stalls", timeout=120, on_cell_execute=hook and hook(),
    )  # fmt: skip
    said = retries_said(capfd.readouterr().err)
    assert len(said) == 1 and "stalls: KernelStalled" in said[0] and why in said[0], said
    assert "ran, first run: False" in printed(nb) and "third cell" in printed(nb)


# A reply held in the kernel until a new message reaches its shell socket (what the
# stall of kind 2 met in a loop of executions looked like: the kernel idle in its event
# loop, the reply not sent): the first cell makes the kernel hold its next execute_reply
# until the next shell message comes.
HOLD_REPLY = (
    FIRST_RUN
    + """if first:
    from functools import partial
    _k = get_ipython().kernel
    _send, _held, _replies = _k.session.send, [], []
    def _holding(stream, msg_or_type, *a, **kw):
        if msg_or_type == "execute_reply":
            _replies.append(1)
            if len(_replies) == 2:
                _held.append((stream, a, kw))
                return {"content": kw.get("content", a[0] if a else None) or {}}
        return _send(stream, msg_or_type, *a, **kw)
    _k.session.send = _holding
    _dispatch = partial(_k.schedule_dispatch, _k.dispatch_shell)
    def _on_recv(msg):
        while _held:
            stream, a, kw = _held.pop()
            _send(stream, "execute_reply", *a, **kw)
        _dispatch(msg)
    _k.shell_stream.on_recv(_on_recv, copy=False)
print('ran, first run:', first)"""
)


def test_a_held_reply_that_a_nudge_releases_needs_no_rerun(tmp_path, monkeypatch, capfd):
    """Kind 2, cured: the watch sends a kernel_info request, the held reply comes, and
    the notebook goes on in the same kernel (its first run's output kept), the stall
    recorded in the stall log."""
    monkeypatch.setenv("NOTEBOOK_STALL_SECONDS", "5")
    nb = nbtools.execute(notebook(HOLD_REPLY, "print('second cell')", "print('third cell')"),
                         tmp_path, name="holds", timeout=120)  # fmt: skip
    assert retries_said(capfd.readouterr().err) == []
    assert "ran, first run: True" in printed(nb) and "third cell" in printed(nb)
    kept = (tmp_path / "stalls.log").read_text()
    assert "cell 1: the kernel was done but its reply did not come in 5 s; it came after " \
           "a kernel_info request (it was not in the client's shell socket before: the " \
           "kernel held it; no rerun)" in kept  # fmt: skip


# The third stall: the kernel said busy, and its cell waits for ever without computing.
BLOCK = (
    FIRST_RUN
    + """if first:
    import threading
    threading.Event().wait()
print('ran, first run:', first)"""
)


def test_a_busy_kernel_that_computes_nothing_is_caught(tmp_path, monkeypatch, capfd):
    """Busy 6 s, no CPU for 3 s: a stall, said with what the kernel was doing (py-spy's
    stack, else each thread's wait channel), and the notebook runs again."""
    monkeypatch.setenv("NOTEBOOK_STALL_SECONDS", "3")
    monkeypatch.setenv("NOTEBOOK_STALL_BUSY_SECONDS", "6")
    nb = nbtools.execute(notebook(BLOCK, "print('second cell')"), tmp_path, name="blocks",
                         timeout=120)  # fmt: skip
    err = capfd.readouterr().err
    said = retries_said(err)
    assert len(said) == 1 and "blocks: KernelStalled: cell 0: the kernel was busy" in said[0]
    assert "computed nothing in the last 3 s" in said[0], said
    if kernelwatch.py_spy():
        assert "py-spy dump --pid" in err and "wait (threading.py" in err, err
    else:
        assert "waiting in" in err, err
    assert "ran, first run: False" in printed(nb) and "second cell" in printed(nb)
    kept = (tmp_path / "stalls.log").read_text()  # and kept for later
    assert kept.startswith("=== ") and " blocks (pid " in kept and "the kernel was busy" in kept


def test_a_cell_that_computes_past_the_busy_limit_is_no_stall(tmp_path, monkeypatch, capfd):
    """3 s of CPU, twice the busy limit: the watch looks at 2 and 3 s, finds the CPU
    grown in the last second each time (a spin that took 5 s cost 2 s of CPU more)."""
    monkeypatch.setenv("NOTEBOOK_STALL_SECONDS", "1")
    monkeypatch.setenv("NOTEBOOK_STALL_BUSY_SECONDS", "1.5")
    spin = "import time\nt0 = time.process_time()\nwhile time.process_time() - t0 < 3:\n    pass"
    nb = nbtools.execute(notebook(spin + "\nprint('computed')"), tmp_path, name="computes")
    assert printed(nb) == "computed\n" and retries_said(capfd.readouterr().err) == []


def test_a_cell_that_runs_longer_than_the_stall_limit_is_no_stall(tmp_path, monkeypatch, capfd):
    """Silent for 3.5 s under a limit of 2 s, but it said "busy" at once (and the busy
    limit is 60 s): no stall, no rerun."""
    monkeypatch.setenv("NOTEBOOK_STALL_SECONDS", "2")
    slow = nbtools.execute(notebook("import time; time.sleep(3.5); print('slow')"), tmp_path)
    assert printed(slow) == "slow\n" and retries_said(capfd.readouterr().err) == []


def test_the_limit_comes_from_the_environment(monkeypatch):
    assert nbtools.cell_timeout() == nbtools.CELL_TIMEOUT
    monkeypatch.setenv("NOTEBOOK_CELL_TIMEOUT", "300")
    assert nbtools.cell_timeout() == 300
    assert nbtools.stall_seconds() == nbtools.STALL_SECONDS
    monkeypatch.setenv("NOTEBOOK_STALL_SECONDS", "5")
    assert nbtools.stall_seconds() == 5.0


# --- the same rule in grading (tools.course.autograde): nbgrader runs the kernel -------
def graded_notebook(path, *outputs_per_cell) -> None:
    from nbformat.v4 import new_output

    cells = []
    for i, enames in enumerate(outputs_per_cell):
        c = new_code_cell(f"x{i} = 1")
        c.metadata["nbgrader"] = {"grade_id": f"cell-{i}"}
        c.outputs = [new_output("error", ename=e, evalue="", traceback=[]) for e in enames]
        cells.append(c)
    path.parent.mkdir(parents=True, exist_ok=True)
    nbformat.write(new_notebook(cells=cells), path)


def test_a_cell_that_timed_out_unrun_is_a_stall_but_an_interrupted_loop_is_not(tmp_path):
    from tools.course import autograde

    nb = tmp_path / "graded.ipynb"
    graded_notebook(nb, [], ["CellTimeoutError"], ["KeyboardInterrupt", "CellTimeoutError"])
    assert autograde.stalled_cells(nb) == ["cell-1"]
    graded_notebook(nb, ["ValueError"], ["KeyboardInterrupt", "CellTimeoutError"])
    assert autograde.stalled_cells(nb) == []
    assert autograde.stalled_cells(tmp_path / "missing.ipynb") == []


class FakeNbgrader:
    """nbgrader's API as the grading worker calls it: the first run of a submission
    leaves a stalled cell (or a dead kernel's log), the next a clean notebook ("always":
    every run stalls)."""

    def __init__(self, course, first: str):
        self.course, self.first, self.calls = course, first, 0

    def autograde(self, assignment, student, force, create):
        self.calls += 1
        nb = self.course / "autograded" / student / assignment / f"{assignment}.ipynb"
        stalled = self.first == "always" or (self.calls == 1 and self.first == "stall")
        graded_notebook(nb, [], ["CellTimeoutError"] if stalled else [])
        if self.calls == 1 and self.first == "dies":
            return {"success": False, "log": "nbclient.exceptions.DeadKernelError: Kernel died"}
        return {"success": True, "log": ""}


@pytest.mark.parametrize(("first", "said"), [("stall", "cells cell-1 timed out unrun"),
                                             ("dies", "the kernel died"),
                                             ("clean", None)])  # fmt: skip
def test_a_stalled_or_dead_grading_run_is_graded_once_more(tmp_path, monkeypatch, capfd,
                                                           first, said):  # fmt: skip
    from tools.course import autograde

    fake = FakeNbgrader(tmp_path, first)
    monkeypatch.chdir(tmp_path)  # a grading worker runs in the course folder
    monkeypatch.setattr(autograde, "_API", fake)
    ok, _ = autograde._autograde("ann", "a1")
    err = capfd.readouterr().err
    assert ok and fake.calls == (1 if said is None else 2)
    if said is None:
        assert "once more" not in err
    else:
        assert f"autograde ann/a1: {said}; grading it once more" in err


def test_a_stall_that_comes_back_is_not_graded_a_third_time(tmp_path, monkeypatch):
    from tools.course import autograde

    fake = FakeNbgrader(tmp_path, "always")
    monkeypatch.chdir(tmp_path)
    monkeypatch.setattr(autograde, "_API", fake)
    ok, _ = autograde._autograde("ann", "a1")
    assert ok and fake.calls == 2  # the second stall stands: a fault in the report


# --- execute once, check many times (tools.executed, tools.nbval_executed) -------------
def test_one_execution_is_kept_by_its_code_not_its_outputs(tmp_path, monkeypatch):
    """A fresh kernel twice on purpose: the second run, with the cache off, must run again."""
    from tools import executed

    monkeypatch.setattr(executed, "ROOT", tmp_path)  # a notebook "inside the repository"
    monkeypatch.setenv("NOTEBOOK_CACHE_DIR", str(tmp_path / "cache"))
    path = tmp_path / "nb.ipynb"
    nb = notebook("import random\nprint(random.random())")
    nbformat.write(nb, path)
    first = executed.executed(path, frames=False)
    assert not first.cached and first.errors() == []
    nb.cells[0].outputs = [nbformat.v4.new_output("stream", name="stdout", text="0.5\n")]
    nbformat.write(nb, path)  # new stored outputs (make regen): the same key
    again = executed.executed(path, frames=False)
    assert again.cached and printed(again.notebook) == printed(first.notebook)
    monkeypatch.setenv("NOTEBOOK_CACHE", "0")
    fresh = executed.executed(path, frames=False)
    assert not fresh.cached and printed(fresh.notebook) != printed(first.notebook)
    nb.cells[0].source += "\nprint('changed')"
    assert executed.key(nb, "instructor", False) != executed.key(
        again.notebook, "instructor", False
    )
    monkeypatch.setattr(executed, "ROOT", tmp_path / "elsewhere")  # outside: never kept
    assert not executed.executed(path, frames=False).cached


STRICT = """
import nbformat
from nbformat.v4 import new_code_cell, new_notebook, new_output

def cell(src, out, n=1):
    c = new_code_cell(src, execution_count=n)
    c.outputs = [new_output("stream", name="stdout", text=out)] if out is not None else []
    return c

nb = new_notebook(cells=[
    cell("print(6 * 7)", "42\\n"),                         # right: passes
    cell("print(6 * 7)", "43\\n"),                         # wrong stored output: fails
    cell("# NBVAL_IGNORE_OUTPUT\\nprint(6 * 7)", "43\\n"), # ignored: passes
    cell("print(hex(id(object())))", "0x7f00aa11bb22\\n"), # sanitized address: passes
    cell("1 / 0", None),                                    # raises: fails
    cell("print(1)", "1\\n", n=None),                      # unrun with outputs: fails
])
nb.metadata = {"kernelspec": {"name": "python3", "display_name": "Python 3", "language": "python"}}
nbformat.write(nb, "strict.ipynb")
"""


def test_strict_nbval_on_the_execution_fails_what_nbval_fails(pytester, monkeypatch):
    """nbval's rules, one execution: the wrong output, the error and the unrun cell with
    outputs fail; the right, the ignored and the sanitized ones pass."""
    root = Path(__file__).resolve().parents[2]
    monkeypatch.setenv("PYTHONPATH", str(root))  # tools.nbval_executed
    pytester.makepyfile(make=STRICT)
    pytester.runpython(pytester.path / "make.py")
    cfg = root / "tests" / "nbval_sanitize.cfg"
    result = pytester.runpytest_subprocess(
        "-p", "tools.nbval_executed", "--nbval-executed", "--nbval-sanitize-with", str(cfg),
        "-p", "no:cacheprovider", "strict.ipynb",
    )  # fmt: skip
    result.assert_outcomes(passed=3, failed=3)
    out = result.stdout.str()
    failed = sorted(
        ln.split("::")[-1].split(" - ")[0] for ln in out.splitlines() if ln.startswith("FAILED")
    )
    assert failed == ["Cell 1", "Cell 4", "Cell 5"] and "Cell outputs differ" in out
    assert "ZeroDivisionError" in out and "Unrun reference cell has outputs" in out


def test_a_kernel_that_never_came_up_is_retried_and_a_cells_error_is_not():
    """jupyter_client's wait_for_ready raises a plain RuntimeError when the kernel dies at
    start (seen once in a fresh clone's handout build: 35 browser tests errored); that is
    run again like a dead kernel, any other RuntimeError is not."""
    from tools import nbtools as nbt

    assert nbt._retryable(RuntimeError("Kernel died before replying to kernel_info"))
    assert nbt._retryable(RuntimeError("Kernel didn't respond in 60 seconds"))
    assert not nbt._retryable(RuntimeError("something the notebook's code raised"))
    from nbclient.exceptions import CellTimeoutError, DeadKernelError

    assert nbt._retryable(DeadKernelError("Kernel died")) and nbt._retryable(CellTimeoutError())
