"""A pytest plugin that writes a per-worker timeline of a test run
(``PYTEST_ADDOPTS="-p tests.timeline" make test``): one JSON line per test phase (setup,
call, teardown) in ``build/timeline/<worker>.jsonl``, with its wall-clock start and end,
whether it raised, its xdist group (``tests/conftest.py``), the process id and the CPU
seconds the phase cost:

* ``cpu_self``, ``cpu_children``: the worker's own and its reaped children's (``os.times``:
  an nbgrader command, a kernel the worker started and waited for);
* ``cpu_below``: every process still alive below the worker, its own CPU and its reaped
  children's (``/proc/<pid>/stat``: utime, stime, cutime, cstime), read when a group
  ends (on its last teardown, the line that carries it; 0 on every other line) and
  before the first test (one scan: 5 ms of CPU with 130 processes on the machine; what
  runs below the worker between two groups counts for the next). This is the CPU of
  work whose processes a descendant reaps, not the worker: grading's graders fork from
  a ``multiprocessing`` fork server, a child of the worker that lives to its end and
  collects them, and their kernels (the sandbox's, below bwrap) are theirs; chromium is
  below Playwright's driver; ``os.times`` never sees any of it. The sum is conserved as
  processes end: a descendant's time passes to its reaper's cutime (the worker's
  ``cpu_children`` when the worker reaps it). What is lost: a descendant orphaned (its
  parent ended first, so init reaps it) takes the time it had at the group's start out
  of the count, and its later time is counted by no one.

A group's CPU is the sum of the three over its lines. ``python -m benchmarks.timeline``
summarises the files: what each worker ran when, its wall time against its CPU time (a
phase with much wall and little CPU waits: on a lock, a kernel, a browser, or the
machine's other work), and the idle spans between tests; ``--groups`` sums each xdist
group.

A pytest that a test starts (test_mutation.py's) inherits the plugin and the worker's
name; its lines carry its own process id, which the summary leaves out.
"""

from __future__ import annotations

import json
import os
import time
from pathlib import Path

import pytest

FOLDER = Path(__file__).resolve().parents[1] / "build" / "timeline"
PROC = Path("/proc")
TICK = os.sysconf("SC_CLK_TCK") if hasattr(os, "sysconf") else 100


def group_of(item: pytest.Item) -> str:
    """The test's xdist group (as tests/conftest.py's ``group_of``: its marks, or its file)."""
    marks = [
        m.args[0] if m.args else m.kwargs.get("name") for m in item.iter_markers("xdist_group")
    ]
    return "_".join(sorted(str(m) for m in marks)) if marks else item.nodeid.split("::")[0]


def _cpu() -> tuple[float, float]:
    t = os.times()
    return t.user + t.system, t.children_user + t.children_system


def _stat(pid: str) -> tuple[int, float] | None:
    """A process's parent and its CPU seconds, its own and its reaped children's."""
    try:
        raw = (PROC / pid / "stat").read_bytes()
    except OSError:  # it ended meanwhile
        return None
    fields = raw[raw.rindex(b")") + 2 :].split()  # after the command name, which may hold ")"
    # fields[0] is field 3 of proc(5): state; ppid is 4, utime..cstime are 14 to 17
    return int(fields[1]), sum(int(x) for x in fields[11:15]) / TICK


def cpu_below(root: int | None = None) -> float:
    """CPU seconds of every live process below ``root`` (default: this one), each one's
    own and its reaped children's, by one scan of ``/proc`` (0 where there is none)."""
    root = os.getpid() if root is None else root
    parent, cpu = {}, {}
    try:
        pids = [p.name for p in PROC.iterdir() if p.name.isdigit()]
    except OSError:
        return 0.0
    for pid in pids:
        st = _stat(pid)
        if st is not None:
            parent[int(pid)], cpu[int(pid)] = st
    children: dict[int, list[int]] = {}
    for pid, ppid in parent.items():
        children.setdefault(ppid, []).append(pid)
    total, todo = 0.0, list(children.get(root, []))
    while todo:
        pid = todo.pop()
        total += cpu[pid]
        todo += children.get(pid, [])
    return total


_ENDED = "(a group ended)"  # _below's group between two groups
_below: dict = {"at": 0.0, "group": None}
_STARTED = time.time()  # about the process's start (the plugin loads before collection)
COLLECTION = "(collection)"


def _write(line: dict) -> None:
    FOLDER.mkdir(parents=True, exist_ok=True)
    worker = os.environ.get("PYTEST_XDIST_WORKER", "main")
    with open(FOLDER / f"{worker}.jsonl", "a", encoding="utf-8") as out:
        out.write(json.dumps(line) + "\n")


def _record(
    item: pytest.Item,
    phase: str,
    t0: float,
    c0: tuple[float, float],
    raised: bool,
    below: float = 0.0,
) -> None:
    t1, c1 = time.time(), _cpu()
    _write(
        {
            "test": item.nodeid,
            "group": group_of(item),
            "phase": phase,
            "pid": os.getpid(),
            "start": t0,
            "end": t1,
            "cpu_self": c1[0] - c0[0],
            "cpu_children": c1[1] - c0[1],
            "cpu_below": below,
            "raised": raised,
        }
    )


def pytest_collection_finish(session):
    """One line for the process's start and collection (each xdist worker collects every
    test itself): the CPU it cost so far, in the group ``(collection)``."""
    own, children = _cpu()
    _write(
        {
            "test": COLLECTION,
            "group": COLLECTION,
            "phase": "collect",
            "pid": os.getpid(),
            "start": _STARTED,
            "end": time.time(),
            "cpu_self": own,
            "cpu_children": children,
            "cpu_below": cpu_below(),
            "raised": False,
        }
    )


@pytest.hookimpl(hookwrapper=True)
def pytest_runtest_setup(item):
    if group_of(item) != _below["group"]:  # a group starts: what is below now is not its
        if _below["group"] != _ENDED:  # else read as the last group ended (5 ms a scan)
            _below["at"] = cpu_below()
        _below["group"] = group_of(item)
    t0, c0 = time.time(), _cpu()
    outcome = yield
    _record(item, "setup", t0, c0, outcome.excinfo is not None)


@pytest.hookimpl(hookwrapper=True)
def pytest_runtest_call(item):
    t0, c0 = time.time(), _cpu()
    outcome = yield
    _record(item, "call", t0, c0, outcome.excinfo is not None)


@pytest.hookimpl(hookwrapper=True)
def pytest_runtest_teardown(item, nextitem):
    t0, c0 = time.time(), _cpu()
    outcome = yield
    below = 0.0
    if nextitem is None or group_of(nextitem) != group_of(item):  # the group ends
        now = cpu_below()
        below, _below["at"], _below["group"] = now - _below["at"], now, _ENDED
    _record(item, "teardown", t0, c0, outcome.excinfo is not None, below)
