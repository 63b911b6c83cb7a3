"""What the grading kernel writes after the notebook's last cell is not kept.

The method tests' last step (:meth:`course_lib.grader.outputs.CappedExecute.run_later`)
sends hidden inputs into the kernel, whose working folder is the autograded folder
(``autograded/<student>/<assignment>/``). The student's function, a thread it started,
or an ``atexit`` handler can write those inputs into files there. In the sandbox that
folder is a bounded tmpfs with copies of the submitted files, which ends with the
kernel (:func:`course_lib.grader.sandbox.given_files`): nothing reaches the disk, and
this finds nothing to remove. Without it (``--no-sandbox``) the folder is
recorded just before the last step (:func:`snapshot`: each entry's inode, size, times
and, within a budget, content hash), and once the kernel has ended every entry that is
new or differs is removed (:func:`remove_changed`), with a note for the report and the
feedback (which names no file). Nothing that the kernel wrote before the last step is
touched (it could hold no hidden input).

Examples
--------
>>> import tempfile
>>> top = Path(tempfile.mkdtemp())
>>> _ = (top / "kept.txt").write_text("before")
>>> _ = (top / "mine.txt").write_text("before")
>>> before = snapshot(top)
>>> _ = (top / "mine.txt").write_text("after!")
>>> (top / "sub").mkdir(); _ = (top / "sub" / "new.txt").write_text("after")
>>> remove_changed(top, before)
['mine.txt', 'sub']
>>> sorted(p.name for p in top.iterdir())
['kept.txt']
"""

from __future__ import annotations

import hashlib
import os
import stat
from pathlib import Path

__all__ = ["MAX_ENTRIES", "WHY", "remove_changed", "snapshot"]

#: the most entries recorded below the top level (a kernel that made more, in the
#: cells before, loses the rest: they count as written after the last cell)
MAX_ENTRIES = 20_000
#: the bytes hashed at most (files beyond it are compared by inode, size and times)
MAX_HASH_BYTES = 128 << 20
#: the note's words for an entry removed (the feedback shows them without its name)
WHY = "a file written after the last cell (when the hidden inputs were in the kernel)"
_DIR_FLAGS = os.O_RDONLY | os.O_DIRECTORY | os.O_NOFOLLOW


def _digest(name: str, dir_fd: int, size: int, budget: list[int]) -> str:
    if size > budget[0]:
        return ""
    budget[0] -= size
    h = hashlib.sha256()
    try:
        fd = os.open(name, os.O_RDONLY | os.O_NOFOLLOW | os.O_NONBLOCK, dir_fd=dir_fd)
    except OSError:
        return ""
    with os.fdopen(fd, "rb") as fh:
        for block in iter(lambda: fh.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def _walk(folder: Path, visit) -> None:
    """Call ``visit(rel, name, st, dir_fd)`` for each entry of ``folder``, top level
    first, never following a link; ``visit`` answers whether to descend (a folder)."""
    root = os.open(folder, _DIR_FLAGS)
    try:
        todo = [Path()]
        while todo:
            rel = todo.pop(0)
            try:
                fd = root if not rel.parts else os.open(rel, _DIR_FLAGS, dir_fd=root)
            except OSError:
                continue
            try:
                with os.scandir(fd) as listing:
                    names = sorted(e.name for e in listing)
                for name in names:
                    try:
                        st = os.stat(name, dir_fd=fd, follow_symlinks=False)
                    except OSError:
                        continue
                    if visit(rel, name, st, fd):
                        todo.append(rel / name)
            finally:
                if fd != root:
                    os.close(fd)
    finally:
        os.close(root)


def _key(st: os.stat_result) -> tuple:
    return (stat.S_IFMT(st.st_mode), st.st_ino, st.st_size, st.st_mtime_ns, st.st_ctime_ns)


def snapshot(folder: str | os.PathLike[str]) -> dict[str, tuple]:
    """{relative path: (kind, inode, size, mtime, ctime, sha256 or "")} of the entries of
    ``folder`` (all of its top level, at most :data:`MAX_ENTRIES` below it)."""
    out: dict[str, tuple] = {}
    budget = [MAX_HASH_BYTES]
    below = [0]

    def visit(rel: Path, name: str, st: os.stat_result, fd: int) -> bool:
        if rel.parts:
            below[0] += 1
            if below[0] > MAX_ENTRIES:
                return False
        regular = stat.S_ISREG(st.st_mode)
        digest = _digest(name, fd, st.st_size, budget) if regular else ""
        out[(rel / name).as_posix()] = (*_key(st), digest)
        return stat.S_ISDIR(st.st_mode)

    _walk(Path(folder), visit)
    return out


def remove_changed(folder: str | os.PathLike[str], before: dict[str, tuple]) -> list[str]:
    """Remove every entry of ``folder`` that is not in ``before`` (:func:`snapshot`) or
    differs from it (a folder that is new goes whole); returns their relative paths."""
    from .hooks import _remove_tree

    gone: list[str] = []
    budget = [MAX_HASH_BYTES]

    def visit(rel: Path, name: str, st: os.stat_result, fd: int) -> bool:
        where = (rel / name).as_posix()
        was = before.get(where, ())
        same = was[:5] == _key(st)
        if same and stat.S_ISREG(st.st_mode) and was[5]:
            same = _digest(name, fd, st.st_size, budget) in (was[5], "")
        if same:
            return stat.S_ISDIR(st.st_mode)
        if stat.S_ISDIR(st.st_mode) and was[:1] == (stat.S_IFDIR,):
            return True  # a folder of before whose list changed: its entries are judged
        if stat.S_ISDIR(st.st_mode):
            _remove_tree(fd, name)
        else:
            os.unlink(name, dir_fd=fd)
        gone.append(where)
        return False

    _walk(Path(folder), visit)
    return gone
