"""What ``make autograde`` decides before grading anything, with cheap imports only.

A submission is done when its completion marker (:mod:`course_lib.grader.state`) names
the hash of its folder as it is now *and* the digest of its grading inputs
(:func:`submission_inputs`: the assignment's, :func:`inputs_digest`, i.e. the source
notebook with its hidden tests, the release, the trusted key and references, the
course's ``nbgrader_config.py``; and the student's own variant key), and its graded
notebook and feedback page exist. :func:`up_to_date` answers a ``make autograde`` in
which every submission is done without importing nbgrader, nbformat, numpy or
matplotlib (those imports cost seconds of CPU a process): it takes the course's lock,
cleans what a killed run left, rewrites the report only if a row differs, prints it,
and grading goes on only when something is new, changed or not yet exported.

Examples
--------
>>> import tempfile, pathlib
>>> root = pathlib.Path(tempfile.mkdtemp())
>>> o = Outcome("ann", "hw1", score=2.0, max_score=3.0, faults=["cell a raised X"])
>>> write_report(root / "report.csv", [o])
>>> (root / "report.csv").read_text().splitlines()[1]
'ann,hw1,2,3,cell a raised X,0.0'
"""

from __future__ import annotations

import argparse
import contextlib
import csv
import fcntl
import hashlib
import io
import os
import shutil
import sys
import tempfile
from dataclasses import dataclass, field
from pathlib import Path

from course_lib.grader import state
from course_lib.grader.csvsafe import text_cell
from course_lib.grader.sandbox import printable
from course_lib.grader.staging import _bad_name

ROOT = Path(__file__).resolve().parents[2]
DEFAULT_COURSE_DIR = ROOT / "build" / "course"
REPORT = "autograde_report.csv"
REPORT_HEADER = ["student", "assignment", "score", "max_score", "faults", "seconds"]


def course_dir(arg: str | None = None) -> Path:
    """The course folder: ``arg``, else ``$COURSE_DIR``, else ``build/course``."""
    return Path(arg or os.environ.get("COURSE_DIR") or DEFAULT_COURSE_DIR).resolve()


@dataclass
class Outcome:
    student: str
    assignment: str
    score: float | None = None
    max_score: float | None = None
    faults: list[str] = field(default_factory=list)
    seconds: float = 0.0
    not_graded: str = ""  # why it could not be graded at all (make autograde fails)
    hash: str = ""  # of the submitted folder graded
    inputs: str = ""  # the assignment's inputs_digest when it was graded

    def update(self, rec: dict) -> None:
        """Take the score, faults and time of a grading record (a completion marker)."""
        self.score, self.max_score = rec.get("score"), rec.get("max_score")
        self.faults = list(rec.get("faults", []))
        self.seconds = float(rec.get("seconds", 0.0))
        self.not_graded = rec.get("not_graded", "")
        self.hash = rec.get("hash", "")
        self.inputs = rec.get("inputs", "")

    def row(self) -> list[str]:
        """The report's row: text cells that no spreadsheet runs as a formula (a student
        id or a reason beginning with ``=``, :func:`course_lib.grader.csvsafe.text_cell`),
        numbers as numbers."""
        fmt = lambda x: "" if x is None else f"{x:g}"
        return [
            text_cell(self.student),
            text_cell(self.assignment),
            fmt(self.score),
            fmt(self.max_score),
            text_cell("; ".join(self.faults)),
            f"{self.seconds:.1f}",
        ]


def submissions(course: Path) -> list[tuple[str, str]]:
    """Every ``(student, assignment)`` folder of ``COURSE_DIR/submitted``."""
    root = course / "submitted"
    if not root.is_dir():
        return []
    return sorted(
        (s.name, a.name) for s in root.iterdir() if s.is_dir() for a in s.iterdir() if a.is_dir()
    )


def _report_rows(path: Path) -> dict[tuple[str, str], list[str]]:
    rows: dict[tuple[str, str], list[str]] = {}
    if path.exists():
        with open(path, newline="", encoding="utf-8") as fh:
            for r in list(csv.reader(fh))[1:]:
                if len(r) == len(REPORT_HEADER):
                    rows[(r[0], r[1])] = r
    return rows


def write_report(path: Path, outcomes: list[Outcome]) -> None:
    """Update the report: rows of these outcomes replaced, other rows kept; the file
    is left as it is (not even touched) when no row changes."""
    old = _report_rows(path)
    rows = dict(old)
    for o in outcomes:
        row = o.row()
        rows[(row[0], row[1])] = row
    if path.exists() and rows == old:
        return
    out = io.StringIO()
    w = csv.writer(out, lineterminator="\r\n")  # (the csv module's default ending)
    w.writerow(REPORT_HEADER)
    for k in sorted(rows):
        w.writerow(rows[k])
    state.write_atomic(path, out.getvalue())


#: ``COURSE_DIR/grading/variants/``: the per-student variant keys, each an input of its
#: own student's submissions only (:func:`submission_inputs`), not of the assignment's
VARIANT_KEYS = Path("grading") / "variants"


def _hash_part(h, course: Path, part: Path) -> None:
    """Name and content of ``part`` (a file, a folder, or nothing) into ``h``."""
    h.update(str(part.relative_to(course)).encode() + b"\0")
    if part.is_dir():
        h.update(state.folder_hash(part).encode())
    elif part.is_file():
        h.update(hashlib.sha256(part.read_bytes()).hexdigest().encode())


def inputs_digest(course: Path, assignment: str) -> str:
    """SHA-256 of what an assignment is graded against: a change to any of them (a new
    release, another key or reference) makes every submission of it due again. The
    per-student variant keys (``grading/variants/``) are not in it: each is an input of
    its student's submission only (:func:`submission_inputs`)."""
    h = hashlib.sha256()
    for part in (course / "source" / assignment, course / "release" / assignment):
        _hash_part(h, course, part)
    grading = course / "grading"
    if grading.is_dir():
        for part in sorted(grading.iterdir()):
            if part != course / VARIANT_KEYS:
                _hash_part(h, course, part)
    _hash_part(h, course, course / "nbgrader_config.py")
    return h.hexdigest()


def submission_inputs(course: Path, student: str, assignment: str, digest: str) -> str:
    """What one submission is graded against: the assignment's :func:`inputs_digest`
    (``digest``) and the student's variant key (``grading/variants/<assignment>/
    <student>.json``, or that the assignment has variants but none for them, or none
    at all). A release that changes one student's variant makes that grade due only."""
    h = hashlib.sha256(digest.encode() + b"\0")
    folder = course / VARIANT_KEYS / assignment
    if folder.is_dir() and not _bad_name(student):
        h.update(b"variants\0")
        _hash_part(h, course, folder / f"{student}.json")
    return h.hexdigest()


def fresh(course: Path, student: str, assignment: str, digest: str, inputs: str) -> dict | None:
    """The completion record of a submission graded as it is now, or None."""
    rec = state.marker(course, student, assignment)
    if not rec or rec.get("hash") != digest or not rec.get("done"):
        return None
    if rec.get("inputs") != inputs:
        return None
    if rec.get("not_graded"):
        return rec
    graded = course / "autograded" / student / assignment / f"{assignment}.ipynb"
    page = course / "feedback" / student / assignment / f"{assignment}.html"
    return rec if graded.is_file() and page.is_file() else None


def bad_folder(course: Path, student: str, assignment: str) -> str | None:
    """Why a submission folder is not graded at all (its name, or it is a link)."""
    why = _bad_name(student) or _bad_name(assignment)
    folder = course / "submitted" / student / assignment
    if not why and (folder.is_symlink() or folder.parent.is_symlink()):
        why = "the submission's folder is a link (not followed)"
    return why


@contextlib.contextmanager
def locked(course: Path):
    """One grading run per course at a time (a second one would race the first)."""
    folder = course / state.STATE
    folder.mkdir(parents=True, exist_ok=True, mode=0o700)
    with open(folder / "lock", "a+") as fh:
        try:
            fcntl.flock(fh, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            raise SystemExit(f"another grading run holds {folder / 'lock'}: wait for it") from None
        yield


def kernel_run_prefix(course: Path) -> str:
    tag = hashlib.sha256(str(course).encode()).hexdigest()[:8]
    return f"course-kernel-{tag}-"


def clean_leftovers(course: Path) -> list[str]:
    """What a killed run left (we hold the lock: no run of this course is alive):
    staging folders, half-written files, the kernel socket folders of its graders.
    Every socket folder of this course goes, whatever its process: a killed run's
    workers may still be exiting, or be zombies nobody has reaped yet, when the next
    run starts (CI saw them kept, then reported by the run after). The sandbox leaves
    no mount behind: bubblewrap's mounts live in the kernel's own namespace, which ends
    with it (and the kernel dies with its grader)."""
    out = state.clean_leftovers(course, all_runs=True)
    for d in Path(tempfile.gettempdir()).glob(kernel_run_prefix(course) + "*"):
        shutil.rmtree(d, ignore_errors=True)
        out.append(f"removed the kernel socket folder {d}")
    return out


def parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(prog="python -m tools.course autograde")
    ap.add_argument("course_dir", nargs="?")
    ap.add_argument("--jobs", type=int, default=None, help="submissions graded in parallel")
    ap.add_argument("--force", action="store_true", help="grade again even if unchanged")
    ap.add_argument(
        "--no-sandbox",
        action="store_true",
        help="run student code without bubblewrap (only for trusted notebooks)",
    )
    return ap


def done_outcomes(course: Path) -> list[Outcome] | None:
    """Every submission's outcome, when all are done and ``grades.csv`` is newer than
    the gradebook; None when anything needs grading or exporting. Call it holding the
    lock."""
    csv_path, db = course / "grades.csv", course / "gradebook.db"
    if not csv_path.exists() or (db.exists() and db.stat().st_mtime > csv_path.stat().st_mtime):
        return None
    inputs: dict[str, str] = {}
    out: list[Outcome] = []
    for student, assignment in submissions(course):
        if bad_folder(course, student, assignment):
            return None  # recorded by the full run only (it has no marker)
        if assignment not in inputs:
            inputs[assignment] = inputs_digest(course, assignment)
        digest = state.folder_hash(course / "submitted" / student / assignment)
        mine = submission_inputs(course, student, assignment, inputs[assignment])
        rec = fresh(course, student, assignment, digest, mine)
        if rec is None:
            return None
        o = Outcome(student, assignment)
        o.update(rec)
        out.append(o)
    return out


def print_outcomes(course: Path, outcomes: list[Outcome]) -> int:
    """The run's lines (stdout), what could not be graded (stderr); the exit status.
    Each line is made :func:`~course_lib.grader.sandbox.printable` with no control
    character kept: a student's folder name, a fault or a reason holds text of the
    student's (an escape sequence for the instructor's terminal, a line break and a
    forged row)."""
    for o in outcomes:
        print(printable(",".join(o.row()), keep=""))
    print(
        f"{len(outcomes)} submissions; report {course / REPORT}, "
        f"grades {course / 'grades.csv'}, feedback {course / 'feedback'}"
    )
    failed = [o for o in outcomes if o.not_graded]
    for o in failed:
        line = f"NOT GRADED {o.student}/{o.assignment}: {o.not_graded}"
        print(printable(line, keep=""), file=sys.stderr)
    if failed:
        print(f"{len(failed)} submissions could not be graded (above)", file=sys.stderr)
    return 1 if failed else 0


def up_to_date(argv: list[str]) -> int | None:
    """``make autograde`` when nothing is new: its exit status, printed as a full run
    prints it; None when something needs grading (then the caller grades)."""
    a = parser().parse_args(argv)
    if a.force:
        return None
    course = course_dir(a.course_dir)
    if not course.is_dir():
        return None
    with locked(course):
        for line in clean_leftovers(course):
            print(f"an interrupted grading run was cleaned up: {line}", file=sys.stderr)
        outcomes = done_outcomes(course)
        if outcomes is None:
            return None
        write_report(course / REPORT, outcomes)
    return print_outcomes(course, outcomes)
