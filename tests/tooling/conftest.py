"""One release of the fixture course (``tests/fixtures/course/``) for every grading test.

``make release`` of the fixture (``nbgrader generate_assignment``, the matplotlib font
cache of the sandbox, the trusted key) is the same for every grading test file, so it is
built once and each test gets a copy of it (:meth:`FixtureRelease.copied`), a cheap
``shutil.copytree``: a course folder names no path (course_lib/grader/config.py), so a
copy is a course of its own. The release is kept in ``build/test-fixture-release/``
under a key made of everything it depends on (the fixture, ``tools/course``, this file
and what a notebook execution depends on, :func:`tools.executed.environment_digest`);
test workers share it (a file lock: the second waits for the first one's build), and
``NOTEBOOK_CACHE=0`` builds it afresh in every session. The release itself is still
tested: its status is asserted here, and ``test_grading.py`` releases the fixture again
over a graded copy and one real notebook from scratch.
"""

from __future__ import annotations

import contextlib
import fcntl
import hashlib
import os
import shutil
import tempfile
import time
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from unittest import mock

import pytest

from tools.course import key, release
from tools.executed import environment_digest, reuse
from tools.nbtools import ROOT

FIXTURE = ROOT / "tests" / "fixtures" / "course"
FIXTURE_NB = FIXTURE / "00_fixture.ipynb"
PLAIN = FIXTURE / "answers.toml"
POINTS = FIXTURE / "points.toml"
STEM = "00_fixture"
CACHE = ROOT / "build" / "test-fixture-release"
# what the release depends on besides environment_digest's course_lib, data and locks
SOURCES = (FIXTURE, ROOT / "tools" / "course", Path(__file__))
# an older release is removed once it is this old (s): a session still running on it, as
# when a test file is run while another is, keeps it
STALE_SECONDS = 6 * 3600


@dataclass(frozen=True)
class FixtureRelease:
    """A built fixture course (read only: tests work on copies) and its student key."""

    course: Path
    student_key: Path

    def env(self, timeout: int = 8) -> dict[str, str]:
        """The grading environment of the fixture: its plain and student keys, and the
        time limit of one cell (s)."""
        return {
            "COURSE_CELL_TIMEOUT": str(timeout),
            "COURSE_LIB_ANSWERS": str(PLAIN),
            "COURSE_LIB_KEY": str(self.student_key),
        }

    def copy_into(self, folder: Path) -> Path:
        """A course of its own, ``folder/course``, copied from the release."""
        shutil.copytree(self.course, folder / "course", symlinks=True)
        return folder / "course"

    @contextlib.contextmanager
    def copied(self, label: str) -> Iterator[Path]:
        """A copy of the release (:meth:`copy_into`) for the block, in a new folder of
        ``build/`` (not under /tmp: the sandbox has a private /tmp, where a write would
        "succeed"; and pytest's shared basetemp is pruned by concurrent sessions),
        removed after it."""
        (ROOT / "build").mkdir(exist_ok=True)
        safe = "".join(ch if ch.isalnum() or ch in "-_" else "-" for ch in label)[:40]
        tmp = Path(tempfile.mkdtemp(prefix=f"test-course-{safe}-", dir=ROOT / "build"))
        try:
            yield self.copy_into(tmp)
        finally:
            shutil.rmtree(tmp, ignore_errors=True)


def _digest() -> str:
    h = hashlib.sha256(environment_digest().encode())
    for top in SOURCES:
        files = [top] if top.is_file() else sorted(p for p in top.rglob("*") if p.is_file())
        for f in files:
            if "__pycache__" not in f.parts:
                h.update(str(f.relative_to(ROOT)).encode() + b"\0" + f.read_bytes() + b"\0")
    return h.hexdigest()[:20]


def _build(target: Path) -> None:
    """Release the fixture into ``target`` (built beside it, then renamed: whole or absent)."""
    work = Path(tempfile.mkdtemp(prefix=".build-", dir=target.parent))
    try:
        student_key = work / "answers_check.json"
        student_key.write_text(key.render(PLAIN, [FIXTURE_NB]))
        env = FixtureRelease(work / "course", student_key).env()
        with mock.patch.dict(os.environ, env):
            status = release.release(work / "course", [FIXTURE_NB], 10, POINTS)
        assert status == {STEM: "ok"}, status
        work.rename(target)
    finally:
        shutil.rmtree(work, ignore_errors=True)


@pytest.fixture(scope="session")
def fixture_release():
    """The fixture course released once (per content; per session with NOTEBOOK_CACHE=0)."""
    CACHE.mkdir(parents=True, exist_ok=True)
    if not reuse():
        target = Path(tempfile.mkdtemp(prefix="session-", dir=CACHE)) / "release"
        try:
            _build(target)
            yield FixtureRelease(target / "course", target / "answers_check.json")
        finally:
            shutil.rmtree(target.parent, ignore_errors=True)
        return
    name = _digest()
    target = CACHE / name
    with open(CACHE / "lock", "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)  # the other worker may be building it
        if not target.exists():
            for old in CACHE.iterdir():  # releases of older sources, not in use by now
                if old.is_dir() and time.time() - old.stat().st_mtime > STALE_SECONDS:
                    shutil.rmtree(old, ignore_errors=True)
            _build(target)
    # the student key the release was built with: where the tests point COURSE_LIB_KEY
    yield FixtureRelease(target / "course", target / "answers_check.json")


@pytest.fixture(scope="session")
def shared_run(fixture_release):
    """One grading run of a copy of the fixture's release for the cases of every module
    registered in ``shared_grading`` (test_grading_cases.py, test_grading_trusted.py; one
    xdist group): :func:`shared_grading.build`. Kept for the session, not between
    sessions: the run's hostile files (a FIFO, hard and absolute links) do not survive a
    copy, and a cached run would make the checks made after grading (no process of a
    kernel outlives it, no instructor file changed) vacuous."""
    import shared_grading  # tests/tooling/ is on sys.path (pytest's rootdir insertion)

    with fixture_release.copied("shared") as course:
        yield shared_grading.build(course, fixture_release.env(timeout=shared_grading.TIMEOUT))


@pytest.hookimpl(tryfirst=True)  # before -m deselects
def pytest_collection_modifyitems(config, items):
    """``slow_on_notebooks``: ``slow`` where the test runs on a real notebook's course
    (test_grading.py's ``graded`` fixture on a notebook), not on the fixture's."""
    for item in items:
        if item.get_closest_marker("slow_on_notebooks") is None:
            continue
        param = getattr(item, "callspec", None) and item.callspec.params.get("graded")
        if param is not None and param != STEM:
            item.add_marker(pytest.mark.slow)
