"""The grader's own records in a course folder: notes, completion markers, leftovers.

Everything lives under ``COURSE_DIR/.grading/`` (never bound into the sandbox)::

    .grading/notes/<student>/<assignment>.json   what staging dropped, what was repaired
    .grading/done/<student>/<assignment>.json    the completion marker (written last)
    .grading/staging/<pid>-<random>/             one grading step's staged input

A grade counts as done only when its marker exists and names the hash of the
submission folder as it is now: the marker is written after the gradebook commit and
the feedback, by an atomic rename, so a run killed at any moment leaves either the
previous marker (of an older submission: the hash differs, so it is graded again) or
none. Every file here and every graded notebook or feedback page is written to a
temporary name (``.tmp-*``) and renamed into place (:func:`write_atomic`).

Examples
--------
>>> import tempfile, pathlib
>>> root = pathlib.Path(tempfile.mkdtemp())
>>> add_notes(root, "ann", "hw1", ["cell a was duplicated: the first copy is graded"])
>>> notes(root, "ann", "hw1")
['cell a was duplicated: the first copy is graded']
"""

from __future__ import annotations

import hashlib
import json
import os
import secrets
import shutil
import stat
from pathlib import Path

__all__ = [
    "STATE",
    "alive",
    "add_notes",
    "clean_leftovers",
    "clear_notes",
    "folder_hash",
    "marker",
    "notes",
    "remove_marker",
    "staging_folder",
    "write_atomic",
    "write_marker",
]

STATE = ".grading"
TMP_PREFIX = ".tmp-"


def write_atomic(path: str | os.PathLike[str], data: bytes | str) -> None:
    """Write ``data`` to ``path`` through a temporary name in the same folder, then
    rename it into place: a reader sees the old file or the whole new one, never a
    part, and a link or folder at ``path`` is replaced, not followed."""
    from . import hooks

    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    raw = data.encode("utf-8") if isinstance(data, str) else data
    tmp = path.parent / f"{TMP_PREFIX}{path.name}-{secrets.token_hex(4)}"
    fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL | os.O_NOFOLLOW, 0o644)
    try:
        with os.fdopen(fd, "wb") as fh:
            fh.write(raw[: len(raw) // 2])
            hooks.kill_point("write", path.name)  # the tests: die half-way through a write
            fh.write(raw[len(raw) // 2 :])
            fh.flush()
            os.fsync(fh.fileno())
        try:
            st = os.lstat(path)
        except FileNotFoundError:
            st = None
        if st is not None and stat.S_ISDIR(st.st_mode):  # a folder made by student code
            hooks.remove_tree(path)  # not shutil.rmtree: it recurses once per level
        os.replace(tmp, path)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise


def _record(root: Path, kind: str, student: str, assignment: str) -> Path:
    return Path(root) / STATE / kind / student / f"{assignment}.json"


def notes(root: Path, student: str, assignment: str) -> list[str]:
    """The notes of one submission (staging and repairs), in the order written."""
    try:
        return list(json.loads(_record(root, "notes", student, assignment).read_text()))
    except (OSError, ValueError):
        return []


def add_notes(root: Path, student: str, assignment: str, lines: list[str]) -> None:
    """Append ``lines`` to the submission's notes (kept once each)."""
    old = notes(root, student, assignment)
    new = old + [ln for ln in lines if ln not in old]
    if new != old:
        write_atomic(_record(root, "notes", student, assignment), json.dumps(new, indent=1))


def clear_notes(root: Path, student: str, assignment: str) -> None:
    _record(root, "notes", student, assignment).unlink(missing_ok=True)


def folder_hash(folder: Path) -> str:
    """SHA-256 over the regular files of ``folder`` (names and contents), walked
    without following links; other entries count by name and kind."""
    h = hashlib.sha256()
    for dirpath, dirnames, filenames, dir_fd in os.fwalk(folder, follow_symlinks=False):
        dirnames.sort()
        rel = os.path.relpath(dirpath, folder)
        for name in sorted(filenames):
            st = os.stat(name, dir_fd=dir_fd, follow_symlinks=False)
            h.update(f"{rel}/{name}\0{stat.S_IFMT(st.st_mode)}\0".encode("utf-8", "replace"))
            if stat.S_ISREG(st.st_mode):
                fd = os.open(name, os.O_RDONLY | os.O_NOFOLLOW | os.O_NONBLOCK, dir_fd=dir_fd)
                with os.fdopen(fd, "rb") as fh:
                    while chunk := fh.read(1 << 20):
                        h.update(chunk)
    return h.hexdigest()


def marker(root: Path, student: str, assignment: str) -> dict | None:
    """The completion marker of a submission, or None."""
    try:
        return dict(json.loads(_record(root, "done", student, assignment).read_text()))
    except (OSError, ValueError):
        return None


def write_marker(root: Path, student: str, assignment: str, record: dict) -> None:
    """Record a submission's grading as finished: the last step of its pipeline."""
    from . import hooks

    hooks.kill_point("marker", student)
    write_atomic(_record(root, "done", student, assignment), json.dumps(record, indent=1))


def remove_marker(root: Path, student: str, assignment: str) -> None:
    """The submission is being graded again: it is not done until a new marker."""
    _record(root, "done", student, assignment).unlink(missing_ok=True)


def staging_folder(root: Path) -> Path:
    """A fresh, not yet existing folder for one grading step's staged input, named by
    this process (so that :func:`clean_leftovers` knows a dead run's)."""
    base = Path(root) / STATE / "staging"
    base.mkdir(parents=True, exist_ok=True, mode=0o700)
    return base / f"{os.getpid()}-{secrets.token_hex(4)}"


def alive(pid: int) -> bool:
    """Whether a process exists (one of another user counts as alive).

    Parameters
    ----------
    pid : int
        Process id.

    Returns
    -------
    bool
        False when no such process exists, or when it is a zombie (it has exited and
        waits to be reaped: a killed grader's worker, reparented to an init that reaps
        late, as in some containers).

    Examples
    --------
    >>> alive(os.getpid())
    True
    """
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return not _zombie(pid)


def _zombie(pid: int) -> bool:
    """Whether ``/proc`` says the process has exited and is not yet reaped (Linux; False
    where there is no ``/proc``)."""
    try:
        line = Path(f"/proc/{pid}/stat").read_text()
    except OSError:
        return False
    # the state follows the command name, which is in parentheses and may hold any byte
    return line.rpartition(")")[2].split()[:1] == ["Z"]


def clean_leftovers(root: Path, all_runs: bool = False) -> list[str]:
    """Remove what a dead grading run left: staging folders of processes that no longer
    run (all of them with ``all_runs``, when the caller holds the course's grading
    lock), temporary files in the autograded, feedback and state folders. Returns one
    line per thing removed."""
    root = Path(root)
    out: list[str] = []
    staging = root / STATE / "staging"
    if staging.is_dir():
        for d in sorted(staging.iterdir()):
            pid = d.name.split("-", 1)[0]
            if all_runs or not (pid.isdigit() and alive(int(pid))):
                shutil.rmtree(d, ignore_errors=True)
                out.append(f"removed the staging folder {d.relative_to(root)}")
    for top in ("autograded", "feedback", STATE):
        base = root / top
        if not base.is_dir():
            continue
        for dirpath, _dirs, files, dir_fd in os.fwalk(base, follow_symlinks=False):
            for name in files:
                if name.startswith(TMP_PREFIX):
                    os.unlink(name, dir_fd=dir_fd)
                    rel = Path(dirpath, name).relative_to(root)
                    out.append(f"removed the half-written file {rel}")
    return out
