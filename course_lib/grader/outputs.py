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

The flood is also stopped at its source, so that the grading process's memory stays
bounded and the next cells' outputs are not lost behind it (a kernel that outruns
nbclient fills ZMQ's queues, which then drop messages):

- once a cell is cut, the kernel is interrupted (as on a timeout); if the cell has not
  ended :data:`GRACE_SECONDS` later (the code ignores ``SIGINT`` or catches
  ``KeyboardInterrupt``), the kernel is stopped, the cell gets an ``OutputLimit`` error
  and every later cell a ``CellNotRun`` one, each with its reason (the feedback and the
  report's faults show them). A cell that timed out and is still busy
  :data:`GRACE_SECONDS` after nbclient's own interrupt is stopped the same way (its
  outputs left as they are, for ``tools.course.autograde.stalled_cells``).

One message that already holds hundreds of MB (a single large write that the kernel
flushes at once) would be received whole before it could be cut (about 3 times its size
in this process): the sandbox bounds it at its source, the kernel's memory
(:func:`course_lib.grader.sandbox.memory_mb`), where such a print fails (the kernel's
IOPub thread runs out of memory, logs it, and goes on). A ``MemoryError`` a cell raises
says that it is the grading kernel's memory; a kernel that dies (killed, or out of
memory outside Python) has its cell get a ``KernelDied`` error and every later cell a
``CellNotRun`` one, and the notebook is graded on what was handed in before.

A kernel that **stalls** is caught while the cell runs (:mod:`course_lib.kernelwatch`,
the watch the tools use too): a request that it did not read, a reply that did not come
after it said idle, or a cell busy for ``NOTEBOOK_STALL_BUSY_SECONDS`` (60) that has not
used any CPU for ``NOTEBOOK_STALL_SECONDS`` (30; the kernel's processes are found below
the one nbgrader started, through bwrap's pid namespace). Each check also wakes the
client's sockets (:func:`course_lib.kernelwatch.wake`: a reply waiting unseen in them
was the lost replies' cause), and a lost reply is nudged with a ``kernel_info`` request
before it counts. A kernel's ``idle`` is its word only (the student's code can send one):
a stall of that kind counts only if the kernel also answers a ``kernel_info`` request,
which its shell does once the cell's code has ended; one that does not is still
running the cell, and is watched as a busy one from then on (its ``idle`` ignored).
A stalled cell then ends as a timed-out one does, only sooner than
its limit (``COURSE_CELL_TIMEOUT``): the kernel is interrupted (unless it had said idle)
and the cell gets nbgrader's ``CellTimeoutError``, whose text says how the kernel
stalled (the feedback shows it; the grading log gets what the kernel was doing). A cell
left with that error alone is graded once more
(``tools.course.autograde.stalled_cells``); one that the interrupt stopped (a
``KeyboardInterrupt``: the student's code waited) is graded as it stands.

:class:`CappedExecute` also runs the method tests' **last step**
(:meth:`CappedExecute.run_later`, issue 20 F2): a method test's cell only names the
student's function (:func:`course_lib.handin.hand_in_later`), and after the notebook's
last cell the grader sends each test's hidden cases (from the course's trusted key) to
the kernel, as a cell of its own that is removed again, and copies only the hand-ins
back into the test cell. So no output of any cell can carry a hidden input, and the
feedback shows them all. A kernel that died or was stopped before runs no hidden case
(those tests get ``HiddenCasesStopped`` and score 0).
"""

from __future__ import annotations

import asyncio
import collections
import contextlib
import copy
import json
import os
import re
import shutil
from collections.abc import Iterable
from queue import Empty
from typing import Any

import zmq
from jupyter_client.channels import AsyncZMQSocketChannel
from nbclient.exceptions import DeadKernelError
from nbclient.util import ensure_async, run_sync
from nbformat import v4
from nbgrader.preprocessors import Execute
from traitlets import Unicode

from .. import kernelwatch
from ..handin import HAND_IN_MIME, MAX_HAND_IN_CHARS

__all__ = [
    "CappedExecute",
    "GRACE_SECONDS",
    "MAX_CELL_CHARS",
    "MAX_NOTEBOOK_CHARS",
    "MAX_OUTPUTS",
    "NOTE",
]

MAX_OUTPUTS = 100
#: the most characters of widget state (comm messages: no output, so not in the limits
#: above) that a notebook keeps; the rest is dropped as it arrives (192 MB of it took
#: the grader to 800 MB and made the graded notebook too large for its feedback)
MAX_WIDGET_CHARS = 4_000_000
MAX_CELL_CHARS = 2 * MAX_HAND_IN_CHARS
MAX_NOTEBOOK_CHARS = 16_000_000
#: how long a cut cell may go on after its interrupt before the kernel is stopped (s)
GRACE_SECONDS = 10.0  # more than nbclient's iopub_timeout (4 s) after the reply
#: the largest message part the grader takes from a kernel (bytes): a larger one ends
#: its connection (ZMQ_MAXMSGSIZE; ZMQ connects again), and a cell keeps less anyway
MAX_MESSAGE_BYTES = 16 << 20
#: the messages ZMQ may hold for the grader on each socket (ZMQ_RCVHWM, else 1000):
#: frames signed once and sent again and again by reference cost the kernel nothing,
#: and the grader took 1 GB of them into its memory while it parsed the first ones
MAX_QUEUED = 32
#: the start of the note that replaces a cell's excess output
NOTE = "[grading] output cut here"
#: the note of a cell whose kernel said it was done with it while it still ran it (the
#: outputs that came after that are not kept: nbclient ends a cell's outputs at its idle)
FALSE_IDLE = (
    "[grading] the kernel said that this cell was done, and did not answer while it was "
    "(its code can send that message): it was watched as a running cell from then on, "
    "and what it printed after that is not kept\n"
)
#: the deepest nesting of lists and dicts that a message's content may have: nbformat
#: makes an output's data into its nodes one Python call a level (two frames), so
#: 900 levels of ``application/json`` (which the kernel's JSON writer sends) ended
#: nbgrader with ``RecursionError``: the submission's grade was lost
MAX_DEPTH = 64
#: what stands for an output nested deeper than that
DEEP = f"[grading] an output nested more than {MAX_DEPTH} levels deep was dropped"
#: what the last step sends for one method test (its cell names the function)
LATER_CODE = (
    "from course_lib.handin import run_later as _run_later\n"
    "_run_later({problem!r}, {name!r}, {cases}, guard={guard!r})\n"
)
#: the error a method test's cell gets when its hidden cases did not hand in results
#: (the last step timed out, or the kernel had stopped): the grader's words only
STOPPED = "HiddenCasesStopped"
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
    """``Execute`` with each cell's outputs bounded on arrival (see the module), and a
    last step that runs the method tests' hidden cases after the notebook's last cell
    (:meth:`run_later`)."""

    key_file = Unicode(
        "", help="the course's trusted key: the hidden cases of the method tests"
    ).tag(config=True)

    # ------------------------------------------------------------ the last step

    def preprocess(self, nb, resources=None, km=None):
        """nbconvert's, then (the kernel has ended) every file of the kernel's folder that
        was written after the last cell removed (:mod:`course_lib.grader.lastwrites`).
        The graded notebook keeps no widget state (:meth:`set_widgets_metadata`), not
        even one the submission brought in its metadata."""
        self._before_last_step = None
        nb.metadata.pop("widgets", None)
        try:
            return super().preprocess(nb, resources, km)
        finally:
            self._remove_late_writes(resources)

    def set_widgets_metadata(self) -> None:
        """No widget state in the graded notebook (nbclient's would save it in the
        notebook's metadata). A page made from a notebook with widget state (the
        feedback, the Formgrader's view) loads the widget manager from a CDN when it is
        opened, and it the module each widget's model names: an npm package of the
        student's own would run in the instructor's browser, on the Formgrader's origin.
        Its outputs stay (a widget shows as nothing without its state)."""
        self.nb.metadata.pop("widgets", None)

    def preprocess_cell(self, cell, resources, index):
        out = super().preprocess_cell(cell, resources, index)
        if index == len(self.nb.cells) - 1:
            self.run_later(resources)
        return out

    def _kernel_folder(self, resources) -> str | None:
        return ((resources or {}).get("metadata") or {}).get("path") or None

    def _remove_late_writes(self, resources) -> None:
        from pathlib import Path

        from . import lastwrites, state

        before, folder = getattr(self, "_before_last_step", None), self._kernel_folder(resources)
        if before is None or not folder:
            return
        try:
            gone = lastwrites.remove_changed(folder, before)
        except OSError as exc:  # never the grade's loss: said in the log
            self.log.warning("files written after the last cell not removed: %s", exc)
            return
        nbg = (resources or {}).get("nbgrader", {})
        if gone and self.key_file and nbg.get("student") and nbg.get("assignment"):
            lines = [f"{p}: removed after grading, {lastwrites.WHY} made at run time" for p in gone]
            root = Path(self.key_file).parent.parent
            state.add_notes(root, nbg["student"], nbg["assignment"], lines)

    def _later_tests(self, resources) -> list[tuple[int, list[dict[str, Any]]]]:
        """(index of the test cell, its later method items), in the notebook's order:
        the first copy of each test cell (:func:`course_lib.grader.repair.first_copies`,
        the rule of the whole pipeline) whose items in the course's key are
        ``_hand_in_later`` calls."""
        assignment = (resources or {}).get("nbgrader", {}).get("assignment")
        if not self.key_file or not assignment:
            return []
        from .repair import first_copies

        with open(self.key_file, encoding="utf-8") as fh:
            tests = json.load(fh).get("tests", {}).get(assignment, {})
        out = []
        for gid, index in sorted(first_copies(self.nb.cells).items(), key=lambda kv: kv[1]):
            items = [i for i in tests.get(gid, []) if i.get("kind") == "method" and i.get("later")]
            if items and self.nb.cells[index].cell_type == "code":
                out.append((index, items))
        return out

    def run_later(self, resources) -> None:
        """The last step: for each method test, in the kernel that ran the student's
        code, call the function its cell named (:func:`course_lib.handin.hand_in_later`)
        on the hidden cases (sent only now, from the course's key), and put the
        hand-ins, and nothing else of what the kernel sent, into that test cell.

        Every output of every cell was received before this step (nbclient keeps a
        cell's messages only until that cell ends), so none can carry a hidden input;
        and nothing the kernel sends now reaches a notebook cell: the step runs as a
        cell of its own, appended and removed again, whose display updates rewrite its
        own outputs only (:meth:`_update_display_id`), and the widgets' state is put
        back as it was before (an output widget or a slider set now would be saved in
        the notebook's metadata)."""
        tests = self._later_tests(resources)
        if not tests:
            return
        folder = self._kernel_folder(resources)
        if folder:  # what the kernel wrote from now on may hold hidden inputs
            from .lastwrites import snapshot

            try:
                self._before_last_step = snapshot(folder)
            except OSError as exc:  # the hidden cases still run
                self.log.warning("the kernel's folder could not be recorded: %s", exc)
        # (nbclient sets both in reset_execution_trackers, which mypy cannot follow)
        saved = copy.deepcopy(self.widget_state), copy.deepcopy(self.widget_buffers)  # type: ignore[has-type]
        try:
            for index, items in tests:
                self._run_one(self.nb.cells[index], items)
        finally:
            self.widget_state, self.widget_buffers = saved

    def _run_one(self, test, items: list[dict[str, Any]]) -> None:
        code = "".join(
            LATER_CODE.format(
                problem=i["problem"], name=i["name"], cases=i["cases_source"],
                guard=tuple(i.get("guard", ())),
            )
            for i in items
        )  # fmt: skip
        step = v4.new_code_cell(code)
        self.nb.cells.append(step)
        k = len(self.nb.cells) - 1
        try:
            step = self.execute_cell(step, k, store_history=False)
        finally:
            del self.nb.cells[k:]
            self._forget(k)
        handed = [
            v4.new_output("display_data", data={HAND_IN_MIME: o["data"][HAND_IN_MIME]})
            for o in step.get("outputs", [])
            if o.get("output_type") in ("display_data", "execute_result")
            and HAND_IN_MIME in (o.get("data") or {})
        ]
        test.outputs.extend(handed)
        if not handed and any(o.get("output_type") == "error" for o in step.get("outputs", [])):
            why = (
                "the hidden cases did not run to the end (the time limit, or the kernel "
                "had stopped)"
            )
            test.outputs.append(_error(STOPPED, why))

    def _forget(self, index: int) -> None:
        """Drop what nbclient and the caps recorded of the last step's cell ``index``."""
        for cell_map in self._display_id_map.values():
            cell_map.pop(index, None)
        self._counts()["cells"].pop(index, None)

    def _counts(self) -> dict[str, Any]:
        nb_id = id(getattr(self, "nb", None))
        state = getattr(self, "_cap_state", None)
        if state is None or state["nb"] != nb_id:
            state = {"nb": nb_id, "total": 0, "cells": {}, "stopped": None, "current": None,
                     "widgets": 0}  # fmt: skip
            self._cap_state = state
        return state

    # ------------------------------------------------------------ the kernel's side

    async def async_execute_cell(self, cell, cell_index, execution_count=None, store_history=True):
        state = self._counts()
        if state["stopped"] is not None:  # the kernel was stopped in an earlier cell
            if cell.cell_type == "code":
                cell.outputs = [_error("CellNotRun", state["stopped"])]
            return cell
        current = {"index": cell_index, "cell": cell, "done": asyncio.Event(), "stop": None}
        state["current"] = current
        self._stall_watch().begin()
        try:
            result = await super().async_execute_cell(
                cell, cell_index, execution_count=execution_count, store_history=store_history
            )
        except DeadKernelError:
            result = cell
            if current["stop"] is None:  # it died of itself (out of memory, killed)
                state["stopped"] = self._died_reason()
                # (autograde.py grades once more on these words in the log)
                self.log.warning("Kernel died in cell %s: %s", cell_index, state["stopped"])
                cell.outputs.append(_error("KernelDied", state["stopped"]))
        finally:
            if current["stop"] is not None:
                await current["stop"]  # the cell ended, or the kernel was stopped
            state["current"] = None
        lost, self._iopub_lost = getattr(self, "_iopub_lost", False), False
        if lost and state["stopped"] is None:
            await self._reconnect_iopub(cell)  # (drained too)
        elif state["cells"].get(cell_index, {}).get("capped") and state["stopped"] is None:
            await self._drain()  # the next cell's messages must not queue behind the flood
        if state["stopped"] is not None and state["cells"].get(cell_index, {}).get("capped"):
            cell.outputs.append(_error("OutputLimit", state["stopped"]))
        return result

    # nbclient binds its own coroutine here (``execute_cell = run_sync(async_execute_cell)``),
    # which nbconvert's ``preprocess_cell`` calls: without this line, the method above
    # would never run at grading
    execute_cell = run_sync(async_execute_cell)

    async def async_start_new_kernel_client(self):
        """nbclient's, its client's channels :class:`_Checked` and its sockets bounded
        (:data:`MAX_MESSAGE_BYTES`, :data:`MAX_QUEUED`)."""
        assert self.km is not None
        make = self.km.client

        def client(**kwargs):
            kc = make(**kwargs)
            for name in ("shell", "iopub", "stdin", "control"):
                setattr(kc, f"{name}_channel_class", _Checked)
            kc.context.setsockopt(zmq.MAXMSGSIZE, MAX_MESSAGE_BYTES)
            kc.context.setsockopt(zmq.RCVHWM, MAX_QUEUED)
            return kc

        km = self.km
        km.client = client
        try:
            kc = await super().async_start_new_kernel_client()
        finally:  # nbclient drops self.km when the start fails: the error it raised stands
            del km.client
        self._sockets_at_start = self._socket_folder_entries()  # before any student code
        return kc

    start_new_kernel_client = run_sync(async_start_new_kernel_client)  # as above

    def _memory_mb(self) -> int | None:
        """The kernel's memory limit, when it is the grading sandbox's."""
        from .sandbox import KERNEL_NAME, memory_mb

        return memory_mb() if self.kernel_name == KERNEL_NAME else None

    def _died_reason(self) -> str:
        mb = self._memory_mb()
        limit = f" (it may have run out of its {mb} MB of memory)" if mb else ""
        return f"the kernel died in this cell{limit}; the cells after it were not run"

    async def _async_poll_for_reply(self, msg_id, cell, timeout, poll_output, *tasks):
        msg = await self._watched_reply(msg_id, cell, timeout, poll_output, *tasks)
        if "header" in msg and poll_output.cancelled():
            # the reply came, the cell's IOPub idle did not (nbclient's iopub_timeout)
            self._iopub_lost = True
        if self._stall_watch().refuted:  # said (and the retry of lost requests skips it)
            cell.outputs.append(v4.new_output("stream", name="stderr", text=FALSE_IDLE))
        current = self._counts()["current"]
        if current is None:
            return msg
        if "header" in msg:  # the kernel's reply, not a timeout's
            current["done"].set()
        elif poll_output.cancelled() and current["stop"] is None:
            # timed out, and not idle iopub_timeout after nbclient's interrupt: the code
            # ignores it, or the kernel lost the request (the cell's outputs are left
            # as they are: autograde.stalled_cells grades such a cell once more)
            current["stop"] = asyncio.ensure_future(self._stop_deaf(msg_id))
        return msg

    async def _watched_reply(self, msg_id, cell, timeout, poll_output, *tasks):
        """nbclient's wait for the cell's reply, the kernel watched for a stall
        (:mod:`course_lib.kernelwatch`) meanwhile: a stall ends the cell as its time
        limit would, only sooner (:meth:`_stalled_reply`)."""
        watch = self._stall_watch()
        wait = asyncio.ensure_future(
            super()._async_poll_for_reply(msg_id, cell, timeout, poll_output, *tasks)
        )
        try:
            why = await kernelwatch.stalled(wait, watch, kc=self.kc)
            if why is not None and watch.kind == kernelwatch.NO_REPLY:
                came, answered = await kernelwatch.confirm(self.kc, wait, watch.stall)
                if came:
                    self.log.warning("The kernel stalled: %s; %s", why, came)
                    why = None
                elif answered is False:  # its idle was its word only: still busy
                    self.log.warning(
                        "The kernel said it was done with cell %s, and did not answer a "
                        "kernel_info request in %g s: it is still running it (its idle "
                        "is ignored)", (self._counts()["current"] or {}).get("index", "?"),
                        watch.stall,
                    )  # fmt: skip
                    watch.refute_idle()
                    why = await kernelwatch.stalled(wait, watch, kc=self.kc)
            if why is not None and watch.kind == kernelwatch.GUARDED:  # at either wait
                wait.cancel()
                with contextlib.suppress(BaseException):
                    await wait
                return await self._guarded_stop(msg_id, why, cell, poll_output, *tasks)
        except asyncio.CancelledError:  # nbclient's poll found the kernel dead
            wait.cancel()
            raise
        if why is None:
            if watch.woken:
                self.log.warning("A reply waited unseen until the stall watch woke its poll")
            return wait.result()
        wait.cancel()
        with contextlib.suppress(BaseException):
            await wait
        seen = await asyncio.to_thread(watch.diagnose)
        index = (self._counts()["current"] or {}).get("index", "?")
        self.log.warning("The kernel stalled in cell %s: %s\n%s", index, why, seen)
        done = watch.kind == kernelwatch.NO_REPLY
        return await self._stalled_reply(msg_id, why, done, cell, poll_output, *tasks)

    async def _stalled_reply(self, msg_id, why, done, cell, poll_output, *tasks):
        """What nbclient does when a cell's time limit passes (its
        ``_async_handle_timeout`` and the wait for IOPub after it): the kernel
        interrupted, and the cell's reply nbgrader's ``CellTimeoutError``, whose text
        says why. So the cell ends as a timed-out one: graded once more if it had no
        output (``tools.course.autograde.stalled_cells``), else with this reason; and a
        kernel still busy :data:`GRACE_SECONDS` later is stopped (:meth:`_stop_deaf`).
        A kernel that is ``done`` with the cell (it said idle; only its reply was lost)
        is not interrupted: nothing runs, and the interrupt would reach the next cell
        (it did: a test cell's hand-in lost to a ``KeyboardInterrupt``)."""
        from nbclient.exceptions import CellTimeoutError

        assert self.km is not None
        if not self.interrupt_on_timeout:
            raise CellTimeoutError(f"the kernel stalled: {why}")
        if not done:
            self.log.error("Interrupting kernel")
            await ensure_async(self.km.interrupt_kernel())
        said = f"the kernel stalled ({why}); the cell was ended before its time limit"
        base = self.error_on_timeout or {"ename": "CellTimeoutError"}
        content = {**base, "status": "error", "evalue": said,
                   "traceback": [f"{base.get('ename', 'CellTimeoutError')}: {said}"]}  # fmt: skip
        try:
            await asyncio.wait_for(poll_output, self.iopub_timeout)
        except (TimeoutError, Empty):
            if self.raise_on_iopub_timeout:
                for task in tasks:
                    task.cancel()
                raise CellTimeoutError.error_from_timeout_and_cell(
                    "Timeout waiting for IOPub output", self.iopub_timeout, cell
                ) from None
            self.log.warning("Timeout waiting for IOPub output")
        for task in tasks:  # nbclient's poll of the kernel for this cell
            task.cancel()
        return {"content": content, "parent_header": {"msg_id": msg_id}}

    def _stall_watch(self) -> kernelwatch.Watch:
        """This client's watch (one kernel at a time; made on first use), with the guard
        of the folder of the kernel's sockets (:meth:`_socket_guard`)."""
        watch = getattr(self, "_watch", None)
        if watch is None:
            watch = self._watch = kernelwatch.Watch(
                lambda: kernelwatch.kernel_pid(self.km), guard=self._socket_guard
            )
        return watch

    def _socket_folder(self) -> str | None:
        """The folder of the sandboxed kernel's Unix sockets (``KernelManager.ip``'s),
        or None (another transport, or not the grading sandbox)."""
        from .sandbox import KERNEL_NAME

        km = self.km
        if km is None or self.kernel_name != KERNEL_NAME or getattr(km, "transport", "") != "ipc":
            return None
        return os.path.dirname(str(km.ip)) or None

    def _socket_folder_entries(self) -> set[str] | None:
        folder = self._socket_folder()
        if folder is None:
            return None
        try:
            return set(os.listdir(folder))
        except OSError:
            return None

    def _socket_guard(self) -> str | None:
        """Why the kernel must be stopped: it made entries in the folder of its sockets,
        which is bound into the sandbox read-write (the kernel makes its sockets there)
        and lies on the grading machine's disk, bounded by nothing but its free space
        (a kernel made 3000 files there, and may make 64 MB ones, one after the other).
        Checked about once a second while a cell runs (:class:`kernelwatch.Watch`)."""
        before = getattr(self, "_sockets_at_start", None)
        now = self._socket_folder_entries()
        if before is None or now is None:
            return None
        km = self.km
        base = os.path.basename(str(km.ip))
        ports = ("shell_port", "iopub_port", "stdin_port", "control_port", "hb_port")
        own = {f"{base}-{getattr(km, p, '')}" for p in ports}
        self._foreign = sorted(now - before - own)
        if not self._foreign:
            return None
        return (
            f"the kernel made {len(self._foreign)} entries in the folder of its sockets, "
            "on the grading machine's disk"
        )

    def _remove_foreign(self) -> None:
        """Remove what :meth:`_socket_guard` found (the kernel has been stopped)."""
        folder = self._socket_folder()
        if folder is None:
            return
        for name in getattr(self, "_foreign", []):
            path = os.path.join(folder, name)
            try:
                if os.path.isdir(path) and not os.path.islink(path):
                    shutil.rmtree(path)
                else:
                    os.unlink(path)
            except OSError as exc:
                self.log.warning("could not remove %s: %s", path, exc)

    async def _guarded_stop(self, msg_id, why, cell, *tasks):
        """Stop the kernel (:meth:`_socket_guard` found why), mark the cell and every
        later one (``CellNotRun``), remove what it made; the cell's reply, as nbclient
        waits for it."""
        state = self._counts()
        state["stopped"] = (
            f"{NOTE}: {why}; the kernel was stopped and the cells after it were not run"
        )
        self.log.warning(
            "The kernel was stopped in cell %s: %s", (state["current"] or {}).get("index", "?"), why
        )
        if state["current"] is not None:  # (a stop of its own: not the deaf kernel's)
            state["current"]["stop"] = asyncio.ensure_future(asyncio.sleep(0))
        for task in tasks:
            task.cancel()
        await ensure_async(self.km.shutdown_kernel(now=True))
        self._remove_foreign()
        cell.outputs.append(_error("KernelStopped", state["stopped"]))
        content = {"status": "error", "ename": "KernelStopped", "evalue": state["stopped"],
                   "traceback": [f"KernelStopped: {state['stopped']}"]}  # fmt: skip
        return {"content": content, "parent_header": {"msg_id": msg_id}}

    async def _drain(self) -> None:
        """Read (and drop) what the flood left queued on IOPub, until a kernel_info
        request's idle comes through: then the queues are empty and nothing the next
        cell sends is dropped at ZMQ's high-water mark (its idle may itself be dropped
        while they are full: asked again)."""
        assert self.kc is not None
        loop = asyncio.get_running_loop()
        deadline = loop.time() + 6 * GRACE_SECONDS
        while loop.time() < deadline:
            msg_id = self.kc.kernel_info()
            while True:
                try:
                    msg = await ensure_async(self.kc.iopub_channel.get_msg(timeout=2))
                except Exception:  # queue.Empty: that idle was dropped; ask again
                    break
                content = msg.get("content") or {}
                if (
                    msg["parent_header"].get("msg_id") == msg_id
                    and content.get("execution_state") == "idle"
                ):
                    return
        self.log.warning("IOPub still flooded %s s after the cut", 6 * GRACE_SECONDS)

    async def _reconnect_iopub(self, cell) -> None:
        """A new IOPub socket after a cell whose IOPub messages stopped coming (its idle
        never came), drained until a ``kernel_info`` request's idle comes through it
        (:meth:`_drain`). A message larger than :data:`MAX_MESSAGE_BYTES` (one print of
        20 MB) makes ZMQ end the socket's connection as a protocol error, for good: every
        later cell lost its outputs, hand-ins included (a solved notebook scored 0, with
        no fault said), and waited nbclient's ``iopub_timeout`` for its idle. The cell
        gets a note (:data:`NOTE`) that its output did not all come."""
        assert self.kc is not None
        old, self.kc._iopub_channel = self.kc._iopub_channel, None
        if old is not None:
            old.close()
        self.kc.iopub_channel  # noqa: B018 (connects a new socket, of the same class)
        self.log.warning("a cell's IOPub output did not end: IOPub connected again")
        if cell.cell_type == "code":
            text = (
                f"\n{NOTE}: this cell's output did not all reach the grader (a message "
                f"larger than {MAX_MESSAGE_BYTES >> 20} MB, or too many at once). The "
                "rest is not shown; the next cells are graded as usual.\n"
            )
            cell.outputs.append(v4.new_output("stream", name="stderr", text=text))
        await self._drain()

    async def _stop_deaf(self, msg_id: str) -> None:
        """Stop the kernel unless it replies to ``msg_id`` within :data:`GRACE_SECONDS`."""
        assert self.kc is not None and self.km is not None
        loop = asyncio.get_running_loop()
        deadline = loop.time() + GRACE_SECONDS
        while (left := deadline - loop.time()) > 0:
            try:
                reply = await ensure_async(self.kc.shell_channel.get_msg(timeout=left))
            except Exception:  # queue.Empty: no reply in time
                break
            if reply["parent_header"].get("msg_id") == msg_id:
                return  # it ended after all
        self._counts()["stopped"] = (
            f"{NOTE}: the cell timed out and went on {GRACE_SECONDS:g} s after its "
            "interrupt; the kernel was stopped and the cells after it were not run"
        )
        self.log.warning("the kernel ignored its interrupt: stopped")
        await ensure_async(self.km.shutdown_kernel(now=True))

    def _cut(self, outs, cell_index: int, chars: int, count: int) -> None:
        """Cut the cell's output here (one note) and stop the kernel's flood."""
        state = self._counts()
        cell = state["cells"].setdefault(cell_index, {"chars": 0, "capped": False, "errors": 0})
        if cell["capped"]:
            return
        cell["capped"] = True
        outs.append(note(chars, count))
        current = state["current"]
        if not _in_event_loop():
            return  # not executing (a unit test of the cut)
        if current is not None and current["index"] == cell_index and current["stop"] is None:
            # (done when the kernel replies: the cell ended; the IOPub idle may be lost)
            current["stop"] = asyncio.ensure_future(self._stop_flood(current["done"]))

    async def _stop_flood(self, done: asyncio.Event) -> None:
        """Interrupt the kernel; stop it if the cell has not ended :data:`GRACE_SECONDS`
        later."""
        assert self.km is not None
        await ensure_async(self.km.interrupt_kernel())
        try:
            await asyncio.wait_for(done.wait(), GRACE_SECONDS)
        except TimeoutError:
            self._counts()["stopped"] = (
                f"{NOTE}: the cell went on printing {GRACE_SECONDS:g} s after its interrupt; "
                "the kernel was stopped and the cells after it were not run"
            )
            self.log.warning("the kernel ignored its interrupt: stopped")
            await ensure_async(self.km.shutdown_kernel(now=True))

    # ------------------------------------------------------------ nbclient's side

    def output(self, outs, msg, display_id, cell_index):
        state = self._counts()
        cell = state["cells"].setdefault(cell_index, {"chars": 0, "capped": False, "errors": 0})
        content = msg.get("content") or {}
        size = _size(content)
        if msg.get("msg_type") == "error" and content.get("ename") == "MemoryError":
            mb = self._memory_mb()
            if mb:  # say which memory: the grading kernel's, not the student's machine's
                why = f"the grading kernel ran out of its {mb} MB of memory"
                msg = {**msg, "content": {**content, "evalue": f"{content.get('evalue')} ({why})"}}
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
            self._cut(outs, cell_index, cell["chars"] + size, len(outs) + 1)
            return None
        cell["chars"] += size
        state["total"] += size
        hooked = self.output_hook_stack[msg["parent_header"].get("msg_id")]
        if _merges(outs, msg) and not hooked and not self.clear_before_next_output:
            outs[-1]["text"] += content.get("text", "")
            return outs[-1]
        return super().output(outs, msg, display_id, cell_index)

    def handle_comm_msg(self, outs, msg, cell_index):
        """nbclient's (a widget's state kept for the notebook's metadata) within
        :data:`MAX_WIDGET_CHARS` for the notebook: a larger state is dropped."""
        content = msg.get("content") or {}
        size = len(json.dumps(content.get("data"), default=str))
        size += sum(len(b) for b in msg.get("buffers") or [])
        state = self._counts()
        if state["widgets"] + size > MAX_WIDGET_CHARS:
            self.log.warning("widget state beyond %s characters: dropped", MAX_WIDGET_CHARS)
            return None
        state["widgets"] += size
        return super().handle_comm_msg(outs, msg, cell_index)

    def process_message(self, msg, cell, cell_index):
        self._message_cell = cell_index  # the cell whose message this is (for below)
        self._stall_watch().saw(msg)
        # text that UTF-8 cannot encode (a lone surrogate, which a kernel's JSON can
        # carry as an escape) would fail the graded notebook's write: the grade was lost
        content = unicode_only(msg.get("content") or {})
        meta = content.get("metadata")
        if isinstance(meta, dict) and "filenames" in meta:
            # nbconvert's pages show <img src=metadata.filenames[mime]> in place of the
            # image's data (ExtractOutputPreprocessor's field): a kernel's own names
            # made the Formgrader's page and the feedback load a remote address (a
            # beacon) or a path of the instructor's server when opened
            content = {**content, "metadata": {k: v for k, v in meta.items() if k != "filenames"}}
        msg = {**msg, "content": content}
        return super().process_message(msg, cell, cell_index)

    def _update_display_id(self, display_id, msg):
        """nbclient's update of every output with this display id, kept to the cell
        whose message it is: an update (or a new display with the id) from a later cell
        rewrote an earlier cell's output, so a cell run after a method test could put
        its hidden inputs into a cell before it, whose outputs the feedback shows."""
        if _size(msg.get("content") or {}) > MAX_CELL_CHARS:
            return  # an update as large as a cell's whole allowance is dropped
        everywhere = self._display_id_map.get(display_id)
        if not everywhere:
            return
        here = getattr(self, "_message_cell", None)
        self._display_id_map[display_id] = {i: v for i, v in everywhere.items() if i == here}
        try:
            super()._update_display_id(display_id, msg)
        finally:
            self._display_id_map[display_id] = everywhere


_PLAIN_NAME = re.compile(r"[A-Za-z_][A-Za-z0-9_.]{0,99}")


def plain_name(ename: str) -> str:
    """An exception's name as make autograde's report, the feedback and the Formgrader
    show it: a plain (dotted) name is kept, anything else has each character that is no
    letter, digit, ``_`` or ``.`` made ``_``, at most 100 (the student's code names its
    exceptions: one was an escape sequence for the instructor's terminal, then a line
    break and a forged row of the report).

    >>> plain_name("ValueError"), plain_name("np.linalg.LinAlgError")
    ('ValueError', 'np.linalg.LinAlgError')
    >>> plain_name("Boom\\x1b[2J\\nann,hw,8,8")
    'Boom__2J_ann_hw_8_8'
    """
    if _PLAIN_NAME.fullmatch(ename):
        return ename
    return "".join(ch if ch.isalnum() or ch in "_." else "_" for ch in ename)[:100] or "_"


def unicode_only(obj: Any) -> Any:
    """``obj`` (JSON data) with each lone surrogate of its strings, keys included,
    replaced by U+FFFD: text that UTF-8 can encode.

    >>> unicode_only({"text": "a\\ud800b", "k\\udfff": ["ok"]})
    {'text': 'a\ufffdb', 'k\ufffd': ['ok']}
    """
    if isinstance(obj, str):
        try:
            obj.encode("utf-8")
        except UnicodeEncodeError:  # (a valid pair of surrogates is kept, joined)
            return obj.encode("utf-16", "surrogatepass").decode("utf-16", "replace")
        return obj
    if isinstance(obj, dict):
        return {unicode_only(k): unicode_only(v) for k, v in obj.items()}
    if isinstance(obj, list):
        return [unicode_only(v) for v in obj]
    return obj


class _Checked(AsyncZMQSocketChannel):
    """A channel that drops every message that is not signed, fresh and well formed:
    jupyter_client raised ``ValueError`` on a message sent twice ("Duplicate
    Signature") or badly signed, and nbclient on one of the wrong shape (a list for a
    header): the kernel's code ended its own grading, and the grade was lost."""

    #: the parents of the last replies received (:func:`course_lib.kernelwatch.answered`:
    #: whether the kernel answered a ``kernel_info`` request, its real state)
    replied: Any = None

    async def _recv(self, **kwargs: Any) -> dict[str, Any]:  # type: ignore[override]
        try:
            msg = await super()._recv(**kwargs)
        except Exception:  # noqa: BLE001 (the socket's own failures recur at its poll)
            return _ignored()
        if not _well_formed(msg):
            return _ignored()
        if _deeper_than(msg["content"], MAX_DEPTH):
            flat = _flattened(msg)
            if flat is None:
                return _ignored()
            msg = flat
        if isinstance(msg["content"].get("ename"), str):  # an error, or a reply's: a name
            msg["content"]["ename"] = plain_name(msg["content"]["ename"])  # the report prints
        if self.replied is None:
            self.replied = collections.deque(maxlen=64)
        self.replied.append(msg["parent_header"].get("msg_id"))
        return msg


def _ignored() -> dict[str, Any]:
    """A message that answers nothing nbclient waits for (no parent)."""
    header = {"msg_type": "course_lib_ignored", "msg_id": ""}
    return {"header": header, "msg_id": "", "msg_type": header["msg_type"],
            "parent_header": {}, "metadata": {}, "content": {}, "buffers": []}  # fmt: skip


def _well_formed(msg: dict[str, Any]) -> bool:
    """The fields that nbclient and this module read have the types they expect."""
    if not all(isinstance(msg.get(k), dict) for k in ("header", "parent_header", "content")):
        return False
    kind, c = msg.get("msg_type"), msg["content"]
    count = c.get("execution_count")
    if not isinstance(kind, str) or not (count is None or type(count) is int):
        return False
    if not isinstance(c.get("transient") or {}, dict):
        return False
    if kind == "status":
        return isinstance(c.get("execution_state"), str)
    if kind == "stream":
        return c.get("name") in ("stdout", "stderr") and isinstance(c.get("text"), str)
    if kind in ("display_data", "execute_result", "update_display_data"):
        data = c.get("data")
        return (
            isinstance(data, dict)
            and all(isinstance(k, str) for k in data)
            and isinstance(c.get("metadata", {}), dict)
        )
    if kind == "error":
        trace = c.get("traceback", [])
        return (
            isinstance(c.get("ename"), str)
            and isinstance(c.get("evalue"), str)
            and isinstance(trace, list)
            and all(isinstance(x, str) for x in trace)
        )
    if kind == "clear_output":
        return isinstance(c.get("wait", False), bool)
    if kind == "execute_reply":
        return isinstance(c.get("status"), str)
    return True


def _deeper_than(obj: Any, limit: int) -> bool:
    """Whether lists and dicts in ``obj`` nest more than ``limit`` levels deep (walked
    without recursion: the depth is the kernel's choice).

    >>> deep = 1
    >>> for _ in range(10_000):
    ...     deep = [deep]
    >>> _deeper_than({"data": deep}, 64), _deeper_than({"data": [[1], {"a": [2]}]}, 64)
    (True, False)
    """
    todo = [(obj, 0)]
    while todo:
        value, depth = todo.pop()
        children: Iterable[Any]
        if isinstance(value, dict):
            children = value.values()
        elif isinstance(value, list):
            children = value
        else:
            continue
        if depth >= limit:
            return True
        todo.extend((child, depth + 1) for child in children)
    return False


def _flattened(msg: dict[str, Any]) -> dict[str, Any] | None:
    """A message whose content nests too deeply (:data:`MAX_DEPTH`): an output becomes
    the note :data:`DEEP` (its display id kept, if it had a plain one); any other
    message is dropped (None)."""
    kind, content = msg.get("msg_type"), msg["content"]
    if kind not in ("display_data", "execute_result", "update_display_data"):
        return None
    new: dict[str, Any] = {"data": {"text/plain": DEEP}, "metadata": {}}
    display_id = (content.get("transient") or {}).get("display_id")
    if isinstance(display_id, str):
        new["transient"] = {"display_id": display_id}
    if kind == "execute_result":
        new["execution_count"] = content.get("execution_count")
    return {**msg, "content": new}


def _error(ename: str, why: str) -> Any:
    return v4.new_output("error", ename=ename, evalue=why, traceback=[f"{ename}: {why}"])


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


def _in_event_loop() -> bool:
    """Whether an asyncio event loop runs here (the executor's, during a grading run)."""
    try:
        asyncio.get_running_loop()
    except RuntimeError as no_loop:  # named: the bare form is a line of 08's solutions,
        del no_loop  # which the wheel's leak scan refuses
        return False
    return True
