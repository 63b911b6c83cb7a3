"""Autograding speed. Run: ``python -m benchmarks grading [--n N]`` (not a test).

1. t_run: the instructor notebook's own run (nbconvert's ExecutePreprocessor, once, in
   this benchmark run, on this machine's load).
2. N submissions of 05 (perfect copies, every tenth with one wrong answer) graded on
   all cores by ``make autograde``'s code (one grader process per core): the wall time
   against the floor N x t_run / cores, target (issue 20) at most 1.25 x the floor.
3. Nothing new: ``python -m tools.course autograde`` again, as ``make autograde`` runs
   it (target < 5 s; it must change no file: hashes compared); then one new submission
   among the N graded ones: it should cost about one submission's grading.

Each of 1 and 2 is also given in CPU seconds (this process and every descendant: the
graders, their sandboxed kernels, the fork server;
:class:`benchmarks.timing.ProcessTreeCPU`): on a shared machine the wall ratio means
little, CPU / (N x t_run CPU) is the figure to compare. t_run is measured again after
the grading and the mean of both taken (the load drifts in a long run: one t_run
measured 7.9 s of CPU, another 9.1 s, at load 5 to 8), and the grading's CPU is split
by kind of process (:func:`kind`): the kernels, whose work is the notebook's own run,
against t_run's kernel, and what grading adds per submission (graders, the sandbox's
launcher and bwrap, this runner).

``--n`` (or ``BENCH_GRADING_N``; default 100) sets N, ``BENCH_GRADING_NOTEBOOK`` (default
``05_ship_steering``) the notebook. The load average is printed before and after: the
ratio means little on a loaded machine. A notebook that does not release is replaced by
the tests' fixture notebook, and the output says so.
"""

from __future__ import annotations

import argparse
import hashlib
import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from unittest import mock

import nbformat

from tools.course import autograde, key, release, sandbox, submissions
from tools.nbtools import ROOT

from .timing import ProcessTreeCPU, report

FIXTURE = ROOT / "tests" / "fixtures" / "course"
WRONG_EVERY = 10  # one submission in ten has one wrong answer


def kind(cmdline: str, comm: str) -> str:
    """The kind of a process of the benchmark, for :meth:`ProcessTreeCPU.by_kind`: a
    notebook's kernel (sandboxed or not), the sandbox's launcher and bwrap, a grader
    (the fork server and its children), or this runner.

    >>> kind("python -c import resource ... ipykernel_launcher -f k.json", "python")
    'kernel'
    >>> kind("python -B -c from multiprocessing.forkserver import main", "python")
    'grader'
    """
    if "ipykernel_launcher" in cmdline:
        return "kernel"
    if comm == "bwrap" or "course_lib.grader.sandbox" in cmdline:
        return "sandbox"
    if "multiprocessing" in cmdline:
        return "grader"
    return "runner"


def _own_run(path: Path, env: dict[str, str]) -> tuple[float, float, float]:
    """Wall time, CPU seconds (this process and the kernel) and the kernel's CPU
    seconds of one run of the notebook (t_run), in its own folder."""
    from nbconvert.preprocessors import ExecutePreprocessor

    nb = nbformat.read(path, as_version=4)
    with mock.patch.dict(os.environ, env), ProcessTreeCPU(include_self=True, kind=kind) as cpu:
        t0 = time.perf_counter()
        ExecutePreprocessor(timeout=900, kernel_name="python3").preprocess(
            nb, {"metadata": {"path": str(path.parent)}}
        )
        wall = time.perf_counter() - t0
    return wall, cpu.seconds, cpu.by_kind().get("kernel", 0.0)


def _written(course: Path) -> str:
    """One hash of every file a grading run writes."""
    h = hashlib.sha256()
    files = [course / "gradebook.db", course / "grades.csv", course / "autograde_report.csv"]
    for top in ("autograded", "feedback", ".grading/done"):
        files += sorted(p for p in (course / top).rglob("*") if p.is_file())
    for f in files:
        h.update(str(f.relative_to(course)).encode() + b"\0" + f.read_bytes())
    return h.hexdigest()


def _cli(course: Path, env: dict[str, str], sandboxed: bool) -> float:
    """Wall time of ``python -m tools.course autograde COURSE`` (``make autograde``)."""
    cmd = [sys.executable, "-m", "tools.course", "autograde", str(course)]
    cmd += [] if sandboxed else ["--no-sandbox"]
    t0 = time.perf_counter()
    subprocess.run(cmd, cwd=ROOT, env=release.env_for(course) | env, capture_output=True)
    return time.perf_counter() - t0


def _load() -> str:
    return "load average " + ", ".join(f"{x:.2f}" for x in os.getloadavg())


def _course(tmp: Path, stem: str) -> tuple[Path, str, dict[str, str]]:
    """The released course of ``stem`` (or of the fixture notebook), its stem, its env."""
    course = tmp / "course"
    path = ROOT / "notebooks" / f"{stem}.ipynb"
    status = release.release(course, [path], 300, release.POINTS)
    if status.get(stem) == "ok":
        return course, stem, {}
    print(f"{stem} does not release ({status.get(stem, '')[:120]}...):")
    print("measuring the tests' fixture notebook instead")
    stem, path = "00_fixture", FIXTURE / "00_fixture.ipynb"
    student_key = tmp / "answers_check.json"
    student_key.write_text(key.render(FIXTURE / "answers.toml", [path]))
    env = {"COURSE_LIB_ANSWERS": str(FIXTURE / "answers.toml"), "COURSE_LIB_KEY": str(student_key)}
    with mock.patch.dict(os.environ, env):
        release.release(course, [path], 300, FIXTURE / "points.toml")
    return course, stem, env


def _points(course: Path, stem: str) -> dict[str, float]:
    source = nbformat.read(submissions.paths(course, stem)[0], as_version=4)
    return {
        c.metadata.nbgrader["grade_id"]: c.metadata.nbgrader["points"]
        for c in source.cells
        if c.get("metadata", {}).get("nbgrader", {}).get("grade")
    }


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(prog="python -m benchmarks grading")
    ap.add_argument("--n", type=int, default=int(os.environ.get("BENCH_GRADING_N", "100")))
    a, _ = ap.parse_known_args(sys.argv[1:] if argv is None else argv)
    n = a.n
    stem = os.environ.get("BENCH_GRADING_NOTEBOOK", "05_ship_steering")
    (ROOT / "build").mkdir(exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix="bench-grading-", dir=ROOT / "build"))
    print(f"before: {_load()}, {os.cpu_count()} cores", flush=True)
    keep = False
    try:
        course, stem, env = _course(tmp, stem)
        path = ROOT / "notebooks" / f"{stem}.ipynb"
        path = path if path.exists() else FIXTURE / f"{stem}.ipynb"
        sandboxed = sandbox.available() is not None
        own, own_cpu, own_kernel = _own_run(path, env)
        report(f"{stem}: t_run, the notebook's own run (ExecutePreprocessor)", own)
        print(f"  t_run CPU {own_cpu:.2f} s (this process and its kernel; the kernel "
              f"{own_kernel:.2f} s)")  # fmt: skip
        full = submissions.solved(course, stem)
        wrong, wrong_test = submissions.one_wrong(course, stem)
        lost = _points(course, stem)[wrong_test]
        expected = {}
        for i in range(n):
            bad = i % WRONG_EVERY == WRONG_EVERY - 1
            submissions.submit(course, f"s{i:03d}", stem, wrong if bad else full)
            expected[f"s{i:03d}"] = lost if bad else 0.0
        cores = os.cpu_count() or 1
        with mock.patch.dict(os.environ, env), ProcessTreeCPU(include_self=True, kind=kind) as tree:
            t0 = time.perf_counter()
            out = autograde.autograde(course, sandboxed=sandboxed)
            total = time.perf_counter() - t0
        cpu, parts = tree.seconds, tree.by_kind()
        # the load drifts over a long run: t_run once more after it, the floor from both
        again, again_cpu, again_kernel = _own_run(path, env)
        print(f"  t_run again after grading: {again:.2f} s, CPU {again_cpu:.2f} s (kernel "
              f"{again_kernel:.2f} s)")  # fmt: skip
        own, own_cpu = (own + again) / 2, (own_cpu + again_cpu) / 2
        own_kernel = (own_kernel + again_kernel) / 2
        got = {o.student: (o.max_score or 0) - (o.score or 0) for o in out}
        if got != expected:
            keep = True  # the course folder stays for a look: it is the evidence
            for o in out:
                if got[o.student] != expected.get(o.student):
                    print(
                        f"  MISSCORED {o.student}: lost {got[o.student]:g} points, expected "
                        f"{expected.get(o.student)}; {o.seconds:.1f} s; faults: {o.faults}"
                    )
            raise SystemExit(f"a benchmark submission scored other than expected; kept {tmp}")
        floor = n * own / cores
        report(f"{stem}: {n} submissions on {cores} cores (feedback, export included)", total,
               target=1.25 * floor)  # fmt: skip
        print(f"  {total / floor:.2f} x the floor N t_run / cores = {floor:.1f} s (target 1.25)")
        # on a shared, loaded machine only CPU means something: CPU / (N x t_run CPU)
        print(f"  CPU {cpu:.1f} s = {cpu / (n * own_cpu):.2f} x N x t_run CPU "
              f"({n} x {own_cpu:.2f} s, the mean of both runs; graders, kernels, fork "
              "server, this runner)")  # fmt: skip
        # where it went: the kernels (the notebook's own work) against t_run's kernel,
        # and what grading adds (graders, sandbox launchers, this runner) per submission
        ranked = sorted(parts.items(), key=lambda kv: -kv[1])
        kinds = ", ".join(f"{k} {v / n:.2f} s" for k, v in ranked)
        client = own_cpu - own_kernel
        print(f"  by kind, per submission: {kinds}; t_run's kernel {own_kernel:.2f} s, its "
              f"client {client:.2f} s")  # fmt: skip
        before = _written(course)
        report(f"{stem}: make autograde, nothing new among {n}", _cli(course, env, sandboxed),
               target=5.0)  # fmt: skip
        print(f"  files written unchanged: {_written(course) == before}")
        submissions.submit(course, "s_new", stem, full)
        t_new = _cli(course, env, sandboxed)
        report(f"{stem}: make autograde, one new among {n}", t_new)
        print(f"  {t_new / own:.2f} x t_run (one submission's grading: staging, kernel, feedback)")
    finally:
        print(f"after: {_load()}", flush=True)
        if not keep:
            shutil.rmtree(tmp, ignore_errors=True)


if __name__ == "__main__":
    main()
