"""``make autograde``: grade every submission, write feedback, export the grades.

For each ``COURSE_DIR/submitted/<student>/<assignment>/`` that is not done yet (its
completion marker, :mod:`course_lib.grader.state`, is missing or names another hash of
the folder), one grader process:

1. stages the submission (:func:`course_lib.grader.staging.stage`: regular files only,
   bounded) and checks that ``<assignment>.ipynb`` is a notebook: otherwise it scores 0
   with that reason, nbgrader is not run on it, and ``make autograde`` exits non-zero
   naming it;
2. runs nbgrader's autograde of that submission (students are created as needed) in
   the sandboxed kernel, with a time limit per cell; nbgrader itself stages again,
   repairs careless cells and writes atomically (:mod:`course_lib.grader.hooks`, put in
   by the course's ``nbgrader_config.py``, so the Formgrader does the same);
3. reads the score from the gradebook, writes this submission's feedback (tests
   redacted, :mod:`course_lib.grader.feedback`), and only then writes the completion
   marker (the hash graded, the score, the faults): a run killed at any moment leaves
   the submission not done, and the next run grades it again.

Several submissions are graded in parallel (``--jobs``, default: the number of cores).
Then ``COURSE_DIR/autograde_report.csv`` (score, maximum, faults and notes: cells that
raised or timed out, test cells edited or deleted, files dropped, cells repaired) and,
when anything changed, ``COURSE_DIR/grades.csv`` (nbgrader's CSV export, in this
process: :func:`export_grades`). A run first removes what a killed run left (staging
folders, half-written files, kernel socket folders) and says so; two runs on one course
at once are refused (a lock). Nothing here deletes a grade; ``--force`` grades everything
again.
"""

from __future__ import annotations

import os
import shutil
import sys
import tempfile
import time
from concurrent.futures import ProcessPoolExecutor
from concurrent.futures import TimeoutError as FutureTimeout
from pathlib import Path

import nbformat

from course_lib.grader import sandbox, state
from course_lib.grader.staging import StagingError, stage

from .incremental import (
    REPORT,
    Outcome,
    bad_folder,
    clean_leftovers,
    course_dir,
    fresh,
    inputs_digest,
    kernel_run_prefix,
    locked,
    parser,
    print_outcomes,
    submission_inputs,
    submissions,
    write_report,
)
from .release import env_for

__all__ = ["Outcome", "autograde", "main", "readable", "stalled_cells", "write_report"]


def readable(path: Path) -> str:
    """'' when ``path`` is a notebook nbgrader can grade, else the reason it is not."""
    if not path.exists():
        return f"no {path.name} in the submission"
    if path.stat().st_size == 0:
        return f"{path.name} is empty"
    try:
        nb = nbformat.read(path, as_version=4)
        for cell in nb.cells:  # what nbgrader clears before it executes: not the student's
            if cell.get("cell_type") == "code":  # fault (old tools wrote string counts)
                cell["execution_count"], cell["outputs"] = None, []
        nbformat.validate(nb)
    except Exception as exc:  # json errors, schema errors, binary junk
        return f"{path.name} is not a notebook ({type(exc).__name__}: {str(exc)[:120]})"
    from course_lib.grader.repair import MAX_CELLS  # (nbgrader's own path refuses it too)

    if len(nb.cells) > MAX_CELLS:
        return f"{path.name} has {len(nb.cells)} cells, more than a submission may ({MAX_CELLS})"
    return ""


def _faults(graded_nb: Path, sub, source_cells: dict[str, str]) -> list[str]:
    """What went wrong in a graded notebook, in words (``sub``: the submitted one)."""
    out: list[str] = []
    try:
        gra = nbformat.read(graded_nb, as_version=4)
    except Exception:
        return out
    from nbgrader.utils import compute_checksum

    from course_lib.grader.repair import first_copies

    cells = sub.cells if sub is not None else []
    seen = {gid: cells[i] for gid, i in first_copies(cells).items()}  # the first copy counts
    for gid, checksum in source_cells.items():
        if gid not in seen:
            continue  # restored by course_lib.grader.repair, which says so in the notes
        if compute_checksum(seen[gid]) != checksum:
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
    os.environ.clear()  # this run's environment, not the one the fork server started in
    os.environ.update(env)
    # this worker's kernel sockets (one kernel at a time), private to it; short (a Unix
    # socket path has 107 bytes at most), named by the course and this process
    prefix = f"{kernel_run_prefix(Path(course))}{os.getpid()}-"
    os.environ["COURSE_KERNEL_RUN"] = tempfile.mkdtemp(prefix=prefix)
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


KERNEL_LOST = ("DeadKernelError", "Kernel died", "Kernel didn't respond")
"""Signs in nbgrader's log that the kernel died or never came up (nbclient's
``wait_for_ready``: the grading machine, not the student's code, which has not run yet):
such a submission is graded once more, and if it fails again it is not graded (the run
exits non-zero with the reason), never scored from a kernel that was not there."""


def _autograde(student: str, assignment: str) -> tuple[bool, str]:
    """nbgrader's autograde of one submission (retried if the db is busy; graded once
    more if a cell stalled, see :func:`stalled_cells`, or the kernel died)."""
    assert _API is not None
    graded_nb = Path("autograded", student, assignment, f"{assignment}.ipynb")
    log = ""
    regraded = False
    for attempt in range(4):
        r = _API.autograde(assignment, student, force=True, create=True)
        log = (r.get("log") or "") + (r.get("error") or "")
        if not r.get("success") and "database is locked" in log and attempt < 2:
            # (the whole submission again, its kernel too: said, so a run's log shows it)
            print(
                f"autograde {student}/{assignment}: the gradebook was locked; grading it once more",
                file=sys.stderr,
                flush=True,
            )
            time.sleep(1 + attempt)
            continue
        stalled = stalled_cells(graded_nb) if r.get("success") else []
        died = any(sign in log for sign in KERNEL_LOST)
        if (stalled or died) and not regraded:
            regraded = True
            why = (
                f"cells {', '.join(stalled)} timed out unrun"
                if stalled
                else "the kernel did not start"
                if "Kernel didn't respond" in log
                else "the kernel died"
            )
            print(
                f"autograde {student}/{assignment}: {why}; grading it once more",
                file=sys.stderr,
                flush=True,
            )
            continue
        break
    return bool(r.get("success")), log


def _errors(log: str) -> str:
    lines = [ln.strip() for ln in log.splitlines() if "ERROR" in ln or "rror:" in ln]
    return " | ".join(lines[-3:])


def _precheck(course: Path, student: str, assignment: str) -> tuple[str, list[str], object]:
    """Stage the submission once to look at it as data: (why it cannot be graded or
    '', what staging dropped, the submitted notebook or None)."""
    staged = state.staging_folder(course)
    try:
        report = stage(course / "submitted" / student / assignment, staged)
        nb_path = staged / f"{assignment}.ipynb"
        reason = readable(nb_path)
        nb = None if reason else nbformat.read(nb_path, as_version=4)
        return reason, report.lines(), nb
    except StagingError as exc:
        return str(exc), [], None
    finally:
        shutil.rmtree(staged, ignore_errors=True)


def _grade_one(
    student: str, assignment: str, digests: tuple[str, str], checksums: dict[str, str]
) -> dict:
    """The whole pipeline of one submission, in a worker; returns its record (also
    written as the completion marker when the grade is done). ``digests``: the hash of
    the submission's folder and its :func:`submission_inputs`."""
    course = Path.cwd()
    t0 = time.perf_counter()
    state.remove_marker(course, student, assignment)
    reason, dropped, submitted = _precheck(course, student, assignment)
    digest, inputs = digests
    rec: dict = {"hash": digest, "inputs": inputs, "score": None, "max_score": None,
                 "faults": [], "done": False}  # fmt: skip
    if reason:
        rec["faults"] = [*dropped, reason + ": not graded, scores 0"]
        rec["not_graded"] = reason
        rec["seconds"] = time.perf_counter() - t0
        return rec
    ok, log = _autograde(student, assignment)
    notes = state.notes(course, student, assignment)
    if not ok:
        rec["faults"] = [*notes, "nbgrader autograde failed: " + _errors(log)]
        rec["not_graded"] = "nbgrader autograde failed: " + (_errors(log) or "see its log")
        rec["seconds"] = time.perf_counter() - t0
        return rec
    rec["score"], rec["max_score"] = _score(course, student, assignment)
    graded_nb = course / "autograded" / student / assignment / f"{assignment}.ipynb"
    rec["faults"] = [*notes, *_faults(graded_nb, submitted, checksums)]
    assert _API is not None
    r = _API.generate_feedback(assignment, student, force=True)
    page = course / "feedback" / student / assignment / f"{assignment}.html"
    if not r.get("success") or not page.is_file():
        log = (r.get("log") or "") + (r.get("error") or "")
        rec["faults"].append("feedback failed: " + _errors(log))
        rec["seconds"] = time.perf_counter() - t0
        return rec  # graded, but not done: the next run tries again
    rec["done"] = True
    rec["seconds"] = time.perf_counter() - t0
    state.write_marker(course, student, assignment, rec)  # last: the grade is done
    return rec


def _score(course: Path, student: str, assignment: str) -> tuple[float, float]:
    from nbgrader.api import Gradebook

    with Gradebook(_gradebook_url(course)) as gb:
        sub = gb.find_submission(assignment, student)
        return float(sub.score), float(sub.max_score)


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


def autograde(
    course: Path,
    jobs: int | None = None,
    force: bool = False,
    sandboxed: bool = True,
    students: set[str] | None = None,
) -> list[Outcome]:
    """Grade every submission of the course that is not done (see the module
    docstring); ``students`` limits the run to some students."""
    _quiet()
    env = env_for(course)
    env["COURSE_SANDBOX"] = "bwrap" if sandboxed else "none"
    with locked(course):
        for line in clean_leftovers(course):
            print(f"an interrupted grading run was cleaned up: {line}", file=sys.stderr)
        outcomes: dict[tuple[str, str], Outcome] = {}
        todo: list[tuple[str, str, str]] = []
        failed: list[Outcome] = []  # newly found not gradeable
        inputs: dict[str, str] = {}  # assignment: inputs_digest
        last: dict[tuple[str, str], float] = {}  # how long each took when last graded
        for student, assignment in submissions(course):
            if students is not None and student not in students:
                continue
            o = outcomes[(student, assignment)] = Outcome(student, assignment)
            why = bad_folder(course, student, assignment)
            if why:
                o.score, o.faults = 0.0, [f"{why}: not graded, scores 0"]
                o.not_graded = why
                continue
            if assignment not in inputs:
                inputs[assignment] = inputs_digest(course, assignment)
            digest = state.folder_hash(course / "submitted" / student / assignment)
            mine = submission_inputs(course, student, assignment, inputs[assignment])
            rec = None if force else fresh(course, student, assignment, digest, mine)
            if rec is not None:
                o.update(rec)
                continue
            last[(student, assignment)] = _last_seconds(course, student, assignment)
            reason, dropped, _ = _precheck(course, student, assignment)
            if reason:  # no grader process for it; recorded, so not looked at again
                o.update({"hash": digest, "inputs": mine, "done": True,
                          "faults": [*dropped, reason + ": not graded, scores 0"],
                          "not_graded": reason})  # fmt: skip
                failed.append(o)
            else:
                todo.append((student, assignment, digest))
        if todo:
            _grade_all(course, longest_first(todo, last), jobs, env, outcomes, inputs)
        return _finish(course, outcomes, todo, failed)


def _last_seconds(course: Path, student: str, assignment: str) -> float:
    """How long the submission's grading took when it was last graded (its completion
    marker, written by this tool), else 0."""
    try:
        return float((state.marker(course, student, assignment) or {}).get("seconds") or 0.0)
    except (TypeError, ValueError):
        return 0.0


def longest_first(todo: list[tuple[str, str, str]], seconds: dict) -> list[tuple[str, str, str]]:
    """The submissions to grade (student, assignment, hash), those that took longest
    when last graded first (``seconds``: (student, assignment) -> s), the others after
    them in their order: a regrade (``--force``, a new release) then ends on short
    ones, and no core idles through a long one at the end of the run.

    >>> todo = [("a", "X", "h1"), ("b", "X", "h2"), ("c", "X", "h3")]
    >>> longest_first(todo, {("b", "X"): 30.0, ("c", "X"): 5.0})
    [('b', 'X', 'h2'), ('c', 'X', 'h3'), ('a', 'X', 'h1')]
    """
    return sorted(todo, key=lambda t: -seconds.get((t[0], t[1]), 0.0))


def _grade_all(
    course: Path,
    todo: list[tuple[str, str, str]],
    jobs: int | None,
    env: dict[str, str],
    outcomes: dict[tuple[str, str], Outcome],
    inputs: dict[str, str],
) -> None:
    """The pipeline of the submissions ``todo`` in a pool of graders."""
    import multiprocessing

    workers = max(1, min(jobs or os.cpu_count() or 2, len(todo)))
    # The graders fork from one server process that imported nbgrader once (1.6 s of CPU
    # per grading process otherwise); it serves every later run of this process too (a
    # test worker's many runs). A fresh process, not a fork of this one (its threads,
    # its state): each grader then takes this run's environment whole (_init_worker).
    ctx = multiprocessing.get_context("forkserver")
    ctx.set_forkserver_preload(["tools.course.autograde", "nbgrader.apps"])
    checksums = {a: _test_checksums(course, a) for a in sorted({a for _, a, _ in todo})}
    # a watchdog above nbgrader's per-cell limit: a submission whose grading hangs
    # (a kernel that never answers) is reported, and the others are still graded
    limit = float(os.environ.get("COURSE_SUBMISSION_TIMEOUT", "1800"))
    pool = ProcessPoolExecutor(
        workers, mp_context=ctx, initializer=_init_worker, initargs=(str(course), env)
    )
    hung = False
    try:
        futures = {
            (s, a): (time.perf_counter(), pool.submit(_grade_one, s, a, d, checksums[a]))
            for s, a, d in (
                (s, a, (h, submission_inputs(course, s, a, inputs[a]))) for s, a, h in todo
            )
        }
        for sa, (t0, fut) in futures.items():
            try:
                rec = fut.result(timeout=limit)  # after the one before it
            except FutureTimeout:
                hung = True
                why = f"grading did not finish in {limit:g} s"
                rec = {"faults": [why], "not_graded": why, "seconds": limit}
            except Exception as exc:  # a crashed worker: this submission only
                why = f"grading error: {type(exc).__name__}: {exc}"
                rec = {"faults": [why], "not_graded": why, "seconds": time.perf_counter() - t0}
            outcomes[sa].update(rec)
    finally:
        pids = list(getattr(pool, "_processes", {}) or {})
        if hung:  # do not wait for a stuck worker: end it (it is ours)
            for proc in list(getattr(pool, "_processes", {}).values()):
                proc.kill()
        pool.shutdown(wait=not hung, cancel_futures=True)
        prefix = kernel_run_prefix(course)
        for pid in pids:  # the graders' kernel socket folders: ours, and done with
            for d in Path(tempfile.gettempdir()).glob(f"{prefix}{pid}-*"):
                shutil.rmtree(d, ignore_errors=True)


def _finish(
    course: Path,
    outcomes: dict[tuple[str, str], Outcome],
    todo: list[tuple[str, str, str]],
    failed: list[Outcome],
) -> list[Outcome]:
    """The submissions newly found not gradeable: in the gradebook (score 0), then
    their marker; the report; grades.csv when anything changed."""
    for o in failed + [outcomes[(s, a)] for s, a, _ in todo if outcomes[(s, a)].not_graded]:
        try:
            _add_student(course, o.student)
            o.max_score = _max_score(course, o.assignment)
            o.score = 0.0
        except Exception as exc:  # one submission never stops the run
            o.faults.append(f"grading error: {type(exc).__name__}: {exc}")
            continue
        if o in failed:
            rec = {"hash": o.hash, "inputs": o.inputs, "score": 0.0, "max_score": o.max_score,
                   "faults": o.faults, "not_graded": o.not_graded, "done": True,
                   "seconds": o.seconds}  # fmt: skip
            state.write_marker(course, o.student, o.assignment, rec)
    ordered = [outcomes[k] for k in sorted(outcomes)]
    write_report(course / REPORT, ordered)
    csv_path, db = course / "grades.csv", course / "gradebook.db"
    stale = not csv_path.exists() or (db.exists() and db.stat().st_mtime > csv_path.stat().st_mtime)
    if todo or failed or stale:
        try:
            export_grades(course, csv_path)
        except Exception as exc:  # the grades stay in the gradebook; the next run exports
            print(f"export failed: {type(exc).__name__}: {exc}", file=sys.stderr)
    return ordered


def export_grades(course: Path, csv_path: Path) -> None:
    """``nbgrader export --to csv_path`` in this process: the course's configuration
    (its gradebook and course id, ``nbgrader_config.py``) and nbgrader's own
    ``CsvExportPlugin``, the exporter that command runs, without the 2 s of CPU of
    starting nbgrader in a process of its own after every grading run. The plugin is
    the course's :class:`course_lib.grader.export.SafeCsvExport` (no text cell a
    spreadsheet would run as a formula), which ``nbgrader export`` uses too."""
    from nbgrader.api import Gradebook
    from nbgrader.coursedir import CourseDirectory
    from traitlets.config.loader import PyFileConfigLoader

    from course_lib.grader.export import SafeCsvExport

    cfg = PyFileConfigLoader("nbgrader_config.py", path=str(course)).load_config()
    coursedir = CourseDirectory(config=cfg, root=str(course))
    with Gradebook(coursedir.db_url, coursedir.course_id) as gb:
        SafeCsvExport(config=cfg, to=str(csv_path)).export(gb)


def main(argv: list[str]) -> int:
    a = parser().parse_args(argv)
    course = course_dir(a.course_dir)
    if not a.no_sandbox and sandbox.available() is None:
        print(
            "bubblewrap (bwrap) cannot make a sandbox here: install the Debian package "
            "bubblewrap, or pass --no-sandbox for trusted notebooks only",
            file=sys.stderr,
        )
        return 2
    outcomes = autograde(course, a.jobs, a.force, sandboxed=not a.no_sandbox)
    return print_outcomes(course, outcomes)
