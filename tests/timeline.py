"""A pytest plugin that writes a per-worker timeline of a test run
(``PYTEST_ADDOPTS="-p tests.timeline" make test``): one JSON line per test phase (setup,
call, teardown) in ``build/timeline/<worker>.jsonl``, with its wall-clock start and end,
whether it raised, its xdist group (``tests/conftest.py``), the process id and the CPU
seconds the phase cost the worker: its own and its reaped children's (grading workers,
nbgrader commands, kernels that exited; not a process killed with its sandbox, whose time
no parent collects). ``python -m benchmarks.timeline`` summarises the files: what each
worker ran when, its wall time against its CPU time (a phase with much wall and little
CPU waits: on a lock, a kernel, a browser, or the machine's other work), and the idle
spans between tests; ``--groups`` sums each xdist group.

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


def group_of(item: pytest.Item) -> str:
    """The test's xdist group (as tests/conftest.py's ``group_of``: its marks, or its file)."""
    marks = [
        m.args[0] if m.args else m.kwargs.get("name") for m in item.iter_markers("xdist_group")
    ]
    return "_".join(sorted(str(m) for m in marks)) if marks else item.nodeid.split("::")[0]


def _cpu() -> tuple[float, float]:
    t = os.times()
    return t.user + t.system, t.children_user + t.children_system


def _record(
    item: pytest.Item, phase: str, t0: float, c0: tuple[float, float], raised: bool
) -> None:
    t1, c1 = time.time(), _cpu()
    worker = os.environ.get("PYTEST_XDIST_WORKER", "main")
    FOLDER.mkdir(parents=True, exist_ok=True)
    line = {
        "test": item.nodeid,
        "group": group_of(item),
        "phase": phase,
        "pid": os.getpid(),
        "start": t0,
        "end": t1,
        "cpu_self": c1[0] - c0[0],
        "cpu_children": c1[1] - c0[1],
        "raised": raised,
    }
    with open(FOLDER / f"{worker}.jsonl", "a", encoding="utf-8") as out:
        out.write(json.dumps(line) + "\n")


@pytest.hookimpl(hookwrapper=True)
def pytest_runtest_setup(item):
    t0, c0 = time.time(), _cpu()
    outcome = yield
    _record(item, "setup", t0, c0, outcome.excinfo is not None)


@pytest.hookimpl(hookwrapper=True)
def pytest_runtest_call(item):
    t0, c0 = time.time(), _cpu()
    outcome = yield
    _record(item, "call", t0, c0, outcome.excinfo is not None)


@pytest.hookimpl(hookwrapper=True)
def pytest_runtest_teardown(item):
    t0, c0 = time.time(), _cpu()
    outcome = yield
    _record(item, "teardown", t0, c0, outcome.excinfo is not None)
