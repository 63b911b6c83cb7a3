"""One grading run of the fixture course shared by several test modules (issue 28).

A grading run costs a fixed 5 to 10 s of CPU besides its submissions' kernels (the
runner, the grading processes, the export: README, "How long make test takes"), so the
modules whose submissions can be graded together submit into one copy of the fixture's
release and grade it in one ``autograde`` run, then each test asserts on that run's
outcomes. A module takes part by registering a function that submits its cases
(:func:`register`); the session fixture ``shared_run`` (tests/tooling/conftest.py)
calls every registered function, grades once and hands each module what its function
returned. The modules share the xdist group ``GROUP`` (one worker builds the run);
running one of them alone grades its own cases only.

Taking part: ``test_grading_cases.py`` (hostile and careless files) and
``test_grading_trusted.py`` (the trusted grader's tricks). Both grade at a cell limit of
``TIMEOUT`` s (the trusted cases' limit; the cases' limit was 8 s, and none of their
cells computes for long). Not taking part, each for a reason said in the module:
``test_grading.py``'s fixture run (its endless loop spends the whole cell limit, 8 s:
at 20 s it would cost 12 s of CPU more than a run saves; and its incremental and forced
regrades change the course), ``test_grading_crash.py`` (each test kills a run of its
own), the hostile modules (``red33``'s files).
"""

from __future__ import annotations

import os
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any
from unittest import mock

from tools.course import autograde, sandbox, submissions

A = "00_fixture"
GROUP = "grading-shared"
TIMEOUT = 20  # s, one cell at grading
HAVE_BWRAP = sandbox.available() is not None

#: name -> function(course, env) submitting a module's cases, returning what its tests need
SUBMITTERS: dict[str, Callable[[Path, dict[str, str]], Any]] = {}


def register(name: str):
    """Decorator: ``fn(course, env)`` submits module ``name``'s cases into the shared
    course (the ``full`` submission, the perfect one, is there already) and returns
    the module's state."""

    def deco(fn):
        SUBMITTERS[name] = fn
        return fn

    return deco


@dataclass
class SharedRun:
    """The graded course (read it; a test that writes makes a copy), its environment,
    every submission's outcome (all modules'), and each module's state."""

    course: Path
    env: dict[str, str]
    out: dict[str, Any] = field(default_factory=dict)
    state: dict[str, Any] = field(default_factory=dict)

    def grade(self) -> dict[str, Any]:
        """One more ``autograde`` run over the course (grades only what is new)."""
        with mock.patch.dict(os.environ, self.env):
            out = autograde.autograde(self.course, jobs=2, sandboxed=HAVE_BWRAP)
        return {o.student: o for o in out}


def build(course: Path, env: dict[str, str]) -> SharedRun:
    """Submit every registered module's cases into ``course`` (a copy of the fixture's
    release), grade them in one run."""
    run = SharedRun(course, env)
    submissions.submit(course, "full", A, submissions.solved(course, A))
    for name, fn in SUBMITTERS.items():
        before = _submitted(course)
        run.state[name] = fn(course, env)
        after = _submitted(course)
        rewritten = sorted(p for p in before if after.get(p) != before[p])
        assert not rewritten, f"{name} rewrote submissions of another module: {rewritten}"
    run.out = run.grade()
    return run


def _submitted(course: Path) -> dict[str, tuple[int, int, int]]:
    """Every entry under ``submitted/`` (links not followed): its mode, size and
    modification time, so that a module submitting under another's student name is
    caught."""
    top = course / "submitted"
    found = {}
    for folder, subfolders, names in os.walk(top):
        for n in subfolders + names:
            st = os.lstat(os.path.join(folder, n))
            found[os.path.relpath(os.path.join(folder, n), top)] = (
                st.st_mode,
                st.st_size,
                st.st_mtime_ns,
            )
    return found
