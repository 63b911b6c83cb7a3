"""The class's exchange, hardened: who submitted and when is the server's word.

nbgrader's own exchange is a world-writable folder: a student names their submission
``inbound/<student>+<assignment>+<time>+x`` and the folder can hold anything, links
included. Here the student never writes the exchange. A hub service (running as root,
``hub/exchange_service.py``) receives the submission's files over HTTP with the
student's hub token, and :func:`record` stores them:

* **attributed** to the authenticated user and **timed** by the server's clock, in a
  folder made by the service (owner root, group the instructors, mode 0750): students
  cannot list, read, write, replace or delete anything in ``inbound/``;
* **data only**: relative names checked one by one, regular files, bounded in size and
  number (:class:`~course_lib.grader.staging.Limits`); the names the exchange writes
  itself (``timestamp.txt``, ``submission_secret.txt``, ``receipt.json``) are refused
  from the upload;
* **atomic**: the files are written into a hidden folder of ``inbound/`` and renamed into
  place at the end, so a failed upload leaves no partial submission.

:func:`collect` is the instructor's side: only folders the service made (owned by root,
with a receipt) are taken, the newest per student by the receipt's time, copied through
:func:`~course_lib.grader.staging.stage` (regular files only, no link followed); every
other entry is reported, never copied, and one bad submission never stops the others.

Examples
--------
>>> import tempfile, pathlib
>>> course = pathlib.Path(tempfile.mkdtemp())
>>> r = record(course, "ana", "hw1", {"hw1.ipynb": b"{}"}, group=None)
>>> sorted(p.name for p in (course / "inbound" / r.folder).iterdir())
['hw1.ipynb', 'receipt.json', 'submission_secret.txt', 'timestamp.txt']
>>> record(course, "ana", "hw1", {"../x": b""}, group=None).skipped
[('../x', 'a name that is a path')]
"""

from __future__ import annotations

import datetime as _dt
import grp
import json
import os
import re
import secrets
import shutil
import stat
from dataclasses import asdict, dataclass, field
from pathlib import Path, PurePosixPath

from .staging import Limits, StagingError, _bad_name, stage

__all__ = [
    "RESERVED",
    "CollectReport",
    "Receipt",
    "audit",
    "collect",
    "prepare",
    "record",
    "valid_name",
]

#: Files the exchange writes into every submission itself (never taken from an upload).
RESERVED = frozenset({"timestamp.txt", "submission_secret.txt", "receipt.json"})
#: nbgrader's timestamp format (``Exchange.timestamp_format``), always UTC here.
TIMESTAMP_FORMAT = "%Y-%m-%d %H:%M:%S.%f UTC"
#: A user or assignment name the exchange accepts: what ``useradd`` accepts by default
#: (Debian's NAME_REGEX) for users, the same plus digits first for assignments.
_USER = re.compile(r"^[a-z_][a-z0-9_-]{0,31}$")
_ASSIGNMENT = re.compile(r"^[A-Za-z0-9_][A-Za-z0-9_.-]{0,99}$")
AUDIT_LOG = "audit.log"
_LIMITS = Limits()


def valid_name(name: str, kind: str = "user") -> bool:
    """Whether ``name`` is a plain user (``kind="user"``) or assignment name.

    >>> valid_name("ana"), valid_name("Ana.Martinez"), valid_name("05_ship", "assignment")
    (True, False, True)
    """
    pattern = _USER if kind == "user" else _ASSIGNMENT
    return bool(pattern.match(name)) and "+" not in name


@dataclass
class Receipt:
    """What the exchange recorded for one submission (also ``receipt.json`` in it)."""

    student: str
    assignment: str
    timestamp: str
    folder: str
    secret: str = ""
    files: list[str] = field(default_factory=list)
    skipped: list[tuple[str, str]] = field(default_factory=list)

    def public(self) -> dict:
        """The receipt as sent back to the student (their own secret included)."""
        return asdict(self)


def _gid(group: str | None) -> int:
    """The gid of a group name (or of a number, as on Kubernetes); -1 for none."""
    if group is None:
        return -1
    return int(group) if group.isdigit() else grp.getgrnam(group).gr_gid


def prepare(course: Path, group: str | None) -> list[str]:
    """Make (or repair) a course folder of the exchange; return what was wrong.

    ``inbound`` is root's, readable by ``group`` (the instructors) only; ``outbound`` and
    ``feedback`` are the instructors' to write, others may read a release and open a
    feedback file by its (secret) name but not list feedback. Entries of ``inbound`` not
    made by the exchange (an old world-writable inbound) are reported, never trusted.
    """
    gid = _gid(group)
    root = os.geteuid() == 0
    course.mkdir(parents=True, exist_ok=True)
    os.chown(course, 0 if root else -1, -1)
    course.chmod(0o755)
    found = []
    for name, mode in (("inbound", 0o750), ("outbound", 0o2775), ("feedback", 0o2771)):
        d = course / name
        if d.is_symlink() or (d.exists() and not d.is_dir()):
            found.append(f"{d}: not a folder, moved aside")
            d.rename(course / f".{name}-unsafe-{secrets.token_hex(4)}")
        d.mkdir(exist_ok=True)
        # not root (the hub's pod on Kubernetes): the group too, the service being a
        # member of the instructors' group (a supplemental gid of its pod)
        os.chown(d, 0 if root else -1, gid)
        d.chmod(mode)
    log = course / AUDIT_LOG  # the instructors read what the service refused
    if log.is_symlink() or (log.exists() and not log.is_file()):
        log.rename(course / f".{AUDIT_LOG}-unsafe-{secrets.token_hex(4)}")
    os.close(os.open(log, os.O_WRONLY | os.O_CREAT | os.O_APPEND | os.O_NOFOLLOW, 0o640))
    os.chown(log, 0 if root else -1, gid)
    log.chmod(0o640)
    for entry in sorted((course / "inbound").iterdir()):
        why = _not_ours(entry, _service_uids(course / "inbound"))
        if why:
            found.append(f"inbound/{entry.name}: {why} (ignored by collect)")
    return found


def _service_uids(inbound: Path) -> set[int]:
    """Who may own a submission: root, and the owner of ``inbound/`` (the exchange
    service made it: root on one machine, the hub pod's uid on Kubernetes)."""
    return {0, inbound.lstat().st_uid}


def _not_ours(entry: Path, service: set[int]) -> str | None:
    st = entry.lstat()
    if entry.name.startswith("."):
        return None  # the service's own work folders
    if not stat.S_ISDIR(st.st_mode):
        return "not a folder made by the exchange"
    if st.st_uid not in service:
        return f"made by uid {st.st_uid}, not by the exchange"
    if not (entry / "receipt.json").is_file() or (entry / "receipt.json").is_symlink():
        return "no receipt of the exchange"
    return None


def audit(course: Path, event: str, **details) -> None:
    """One line (JSON) in the course's audit log, readable by the instructors."""
    line = {"time": now(), "event": event, **details}
    log = course / AUDIT_LOG
    fd = os.open(log, os.O_WRONLY | os.O_APPEND | os.O_CREAT | os.O_NOFOLLOW, 0o640)
    with os.fdopen(fd, "a", encoding="utf-8") as fh:
        fh.write(json.dumps(line, sort_keys=True) + "\n")


def now() -> str:
    """The server's time, in nbgrader's format."""
    return _dt.datetime.now(_dt.UTC).strftime(TIMESTAMP_FORMAT)


def _check_path(rel: str, limits: Limits) -> str | None:
    """Why an uploaded relative path is refused, or None."""
    if not rel or rel.startswith("/") or "\\" in rel or "\0" in rel:
        return "a name that is a path"
    parts = PurePosixPath(rel).parts
    if any(p in {".", ".."} for p in rel.split("/")):
        return "a name that is a path"
    for p in parts:
        why = _bad_name(p)
        if why:
            return why
    if len(parts) - 1 > limits.max_depth:
        return "deeper than the limit"
    if len(parts) == 1 and parts[0] in RESERVED:
        return "a name the exchange writes itself"
    return None


def record(
    course: Path,
    student: str,
    assignment: str,
    files: dict[str, bytes],
    *,
    group: str | None,
    limits: Limits = _LIMITS,
    timestamp: str | None = None,
) -> Receipt:
    """Store one submission of ``student`` (already authenticated by the caller).

    Parameters
    ----------
    course : Path
        The course's folder of the exchange (``<exchange>/<course id>``).
    student, assignment : str
        The authenticated user and the assignment (checked by :func:`valid_name`).
    files : dict of str to bytes
        Relative ``/``-separated path to content. Refused entries are listed in the
        receipt's ``skipped``, never written.
    group : str or None
        The instructors' group, owner group of the stored submission.
    limits : Limits
        Size, count and depth bounds (those of staging).
    timestamp : str, optional
        For tests only; the service always uses :func:`now`.
    """
    if not valid_name(student):
        raise ValueError(f"student must be a plain user name, got {student!r}")
    if not valid_name(assignment, "assignment"):
        raise ValueError(f"assignment must be a plain name, got {assignment!r}")
    inbound = course / "inbound"
    inbound.mkdir(parents=True, exist_ok=True)
    ts = timestamp or now()
    receipt = Receipt(student, assignment, ts, "", secrets.token_hex(64))
    work = inbound / f".upload-{secrets.token_hex(8)}"
    os.mkdir(work, 0o700)
    total = 0
    try:
        for rel in sorted(files):
            data = files[rel]
            why = _check_path(rel, limits)
            if why is None and len(data) > limits.max_file_bytes:
                why = f"larger than {limits.max_file_bytes} bytes"
            if why is None and len(receipt.files) >= limits.max_files:
                why = f"more than {limits.max_files} files"
            if why is None and total + len(data) > limits.max_total_bytes:
                why = f"more than {limits.max_total_bytes} bytes in all"
            target = work.joinpath(*PurePosixPath(rel).parts)
            if why is None:
                try:
                    target.parent.mkdir(parents=True, exist_ok=True)
                    flags = os.O_WRONLY | os.O_CREAT | os.O_EXCL | os.O_NOFOLLOW
                    fd = os.open(target, flags, 0o640)
                except OSError as exc:  # a file and a folder of the same name
                    why = f"could not be stored ({exc.strerror})"
                else:
                    with os.fdopen(fd, "wb") as fh:
                        fh.write(data)
            if why:
                receipt.skipped.append((rel, why))
            else:
                receipt.files.append(rel)
                total += len(data)
        folder = f"{student}+{assignment}+{ts}+{secrets.token_urlsafe(6)}"
        receipt.folder = folder
        (work / "timestamp.txt").write_text(ts)
        (work / "submission_secret.txt").write_text(receipt.secret)
        (work / "receipt.json").write_text(json.dumps(receipt.public(), indent=1) + "\n")
        _own(work, _gid(group))
        os.rename(work, inbound / folder)  # the submission appears whole, or not at all
    except BaseException:
        shutil.rmtree(work, ignore_errors=True)
        raise
    return receipt


def _own(folder: Path, gid: int) -> None:
    """Folders 0750 and files 0640, group ``gid``: the instructors read, nobody else."""
    for dirpath, _dirs, filenames in os.walk(folder):
        for name in filenames:
            p = os.path.join(dirpath, name)
            os.chown(p, -1, gid)
            os.chmod(p, 0o640)
        os.chown(dirpath, -1, gid)
        os.chmod(dirpath, 0o750)


@dataclass
class CollectReport:
    """What :func:`collect` did: per student, and every entry it would not take."""

    collected: dict[str, str] = field(default_factory=dict)  # student -> timestamp
    skipped: dict[str, list[str]] = field(default_factory=dict)  # student -> lines
    failed: dict[str, str] = field(default_factory=dict)  # student (or entry) -> why
    ignored: list[str] = field(default_factory=list)  # inbound entries not the exchange's

    def lines(self) -> list[str]:
        out = [f"collected {s} ({t})" for s, t in sorted(self.collected.items())]
        out += [f"{s}: {line}" for s, ls in sorted(self.skipped.items()) for line in ls]
        out += [f"FAILED {s}: {why}" for s, why in sorted(self.failed.items())]
        out += [f"IGNORED {line}" for line in self.ignored]
        return out


def _receipts(inbound: Path, assignment: str, report: CollectReport) -> dict[str, dict]:
    """The newest receipt per student (by the server's time) among the exchange's folders."""
    newest: dict[str, dict] = {}
    service = _service_uids(inbound)
    for entry in sorted(inbound.iterdir()):
        if entry.name.startswith("."):
            continue
        why = _not_ours(entry, service)
        if why:
            report.ignored.append(f"inbound/{entry.name}: {why}")
            continue
        try:
            r = json.loads((entry / "receipt.json").read_text(encoding="utf-8"))
            student, ts = r["student"], r["timestamp"]
        except (OSError, ValueError, KeyError, TypeError) as exc:
            report.ignored.append(f"inbound/{entry.name}: unreadable receipt ({exc})")
            continue
        if r.get("assignment") != assignment:
            continue
        if not valid_name(student) or entry.name != r.get("folder"):
            report.ignored.append(f"inbound/{entry.name}: receipt does not match its folder")
            continue
        r["path"] = entry
        if student not in newest or ts > newest[student]["timestamp"]:
            newest[student] = r
    return newest


def collect(
    exchange_course: Path,
    submitted: Path,
    assignment: str,
    *,
    limits: Limits = _LIMITS,
    update: bool = True,
) -> CollectReport:
    """Copy each student's newest submission of ``assignment`` into
    ``submitted/<student>/<assignment>/`` through :func:`stage`.

    Never stops at one student: a failure is recorded in the report's ``failed`` and the
    next student is collected. Entries of ``inbound/`` the exchange did not make are in
    ``ignored`` (and in the course's audit log when the caller may write it).
    """
    report = CollectReport()
    inbound = exchange_course / "inbound"
    for student, r in sorted(_receipts(inbound, assignment, report).items()):
        dest = submitted / student / assignment
        tmp = dest.parent / f".{assignment}.collect-{secrets.token_hex(4)}"
        try:
            if dest.exists() and not update:
                continue
            old = dest / "timestamp.txt"
            if dest.exists() and old.is_file() and old.read_text().strip() >= r["timestamp"]:
                report.collected[student] = r["timestamp"]  # already the newest
                continue
            dest.parent.mkdir(parents=True, exist_ok=True)
            staged = stage(r["path"], tmp, limits)
            if staged.skipped:
                report.skipped[student] = staged.lines()
            if dest.is_symlink() or dest.is_file():
                dest.unlink()
            elif dest.exists():
                shutil.rmtree(dest)
            os.rename(tmp, dest)
            report.collected[student] = r["timestamp"]
        except (OSError, StagingError, ValueError) as exc:
            report.failed[student] = f"{type(exc).__name__}: {exc}"
            shutil.rmtree(tmp, ignore_errors=True)
    return report
