"""course_lib.grader.staging: only regular files of the submission are staged."""

from __future__ import annotations

import hashlib
import os
from pathlib import Path

import pytest

from course_lib.grader.staging import Limits, StagingError, stage


def _digest(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


@pytest.fixture
def outside(tmp_path: Path) -> Path:
    secret = tmp_path / "instructor" / "gradebook.db"
    secret.parent.mkdir()
    secret.write_text("every student's score")
    return secret


def test_hostile_entries_are_dropped_and_nothing_outside_changes(
    tmp_path: Path, outside: Path
) -> None:
    before = _digest(outside)
    src = tmp_path / "sub"
    (src / "data").mkdir(parents=True)
    (src / "hw.ipynb").write_text('{"cells": []}')
    (src / "data" / "mine.csv").write_text("1,2\n")
    os.symlink(outside, src / "leak_gb.txt")
    os.symlink(outside.parent, src / "leak_dir")
    os.symlink("../../..", src / "data" / "up")
    os.link(outside, src / "hard.txt")
    os.mkfifo(src / "pipe")
    (src / "bad\nname.txt").write_text("x")
    (src / "big.bin").write_bytes(b"0" * 2048)
    report = stage(src, tmp_path / "staged", Limits(max_file_bytes=1024))
    assert sorted(report.copied) == ["data/mine.csv", "hw.ipynb"]
    reasons = dict(report.skipped)
    assert reasons["leak_gb.txt"].startswith("a symbolic link")
    assert reasons["leak_dir"].startswith("a symbolic link")
    assert reasons["data/up"].startswith("a symbolic link")
    assert reasons["hard.txt"].startswith("a hard link")
    assert reasons["pipe"] == "a FIFO"
    assert "control characters" in reasons["bad\nname.txt"]
    assert "larger than 1024" in reasons["big.bin"]
    staged = sorted(
        p.relative_to(tmp_path / "staged").as_posix() for p in (tmp_path / "staged").rglob("*")
    )
    assert staged == ["data", "data/mine.csv", "hw.ipynb"]
    assert not any(p.is_symlink() for p in (tmp_path / "staged").rglob("*"))
    assert _digest(outside) == before
    assert all(
        line.endswith(why) for line, (_, why) in zip(report.lines(), report.skipped, strict=True)
    )


def test_counts_depth_and_root(tmp_path: Path, outside: Path) -> None:
    src = tmp_path / "sub"
    deep = src / "a" / "b" / "c"
    deep.mkdir(parents=True)
    (deep / "f.txt").write_text("deep")
    for i in range(5):
        (src / f"f{i}.txt").write_text(str(i))
    report = stage(src, tmp_path / "out", Limits(max_files=3, max_depth=2))
    assert len(report.copied) == 3
    assert ("a/b/c", "deeper than the limit") in report.skipped
    assert sum("more than 3 files" in why for _, why in report.skipped) == 2
    link = tmp_path / "link"
    os.symlink(src, link)
    with pytest.raises(StagingError, match="not a plain folder"):
        stage(link, tmp_path / "out2")
    with pytest.raises(FileExistsError):
        stage(src, tmp_path / "out")
