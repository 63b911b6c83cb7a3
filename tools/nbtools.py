"""Shared notebook helpers for the tools: reading, normalising, writing."""

from __future__ import annotations

import asyncio
import contextlib
import copy
import datetime
import functools
import json
import os
import sys
from pathlib import Path

import nbformat

from course_lib import kernelwatch

ROOT = Path(__file__).resolve().parent.parent
NOTEBOOK_DIR = ROOT / "notebooks"
BUILD = ROOT / "build"

KERNELSPEC = {"display_name": "Python 3 (ipykernel)", "language": "python", "name": "python3"}
LANGUAGE_INFO = {"name": "python", "pygments_lexer": "ipython3", "file_extension": ".py"}
WIDGET_MIME = "application/vnd.jupyter.widget-view+json"
# The time limit of one cell when the tools execute a notebook (handouts, regen and the
# tests), in seconds; NOTEBOOK_CELL_TIMEOUT overrides it. The slowest cell measured,
# cell 23 of 08, takes 18 to 37 s under strict nbval on the loaded two-core machine
# (the handouts' slider frames at most 8 s, those of 05), and passed 120 s twice in a
# row at a load of 15 to 20 (the handout build then failed): hence 300. A kernel can
# stall: ipykernel 7 sometimes leaves an execute request unread (the kernel idles, the
# client waits for ever; ipykernel issue 1554). The limit catches that; the notebook
# runs once more.
CELL_TIMEOUT = 300
RETRIES = 1
# A stalled kernel never says so: it leaves the request unread, or says it is done and
# its reply never comes, or says busy and then waits for nothing, using no CPU. The
# watch that finds each (course_lib.kernelwatch, shared with grading) runs the notebook
# again without waiting out CELL_TIMEOUT (01 waited 300 s for one in the idle cold make
# test of 2026-12-21; 07 and 08 busy ones in the next). NOTEBOOK_STALL_SECONDS (30) and
# NOTEBOOK_STALL_BUSY_SECONDS (60) set its limits.
STALL_SECONDS = kernelwatch.STALL_SECONDS
# every stall the watch finds, with the kernel's stacks (py-spy) or threads' wait channels
STALL_LOG = BUILD / "stalls.log"


def notebooks() -> list[Path]:
    return sorted(NOTEBOOK_DIR.glob("*.ipynb"))


def read(path: Path) -> nbformat.NotebookNode:
    return nbformat.read(path, as_version=4)


def cell_timeout() -> int:
    return int(os.environ.get("NOTEBOOK_CELL_TIMEOUT", CELL_TIMEOUT))


stall_seconds = kernelwatch.stall_seconds


@functools.cache
def _client_class():
    """nbclient's ``NotebookClient``, each request watched for a stalled kernel
    (:mod:`course_lib.kernelwatch`); made once: nbclient is imported only when a
    notebook is executed."""
    from nbclient import NotebookClient
    from nbclient.exceptions import CellTimeoutError

    class KernelStalled(CellTimeoutError):
        """The kernel stalled on a cell (:meth:`course_lib.kernelwatch.Watch.check`);
        the message says how, then what the kernel was doing."""

    class StallWatch(NotebookClient):
        watch: kernelwatch.Watch | None = None

        def process_message(self, msg, cell, cell_index):
            if self.watch is not None:
                self.watch.saw(msg)
            return super().process_message(msg, cell, cell_index)

        async def async_execute_cell(self, cell, cell_index, execution_count=None,
                                     store_history=True):  # fmt: skip
            if self.watch is None:
                self.watch = kernelwatch.Watch(lambda: kernelwatch.kernel_pid(self.km))
            self.watch.begin()
            run = asyncio.ensure_future(
                super().async_execute_cell(cell, cell_index, execution_count, store_history)
            )
            why = await kernelwatch.stalled(run, self.watch, kc=self.kc)
            where = f"notebook in {self.resources.get('metadata', {}).get('path', '?')}"
            if why is not None and self.watch.kind == kernelwatch.NO_REPLY:
                came = await kernelwatch.nudged(self.kc, run, self.watch.stall)
                if came:
                    _record_stall(where, f"cell {cell_index}: {why}; {came}")
                    why = None
            if why is None:
                if self.watch.woken:  # (the evidence of the cause: kept)
                    _record_stall(where, f"cell {cell_index}: {_WOKEN}")
                return run.result()
            seen = await asyncio.to_thread(self.watch.diagnose)
            # the cell's run and nbclient's poll of the kernel (a task of its own,
            # which the run does not cancel when it is cancelled)
            for task in [run, *asyncio.all_tasks()]:
                if task is run or "_async_poll_kernel_alive" in repr(task.get_coro()):
                    task.cancel()
            with contextlib.suppress(BaseException):
                await run
            raise KernelStalled(f"cell {cell_index}: {why}\n{seen}")

    return StallWatch


def execute(
    nb: nbformat.NotebookNode,
    cwd: Path,
    *,
    name: str = "notebook",
    timeout: int | None = None,
    retries: int = RETRIES,
    **client_options,
) -> nbformat.NotebookNode:
    """Run a copy of ``nb`` top to bottom in a fresh ``python3`` kernel in ``cwd``.

    Every cell has ``timeout`` seconds (default :func:`cell_timeout`), and the kernel is
    watched for a stall meanwhile (:mod:`course_lib.kernelwatch`: a request unread, a
    reply lost, or busy without computing). When a cell times out, the kernel stalls
    (what it was doing is said on stderr) or dies, the whole notebook runs again from a
    fresh copy in a fresh kernel, up to ``retries`` times, each retry said on stderr;
    the last failure is raised (``nbclient``'s ``CellTimeoutError``, of which
    ``KernelStalled`` is one, or ``DeadKernelError``). An error raised by a cell is not
    retried. Returns the executed copy; ``nb`` is not changed.
    """
    from nbclient.exceptions import CellTimeoutError, DeadKernelError

    options = {"record_timing": False, "store_widget_state": True} | client_options
    # (store_widget_state=False trips an nbclient bug with Output widgets)
    limit = cell_timeout() if timeout is None else timeout
    for attempt in range(retries + 1):
        run = copy.deepcopy(nb)
        client = _client_class()(
            run,
            timeout=limit,
            kernel_name="python3",
            resources={"metadata": {"path": str(cwd)}},
            **options,
        )
        try:
            client.execute()
        except (CellTimeoutError, DeadKernelError, RuntimeError) as exc:
            if attempt == retries or not _retryable(exc):
                raise
            lines = str(exc).strip().splitlines() or [""]
            seen = "".join(f"    {ln}\n" for ln in lines[1:]) if _stalled(exc) else ""
            if _stalled(exc):  # kept: a passing test's stderr is not shown
                _record_stall(name, str(exc))
            print(
                f"{name}: {type(exc).__name__}: {lines[0]} - executing it again in a fresh "
                f"kernel (retry {attempt + 1} of {retries})\n{seen}",
                file=sys.stderr,
                end="",
                flush=True,
            )
            continue
        return run
    raise AssertionError("unreachable")


_WOKEN = (
    "its reply waited unseen in the client's shell socket until the watch woke the "
    "socket's poll (course_lib.kernelwatch.wake)"
)


def _record_stall(name: str, what: str) -> None:
    """Append a stall and what the kernel was doing to :data:`STALL_LOG` (the evidence
    of the stall's cause, from every run that met one)."""
    with contextlib.suppress(OSError):
        STALL_LOG.parent.mkdir(parents=True, exist_ok=True)
        stamp = datetime.datetime.now(datetime.UTC).strftime("%Y-%m-%d %H:%M:%S UTC")
        with STALL_LOG.open("a", encoding="utf-8") as fh:
            fh.write(f"=== {stamp} {name} (pid {os.getpid()})\n{what.rstrip()}\n")


def _retryable(exc: BaseException) -> bool:
    """A timeout, a stall or a dead kernel; or a kernel that never came up (jupyter_client's
    ``wait_for_ready`` raises a plain RuntimeError: "Kernel died before replying to
    kernel_info", "Kernel didn't respond"), which is the machine's, not the notebook's."""
    if type(exc) is not RuntimeError:  # CellTimeoutError, DeadKernelError (a subclass)
        return True
    return str(exc).startswith(("Kernel died before replying", "Kernel didn't respond"))


def _stalled(exc: BaseException) -> bool:
    """A stall found by the watch (its message goes on with what the kernel was doing)."""
    return type(exc).__name__ == "KernelStalled"


def normalise(nb: nbformat.NotebookNode) -> nbformat.NotebookNode:
    """Fixed metadata, no timings, no widget views (their model ids are random)."""
    nb.metadata = nbformat.from_dict({"kernelspec": KERNELSPEC, "language_info": LANGUAGE_INFO})
    for i, cell in enumerate(nb.cells):
        cell.id = f"cell-{i:03d}"
        cell.metadata.pop("execution", None)
        cell.metadata.pop("collapsed", None)
        cell.metadata.pop("scrolled", None)
        if cell.cell_type == "code":
            kept: list = []
            for out in cell.outputs:
                data = out.get("data", {})
                if WIDGET_MIME in data:
                    continue
                out.get("metadata", {}).pop("execution", None)
                # merge consecutive chunks of one stream (how they are split varies by run)
                if (
                    out.get("output_type") == "stream"
                    and kept
                    and kept[-1].get("output_type") == "stream"
                    and kept[-1].get("name") == out.get("name")
                ):
                    kept[-1]["text"] = "".join(kept[-1]["text"]) + "".join(out["text"])
                    continue
                kept.append(out)
            cell.outputs = kept
    nb.nbformat, nb.nbformat_minor = 4, 5
    return nb


def text(nb: nbformat.NotebookNode) -> str:
    """The file text of ``nb`` as the tools write it (``make regen``, the editions)."""
    return json.dumps(nb, indent=1, ensure_ascii=False, sort_keys=True) + "\n"


def write(nb: nbformat.NotebookNode, path: Path) -> None:
    path.write_text(text(nb), encoding="utf-8")
