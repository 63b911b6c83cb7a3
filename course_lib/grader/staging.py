"""Stage a submission: copy its regular files, and nothing else, into a fresh folder.

A submission is data written by a student (or by the student's code at grading time).
Nothing in it is followed or trusted: symbolic links, hard links, FIFOs, sockets and
devices are dropped, as are names that are not plain printable text, files over the
size bound and entries past the count or depth bound. Every dropped entry is reported
with its reason, so that the instructor and the student can see it.

The walk never follows a link: directories are walked through file descriptors
(:func:`os.fwalk` without ``follow_symlinks``), each file is opened relative to its
directory with ``O_NOFOLLOW | O_NONBLOCK`` and checked again after opening
(``fstat``: a regular file, one link, the inode that was listed), so a link swapped in
between the listing and the open is refused too. The destination must not exist; it
is created with mode 0700 and every file with ``O_EXCL``.

Examples
--------
>>> import tempfile, pathlib, os
>>> src = pathlib.Path(tempfile.mkdtemp())
>>> _ = (src / "hw.ipynb").write_text("{}")
>>> os.symlink("/etc/passwd", src / "leak.txt")
>>> report = stage(src, src.parent / (src.name + "-staged"))
>>> report.copied
['hw.ipynb']
>>> report.skipped
[('leak.txt', 'a symbolic link (not followed)')]
"""

from __future__ import annotations

import os
import stat
import unicodedata
from collections.abc import Generator
from dataclasses import dataclass, field
from pathlib import Path

__all__ = ["Limits", "StageReport", "StagingError", "open_listed", "stage", "walk"]

_CHUNK = 1 << 20


class StagingError(RuntimeError):
    """The submission cannot be staged at all (its root is not a plain folder)."""


@dataclass(frozen=True)
class Limits:
    """Bounds on what one submission may hold.

    Parameters
    ----------
    max_file_bytes : int
        Largest file kept (bytes); a larger one is dropped. Default 20 MB.
    max_files : int
        Most files kept; later ones (in sorted walk order) are dropped. Default 100.
    max_total_bytes : int
        Most bytes kept in all. Default 50 MB.
    max_depth : int
        Deepest folder level walked (the submission's root is level 0). Default 4.
    """

    max_file_bytes: int = 20 * 1024 * 1024
    max_files: int = 100
    max_total_bytes: int = 50 * 1024 * 1024
    max_depth: int = 4


@dataclass
class StageReport:
    """What :func:`stage` kept and what it dropped.

    Attributes
    ----------
    copied : list of str
        Relative paths of the files copied (``/``-separated).
    skipped : list of (str, str)
        Relative path of each dropped entry and the reason.
    """

    copied: list[str] = field(default_factory=list)
    skipped: list[tuple[str, str]] = field(default_factory=list)

    def lines(self) -> list[str]:
        """One human-readable line per dropped entry, for reports and feedback."""
        return [f"{path}: not graded, {why}" for path, why in self.skipped]


def _bad_name(name: str) -> str | None:
    """Why a file or folder name is refused, or None for a plain printable name."""
    if name in {".", ".."} or "/" in name or "\\" in name:
        return "a name that is a path"
    if len(name.encode("utf-8", "surrogateescape")) > 255:
        return "a name longer than 255 bytes"
    try:
        name.encode("utf-8")
    except UnicodeEncodeError:
        return "a name that is not valid UTF-8"
    if any(unicodedata.category(ch)[0] == "C" for ch in name):
        return "a name with control characters"
    return None


def _kind(mode: int) -> str:
    if stat.S_ISLNK(mode):
        return "a symbolic link (not followed)"
    if stat.S_ISFIFO(mode):
        return "a FIFO"
    if stat.S_ISSOCK(mode):
        return "a socket"
    if stat.S_ISBLK(mode) or stat.S_ISCHR(mode):
        return "a device"
    return "not a regular file"


def open_listed(dir_fd: int, name: str, listed: os.stat_result, limit: int) -> tuple[int, str]:
    """Open one listed entry of the folder ``dir_fd`` for reading, never following a
    link: (its descriptor, ""), or (-1, why it was refused): not a regular file, not
    the inode that was listed, a hard link, larger than ``limit`` bytes."""
    try:
        fd = os.open(name, os.O_RDONLY | os.O_NOFOLLOW | os.O_NONBLOCK, dir_fd=dir_fd)
    except OSError as exc:
        return -1, f"could not be opened ({exc.strerror})"
    st = os.fstat(fd)
    why = ""
    if not stat.S_ISREG(st.st_mode):
        why = _kind(st.st_mode)
    elif (st.st_dev, st.st_ino) != (listed.st_dev, listed.st_ino):
        why = "changed while it was being staged"
    elif st.st_nlink != 1:
        why = "a hard link (a file with several names)"
    elif st.st_size > limit:
        why = f"larger than {limit} bytes"
    if why:
        os.close(fd)
        return -1, why
    return fd, ""


def _copy_one(fd: int, out: Path, limit: int) -> str | None:
    """Copy the open file ``fd`` into the new file ``out``; return why it was refused
    (it grew past ``limit`` bytes while it was copied), or None when copied."""
    wfd = os.open(out, os.O_WRONLY | os.O_CREAT | os.O_EXCL | os.O_NOFOLLOW, 0o600)
    with os.fdopen(wfd, "wb") as dst:
        copied = 0
        while chunk := os.read(fd, _CHUNK):
            copied += len(chunk)
            if copied > limit:  # grew after fstat
                dst.close()
                out.unlink()
                return f"larger than {limit} bytes"
            dst.write(chunk)
    return None


def _root_fd(src: Path) -> int:
    try:
        fd = os.open(src, os.O_RDONLY | os.O_DIRECTORY | os.O_NOFOLLOW)
    except OSError as exc:
        raise StagingError(
            f"submission folder {src.name!r} is not a plain folder: {exc.strerror}"
        ) from exc
    return fd


def stage(
    src: str | os.PathLike[str], dst: str | os.PathLike[str], limits: Limits = Limits()
) -> StageReport:
    """Copy the regular files of the folder ``src`` into the new folder ``dst``.

    Parameters
    ----------
    src : path
        The submission's folder. It must itself be a folder, not a link to one.
    dst : path
        The staging folder; must not exist (it is created, mode 0700). Its parent
        must exist.
    limits : Limits
        Size, count and depth bounds.

    Returns
    -------
    StageReport
        The files copied and the entries dropped, each with its reason.

    Raises
    ------
    StagingError
        When ``src`` is not a plain folder (missing, a link, a file).
    FileExistsError
        When ``dst`` exists already.
    """
    src, dst = Path(src), Path(dst)
    os.close(_root_fd(src))  # refuse a link or a non-folder before walking
    os.mkdir(dst, 0o700)
    report = StageReport()
    for where, fd, _size in walk(src, limits, report):
        if fd < 0:
            os.mkdir(dst / where, 0o700)
            continue
        try:
            why = _copy_one(fd, dst / where, limits.max_file_bytes)
        finally:
            os.close(fd)
        if why:
            report.skipped.append((where, why))
        else:
            report.copied.append(where)
    return report


def walk(
    src: Path, limits: Limits, report: StageReport
) -> Generator[tuple[str, int, int], None, None]:
    """The entries of the folder ``src`` that :func:`stage` keeps, never following a
    link: (relative path, -1, 0) for each folder (before its entries), and (relative
    path, an open descriptor, its size) for each regular file within ``limits`` (the
    caller closes it, and appends the path to ``report.copied`` if it keeps the file:
    the count and total bounds count those). Each entry dropped is appended to
    ``report.skipped`` with its reason."""
    total = 0
    # fwalk lists a link to a folder among the folders (and never enters it): the
    # folder loop drops it.
    for dirpath, dirnames, filenames, dir_fd in os.fwalk(src, follow_symlinks=False):
        rel = Path(dirpath).relative_to(src)
        depth = len(rel.parts)
        for name in sorted(dirnames):
            st = os.stat(name, dir_fd=dir_fd, follow_symlinks=False)
            why = _bad_name(name) or (None if stat.S_ISDIR(st.st_mode) else _kind(st.st_mode))
            if why is None and depth + 1 > limits.max_depth:
                why = "deeper than the limit"
            if why:
                dirnames.remove(name)
                report.skipped.append(((rel / name).as_posix(), why))
        dirnames.sort()
        for name in dirnames:
            yield (rel / name).as_posix(), -1, 0
        for name in sorted(filenames):
            where = (rel / name).as_posix()
            listed = os.stat(name, dir_fd=dir_fd, follow_symlinks=False)
            why = _bad_name(name)
            if why is None and not stat.S_ISREG(listed.st_mode):
                why = _kind(listed.st_mode)
            if why is None and len(report.copied) >= limits.max_files:
                why = f"more than {limits.max_files} files"
            if why is None and total + listed.st_size > limits.max_total_bytes:
                why = f"more than {limits.max_total_bytes} bytes in all"
            fd = -1
            if why is None:
                fd, why = open_listed(dir_fd, name, listed, limits.max_file_bytes)
            if why:
                report.skipped.append((where, why))
                continue
            yield where, fd, listed.st_size
            if report.copied[-1:] == [where]:
                total += listed.st_size
