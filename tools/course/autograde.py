"""``make autograde``: grade every submission, write feedback, export the grades.

For each ``COURSE_DIR/submitted/<student>/<assignment>/``:

1. the file ``<assignment>.ipynb`` must exist and be a notebook (``nbformat``):
   otherwise the submission scores 0 with that reason and nbgrader is not run on it;
2. ``nbgrader autograde <assignment> --student <student>`` (students are created in the
   gradebook as needed) runs it in the sandboxed kernel, with a time limit per cell;
   several submissions run in parallel (``--jobs``, default: the number of cores);
3. the outcome goes into ``COURSE_DIR/autograde_report.csv``: score, maximum and the
   faults found (cells that raised, cells that timed out, test cells edited or
   deleted by the student, which nbgrader restores from the source before grading);

then ``nbgrader generate_feedback`` (tests redacted, see :mod:`tools.course.feedback`)
and ``nbgrader export --to COURSE_DIR/grades.csv``. A submission already graded is
graded again only when its notebook changed (or with ``--force``), so re-running
changes nothing; nothing here deletes a grade.
"""

from __future__ import annotations

import argparse
import csv
import os
import sys
import tempfile
import time
from concurrent.futures import ProcessPoolExecutor
from concurrent.futures import TimeoutError as FutureTimeout
from dataclasses import dataclass, field
from pathlib import Path

import nbformat

from . import sandbox
from .release import course_dir, env_for, nbgrader


@dataclass
class Outcome:
    student: str
    assignment: str
    score: float | None = None
    max_score: float | None = None
    faults: list[str] = field(default_factory=list)
    seconds: float = 0.0

    def row(self) -> list[str]:
        fmt = lambda x: "" if x is None else f"{x:g}"
        return [
            self.student,
            self.assignment,
            fmt(self.score),
            fmt(self.max_score),
            "; ".join(self.faults),
            f"{self.seconds:.1f}",
        ]


def submissions(course: Path) -> list[tuple[str, str]]:
    root = course / "submitted"
    if not root.is_dir():
        return []
    return sorted(
        (s.name, a.name) for s in root.iterdir() if s.is_dir() for a in s.iterdir() if a.is_dir()
    )


def readable(path: Path) -> str:
    """'' when ``path`` is a notebook nbgrader can grade, else the reason it is not."""
    if not path.exists():
        return f"no {path.name} in the submission"
    if path.stat().st_size == 0:
        return f"{path.name} is empty"
    try:
        nb = nbformat.read(path, as_version=4)
        nbformat.validate(nb)
    except Exception as exc:  # json errors, schema errors, binary junk
        return f"{path.name} is not a notebook ({type(exc).__name__}: {str(exc)[:120]})"
    return ""


def _faults(graded_nb: Path, submitted_nb: Path, source_cells: dict[str, str]) -> list[str]:
    """What went wrong in a graded notebook, in words."""
    out: list[str] = []
    try:
        sub = nbformat.read(submitted_nb, as_version=4)
        gra = nbformat.read(graded_nb, as_version=4)
    except Exception:
        return out
    from nbgrader.utils import compute_checksum

    seen = {}
    for c in sub.cells:
        gid = c.get("metadata", {}).get("nbgrader", {}).get("grade_id")
        if gid:
            seen[gid] = c
    for gid, checksum in source_cells.items():
        if gid not in seen:
            out.append(f"test cell {gid} was deleted (restored and graded)")
        elif compute_checksum(seen[gid]) != checksum:
            out.append(f"test cell {gid} was edited (restored and graded)")
    for c in gra.cells:
        for o in c.get("outputs", []):
            if o.get("output_type") != "error":
                continue
            gid = c.get("metadata", {}).get("nbgrader", {}).get("grade_id", c.get("id", "?"))
            meta = c.get("metadata", {}).get("nbgrader", {})
            if o.get("ename") == "CellTimeoutError":
                out.append(f"cell {gid} timed out")
            elif not meta.get("grade"):
                out.append(f"cell {gid} raised {o.get('ename')}")
    return out


def _test_checksums(course: Path, assignment: str) -> dict[str, str]:
    """Checksums of the test cells as released (hidden tests removed)."""
    from nbgrader.utils import compute_checksum

    released = nbformat.read(course / "release" / assignment / f"{assignment}.ipynb", 4)
    return {
        c.metadata.nbgrader["grade_id"]: compute_checksum(c)
        for c in released.cells
        if c.get("metadata", {}).get("nbgrader", {}).get("grade")
    }


def _score(course: Path, student: str, assignment: str) -> tuple[float, float]:
    from nbgrader.api import Gradebook

    with Gradebook(_gradebook_url(course)) as gb:
        sub = gb.find_submission(assignment, student)
        return float(sub.score), float(sub.max_score)


_API = None


def _quiet() -> None:
    """SQLAlchemy 2.1 warns about nbgrader's api.py session use: harmless, and noisy."""
    import warnings

    try:
        from sqlalchemy.exc import SAWarning
    except ImportError:  # pragma: no cover
        return
    warnings.filterwarnings("ignore", category=SAWarning)


def _init_worker(course: str, env: dict[str, str]) -> None:
    """One grading process: nbgrader imported once, its API configured from the course."""
    global _API
    _quiet()
    os.environ.update(env)
    # this worker's kernel sockets (one kernel at a time), private to it
    os.environ["COURSE_KERNEL_RUN"] = tempfile.mkdtemp(prefix="course-kernel-")
    os.chdir(course)
    from nbgrader.apps import NbGraderAPI
    from nbgrader.coursedir import CourseDirectory
    from traitlets.config.loader import PyFileConfigLoader

    cfg = PyFileConfigLoader("nbgrader_config.py", path=course).load_config()
    _API = NbGraderAPI(CourseDirectory(config=cfg), config=cfg)


def stalled_cells(graded_nb: Path) -> list[str]:
    """Cells that timed out with no sign that the kernel ran them: only the timeout's
    error, no output and no KeyboardInterrupt from the interrupt that follows a timeout.
    That is a kernel that lost the request (ipykernel 7 can: it idles, the grader waits),
    not a student's endless loop (which the interrupt stops with a KeyboardInterrupt)."""
    try:
        nb = nbformat.read(graded_nb, as_version=4)
    except Exception:
        return []
    out = []
    for c in nb.cells:
        outputs = c.get("outputs", [])
        if [o.get("ename") for o in outputs] == ["CellTimeoutError"]:
            out.append(c.get("metadata", {}).get("nbgrader", {}).get("grade_id", c.get("id", "?")))
    return out


def _autograde(student: str, assignment: str) -> tuple[bool, str, float]:
    """``nbgrader autograde`` of one submission, in a worker (retried if the db is busy;
    graded once more if a cell stalled, see :func:`stalled_cells`, or the kernel died).
    Returns (success, log, seconds spent grading it)."""
    assert _API is not None
    t0 = time.perf_counter()
    graded_nb = Path("autograded", student, assignment, f"{assignment}.ipynb")
    log = ""
    regraded = False
    for attempt in range(4):
        r = _API.autograde(assignment, student, force=True, create=True)
        log = (r.get("log") or "") + (r.get("error") or "")
        if not r.get("success") and "database is locked" in log and attempt < 2:
            time.sleep(1 + attempt)
            continue
        stalled = stalled_cells(graded_nb) if r.get("success") else []
        died = "DeadKernelError" in log or "Kernel died" in log
        if (stalled or died) and not regraded:
            regraded = True
            why = f"cells {', '.join(stalled)} timed out unrun" if stalled else "the kernel died"
            print(
                f"autograde {student}/{assignment}: {why}; grading it once more",
                file=sys.stderr,
                flush=True,
            )
            continue
        break
    return bool(r.get("success")), log, time.perf_counter() - t0


def _gradebook_url(course: Path) -> str:
    return os.environ.get("NBGRADER_DB_URL") or f"sqlite:///{course / 'gradebook.db'}"


def _max_score(course: Path, assignment: str) -> float:
    from nbgrader.api import Gradebook

    with Gradebook(_gradebook_url(course)) as gb:
        return float(gb.find_assignment(assignment).max_score)


def _add_student(course: Path, student: str) -> None:
    from nbgrader.api import Gradebook

    with Gradebook(_gradebook_url(course)) as gb:
        gb.update_or_create_student(student)


REPORT_HEADER = ["student", "assignment", "score", "max_score", "faults", "seconds"]


def write_report(path: Path, outcomes: list[Outcome]) -> None:
    """Update the report: rows of these outcomes replaced, other rows kept."""
    rows: dict[tuple[str, str], list[str]] = {}
    if path.exists():
        with open(path, newline="", encoding="utf-8") as fh:
            for r in list(csv.reader(fh))[1:]:
                if len(r) == len(REPORT_HEADER):
                    rows[(r[0], r[1])] = r
    for o in outcomes:
        rows[(o.student, o.assignment)] = o.row()
    with open(path, "w", newline="", encoding="utf-8") as fh:
        w = csv.writer(fh)
        w.writerow(REPORT_HEADER)
        for k in sorted(rows):
            w.writerow(rows[k])


def autograde(
    course: Path,
    jobs: int | None = None,
    force: bool = False,
    sandboxed: bool = True,
    students: set[str] | None = None,
) -> list[Outcome]:
    """Grade every submission of the course (see the module docstring); ``students``
    limits the run to some students."""
    _quiet()
    env = env_for(course)
    env["COURSE_SANDBOX"] = "bwrap" if sandboxed else "none"
    outcomes: dict[tuple[str, str], Outcome] = {}
    todo: list[tuple[str, str]] = []
    for student, assignment in submissions(course):
        if students is not None and student not in students:
            continue
        o = outcomes[(student, assignment)] = Outcome(student, assignment)
        sub_nb = course / "submitted" / student / assignment / f"{assignment}.ipynb"
        graded_nb = course / "autograded" / student / assignment / f"{assignment}.ipynb"
        reason = readable(sub_nb)
        if reason:
            o.faults.append(reason + ": not graded, scores 0")
            o.score = 0.0
            continue
        fresh = graded_nb.exists() and graded_nb.stat().st_mtime >= sub_nb.stat().st_mtime
        if force or not fresh:
            todo.append((student, assignment))
    if todo:
        _grade_all(course, todo, jobs, env, outcomes)
    return _collect(course, outcomes, env)


def _grade_all(
    course: Path,
    todo: list[tuple[str, str]],
    jobs: int | None,
    env: dict[str, str],
    outcomes: dict[tuple[str, str], Outcome],
) -> None:
    """``nbgrader autograde`` of the submissions ``todo`` in a pool of graders."""
    import multiprocessing

    workers = max(1, min(jobs or os.cpu_count() or 2, len(todo)))
    ctx = multiprocessing.get_context("spawn")
    # a watchdog above nbgrader's per-cell limit: a submission whose grading hangs
    # (a kernel that never answers) is reported, and the others are still graded
    limit = float(os.environ.get("COURSE_SUBMISSION_TIMEOUT", "1800"))
    pool = ProcessPoolExecutor(
        workers, mp_context=ctx, initializer=_init_worker, initargs=(str(course), env)
    )
    hung = False
    try:
        futures = {sa: (time.perf_counter(), pool.submit(_autograde, *sa)) for sa in todo}
        for sa, (t0, fut) in futures.items():
            try:
                ok, log, seconds = fut.result(timeout=limit)  # after the one before it
            except FutureTimeout:
                hung = True
                ok, log, seconds = False, f"ERROR grading did not finish in {limit:g} s", limit
            except Exception as exc:  # a crashed worker: this submission only
                ok, log = False, f"ERROR worker: {type(exc).__name__}: {exc}"
                seconds = time.perf_counter() - t0
            outcomes[sa].seconds = seconds
            if not ok:
                lines = [ln.strip() for ln in log.splitlines() if "ERROR" in ln or "rror:" in ln]
                outcomes[sa].faults.append("nbgrader autograde failed: " + " | ".join(lines[-3:]))
    finally:
        if hung:  # do not wait for a stuck worker: end it (it is ours)
            for proc in list(getattr(pool, "_processes", {}).values()):
                proc.kill()
        pool.shutdown(wait=not hung, cancel_futures=True)


def _collect(
    course: Path, outcomes: dict[tuple[str, str], Outcome], env: dict[str, str]
) -> list[Outcome]:
    """Scores and faults from the gradebook and the graded notebooks; the report, the
    feedback and grades.csv."""
    checksums: dict[str, dict[str, str]] = {}
    for (student, assignment), o in outcomes.items():
        try:
            if o.score is not None:  # not a notebook: in the gradebook with no submission
                _add_student(course, student)
                o.max_score = _max_score(course, assignment)
                continue
            if assignment not in checksums:
                checksums[assignment] = _test_checksums(course, assignment)
            o.score, o.max_score = _score(course, student, assignment)
            sub_nb = course / "submitted" / student / assignment / f"{assignment}.ipynb"
            graded_nb = course / "autograded" / student / assignment / f"{assignment}.ipynb"
            o.faults += _faults(graded_nb, sub_nb, checksums[assignment])
        except Exception as exc:  # one submission never stops the run
            o.faults.append(f"grading error: {type(exc).__name__}: {exc}")
    ordered = [outcomes[k] for k in sorted(outcomes)]
    write_report(course / "autograde_report.csv", ordered)
    for assignment in sorted({a for _, a in outcomes}):
        r = nbgrader(course, "generate_feedback", assignment, "--force", env=env)
        if r.returncode != 0:
            print(f"generate_feedback {assignment} failed:\n{r.stderr[-2000:]}", file=sys.stderr)
    r = nbgrader(course, "export", "--to", str(course / "grades.csv"), env=env)
    if r.returncode != 0:
        print(f"export failed:\n{r.stderr[-2000:]}", file=sys.stderr)
    return ordered


def main(argv: list[str]) -> int:
    ap = argparse.ArgumentParser(prog="python -m tools.course autograde")
    ap.add_argument("course_dir", nargs="?")
    ap.add_argument("--jobs", type=int, default=None, help="submissions graded in parallel")
    ap.add_argument("--force", action="store_true", help="grade again even if unchanged")
    ap.add_argument(
        "--no-sandbox",
        action="store_true",
        help="run student code without bubblewrap (only for trusted notebooks)",
    )
    a = ap.parse_args(argv)
    course = course_dir(a.course_dir)
    if not a.no_sandbox and sandbox.available() is None:
        print(
            "bubblewrap (bwrap) cannot make a sandbox here: install the Debian package "
            "bubblewrap, or pass --no-sandbox for trusted notebooks only",
            file=sys.stderr,
        )
        return 2
    outcomes = autograde(course, a.jobs, a.force, sandboxed=not a.no_sandbox)
    for o in outcomes:
        print(",".join(o.row()))
    print(
        f"{len(outcomes)} submissions; report {course / 'autograde_report.csv'}, "
        f"grades {course / 'grades.csv'}, feedback {course / 'feedback'}"
    )
    return 0
