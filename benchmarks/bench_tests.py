"""``make test`` against ``make regen`` on a fresh clone (issue 28): wall and CPU seconds.

``python -m benchmarks tests`` clones the repository's HEAD into a temporary folder (no
``build/``, so no execution is reused), runs ``make regen`` there, reports what it
changed (``git diff --stat``: empty when the stored outputs are what the tools make),
then runs ``make test`` there, and prints both commands' wall and CPU time and the
ratio, the target being ``make test`` <= 4 x ``make regen`` and 5 minutes idle. CPU time
is the figure a loaded machine blurs least. Two CPU figures: ``cpu_s``, the user +
system time of the processes that were waited for (``getrusage``, what ``time`` prints),
and ``task_clock_s``, ``perf stat -e task-clock`` over the command (when ``perf`` runs
here), which counts every process it started, waited for or not: a grading kernel
killed with its sandbox and the graders of a fork server are never reaped by the
command's processes, so ``getrusage`` misses them (a run of
``tests/tooling/test_grading_trusted.py``: 6.4 s by ``getrusage``, 60.8 s of task-clock).
The ratio is taken on ``task_clock_s`` when both commands have it. The clone uses this
checkout's venv (and its MathJax install); nothing in this checkout is changed. The figures go to
``build/bench/tests.json`` too. This runs the whole test suite: minutes of CPU.

``python -m benchmarks.bench_tests --workers 2,3`` runs ``make test`` once per worker
count (``TEST_WORKERS``), each on a fresh clone of its own, after the one ``make regen``:
whether a third worker on two cores shortens the wall time by filling the waits on
kernels, browsers and locks, or only adds its collection and fixtures (issue 28). Only an
idle machine answers that: on a shared one, more workers take more of the others' CPU.
Each count's figures are in ``tests_by_workers``; the ratio is the first count's.

``python -m benchmarks.bench_tests FILE ...`` times test files instead, one at a time in
this checkout, each as ``make test`` runs it but on one process (``-p no:xdist -m "not
slow"``): wall and CPU seconds with the load average before and after, in
``build/bench/test_files.json``; the figures to compare before and after a change to a
test file, on a machine shared with others.
"""

from __future__ import annotations

import json
import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
RATIO_TARGET = 4.0
IDLE_TARGET = 300.0  # s, make test on an idle two-core machine


def perf_works() -> bool:
    """Whether ``perf stat -e task-clock`` can count a command here (installed, allowed)."""
    try:
        r = subprocess.run(
            ["perf", "stat", "-x,", "-e", "task-clock", "true"], capture_output=True, check=False
        )
    except OSError:
        return False
    return r.returncode == 0 and b"task-clock" in r.stderr


def task_clock(csv_text: str) -> float | None:
    """The task-clock seconds in ``perf stat -x,`` output (its first field is msec)."""
    for line in csv_text.splitlines():
        fields = line.split(",")
        if len(fields) > 2 and fields[2] == "task-clock" and fields[1] == "msec":
            return float(fields[0]) / 1000
    return None


def timed(cmd: list[str], cwd: Path) -> dict:
    """Run ``cmd``; its exit code, wall seconds, CPU seconds of itself and every
    descendant it waited for (``cpu_s``) and, where perf runs, of every descendant
    (``task_clock_s``, see the module docstring)."""
    with tempfile.NamedTemporaryFile(suffix=".perf", delete=False) as fh:
        perf_out = Path(fh.name)
    use_perf = perf_works()
    run = ["perf", "stat", "-x,", "-e", "task-clock", "-o", str(perf_out), "--", *cmd]
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    rc = subprocess.run(run if use_perf else cmd, cwd=cwd, check=False).returncode
    wall = time.perf_counter() - t0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    clock = task_clock(perf_out.read_text()) if use_perf else None
    perf_out.unlink(missing_ok=True)
    row = {"cmd": " ".join(cmd), "rc": rc, "wall_s": round(wall, 1), "cpu_s": round(cpu, 1)}
    return row | {"task_clock_s": None if clock is None else round(clock, 1)}


def fresh_clone(tmp: Path) -> Path:
    clone = tmp / "clone"
    subprocess.run(["git", "clone", "-q", "--local", str(ROOT), str(clone)], check=True)
    modules = ROOT / "tools" / "mathjax" / "node_modules"
    if modules.exists():
        (clone / "tools" / "mathjax" / "node_modules").symlink_to(modules)
    return clone


def per_file(paths: list[str]) -> list[dict]:
    """Each test file's wall and CPU seconds, run alone (see the module docstring)."""
    python = str(ROOT / ".venv" / "bin" / "python")
    rows = []
    for path in paths:
        load_before = os.getloadavg()[0]
        cmd = [python, "-m", "pytest", "-q", "-p", "no:xdist", "-p", "no:cacheprovider"]
        row = timed([*cmd, "-m", "not slow", path], ROOT)
        row |= {"file": path, "load_before": load_before, "load_after": os.getloadavg()[0]}
        print(json.dumps(row), flush=True)
        rows.append(row)
    out = ROOT / "build" / "bench" / "test_files.json"
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(rows, indent=1) + "\n")
    return rows


def worker_counts(argv: list[str]) -> tuple[list[int], list[str]]:
    """``--workers 2,3`` (or ``--workers=2,3``) taken off ``argv``: the worker counts
    (default: the Makefile's, 2) and the rest of the arguments."""
    rest, counts = list(argv), [2]
    for i, a in enumerate(rest):
        if a == "--workers" or a.startswith("--workers="):
            value = a.partition("=")[2] if "=" in a else rest[i + 1]
            del rest[i : i + (1 if "=" in a else 2)]
            counts = [int(n) for n in value.split(",")]
            if not counts or min(counts) < 1:
                raise SystemExit(f"--workers: positive worker counts, not {value!r}")
            break
    return counts, rest


def main(argv: list[str] | None = None) -> None:
    counts, argv = worker_counts(argv or [])
    if argv:
        per_file(argv)
        return
    venv_bin = ROOT / ".venv" / "bin"
    make = ["make", "--no-print-directory", "STAMP=", f"BIN={venv_bin}"]
    by_workers = {}
    with tempfile.TemporaryDirectory(prefix="bench-tests-") as tmp:
        clone = fresh_clone(Path(tmp))
        print(f"fresh clone of HEAD in {clone}", flush=True)
        regen = timed([*make, "regen"], clone)
        diff = subprocess.run(
            ["git", "diff", "--stat"], cwd=clone, capture_output=True, text=True, check=False
        ).stdout.strip()
        print(f"make regen: {regen}; git diff after it: {diff or 'empty'}", flush=True)
        for n in counts:  # each on a clone of its own: no execution reused
            fresh = fresh_clone(Path(tmp) / f"workers-{n}")
            by_workers[n] = timed([*make, "test", f"TEST_WORKERS={n}"], fresh)
            print(f"make test TEST_WORKERS={n}: {by_workers[n]}", flush=True)
    test = by_workers[counts[0]]
    ratio_wall = test["wall_s"] / regen["wall_s"]
    which = "task_clock_s" if test["task_clock_s"] and regen["task_clock_s"] else "cpu_s"
    ratio_cpu = test[which] / regen[which] if regen[which] else float("nan")
    result = {
        "when": time.strftime("%Y-%m-%d %H:%M:%S UTC", time.gmtime()),
        "load_average_1min": os.getloadavg()[0],
        "cpus": os.cpu_count(),
        "python": sys.version.split()[0],
        "regen": regen,
        "regen_diff": diff,
        "test": test,
        "tests_by_workers": {str(n): row for n, row in by_workers.items()},
        "ratio_wall": round(ratio_wall, 2),
        "ratio_cpu": round(ratio_cpu, 2),
        "ratio_cpu_of": which,
    }
    out = ROOT / "build" / "bench" / "tests.json"
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(result, indent=1) + "\n")
    print(json.dumps(result, indent=1))
    verdict = "met" if ratio_cpu <= RATIO_TARGET else "NOT MET"
    print(f"make test / make regen: {ratio_cpu:.2f} x in CPU, {ratio_wall:.2f} x in wall time "
          f"(target <= {RATIO_TARGET:g} x: {verdict}); make test took {test['wall_s']:.0f} s "
          f"wall and {test[which]:.0f} s CPU, {which} "
          f"(idle target {IDLE_TARGET:g} s wall)")  # fmt: skip


if __name__ == "__main__":
    main(sys.argv[1:])
