"""Autograding speed. Run: ``python -m benchmarks grading`` (not a test).

1. One submission: its whole pipeline (staging, nbgrader autograde in the sandboxed
   kernel, feedback, marker) against the notebook's own run time t_run (nbclient, same
   kernel code, measured in the same benchmark run).
2. N submissions of 05 on all cores (``autograde``, one grader process per core):
   target (issue 20) at most 1.25 x the floor N x t_run / cores.
3. Nothing new: the run again (target < 5 s); then one new submission among the N
   graded ones: it should cost about one submission's pipeline (item 1).

``BENCH_GRADING_NOTEBOOK`` (default ``05_ship_steering``) and ``BENCH_GRADING_N``
(default 100) change the notebook and the count. While the notebook does not follow
the exercise conventions yet, the tests' fixture notebook is measured instead and the
output says so (its run is short, so the ratio there is mostly kernel start-up).
"""

from __future__ import annotations

import os
import shutil
import tempfile
import time
from pathlib import Path
from unittest import mock

import nbformat

from tools.course import autograde, key, release, sandbox, submissions
from tools.nbtools import ROOT

from .timing import report

FIXTURE = ROOT / "tests" / "fixtures" / "course"


def _own_run(path: Path, env: dict[str, str]) -> float:
    from nbclient import NotebookClient

    nb = nbformat.read(path, as_version=4)
    with mock.patch.dict(os.environ, env):
        t0 = time.perf_counter()
        NotebookClient(nb, timeout=900, kernel_name="python3",
                       resources={"metadata": {"path": str(path.parent)}}).execute()  # fmt: skip
        return time.perf_counter() - t0


def main() -> None:
    stem = os.environ.get("BENCH_GRADING_NOTEBOOK", "05_ship_steering")
    n = int(os.environ.get("BENCH_GRADING_N", "100"))
    tmp = Path(tempfile.mkdtemp(prefix="bench-grading-", dir=ROOT / "build"))
    try:
        course = tmp / "course"
        env: dict[str, str] = {}
        path = ROOT / "notebooks" / f"{stem}.ipynb"
        points = release.POINTS
        status = release.release(course, [path], 300, points)
        if status.get(stem) != "ok":
            print(f"{stem} does not release yet ({status.get(stem, '')[:120]}...):")
            print("measuring the tests' fixture notebook instead")
            stem, path, points = "00_fixture", FIXTURE / "00_fixture.ipynb", FIXTURE / "points.toml"
            student_key = tmp / "answers_check.json"
            student_key.write_text(key.render(FIXTURE / "answers.toml", [path]))
            env = {"COURSE_LIB_ANSWERS": str(FIXTURE / "answers.toml"),
                   "COURSE_LIB_KEY": str(student_key)}  # fmt: skip
            with mock.patch.dict(os.environ, env):
                release.release(course, [path], 300, points)
        sandboxed = sandbox.available() is not None
        own = _own_run(path, env)
        report(f"{stem}: the notebook's own run (nbclient)", own)
        full = submissions.solved(course, stem)
        submissions.submit(course, "s000", stem, full)
        with mock.patch.dict(os.environ, env):
            (one,) = autograde.autograde(course, jobs=1, force=True, sandboxed=sandboxed)
        report(f"{stem}: autograde one submission (sandbox: {sandboxed})", one.seconds)
        print(f"  ratio {one.seconds / own:.2f} x the notebook's own run (target <= 1.5)")
        for i in range(1, n):
            submissions.submit(course, f"s{i:03d}", stem, full)
        cores = os.cpu_count() or 1
        with mock.patch.dict(os.environ, env):
            t0 = time.perf_counter()
            out = autograde.autograde(course, force=True, sandboxed=sandboxed)
            total = time.perf_counter() - t0
        assert all(o.score == o.max_score for o in out), "a benchmark submission lost points"
        floor = n * own / cores
        report(f"{stem}: {n} submissions on {cores} cores (feedback, export included)", total,
               target=1.25 * floor)  # fmt: skip
        print(f"  {total / floor:.2f} x the floor N t_run / cores = {floor:.1f} s (target 1.25)")
        with mock.patch.dict(os.environ, env):
            t0 = time.perf_counter()
            autograde.autograde(course, sandboxed=sandboxed)
            report(f"{stem}: nothing new among {n}", time.perf_counter() - t0, target=5.0)
            submissions.submit(course, "s_new", stem, full)
            t0 = time.perf_counter()
            autograde.autograde(course, sandboxed=sandboxed)
            report(f"{stem}: one new among {n}", time.perf_counter() - t0)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


if __name__ == "__main__":
    main()
