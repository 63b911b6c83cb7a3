"""CI's entry point ``.ci/run``, with a stand-in ``make`` that records its calls.

``.ci/run`` calls the README's test command (``make test``) and runs ``make lock-check``
beside it (a network-bound check: issue 28); each failing fails CI, and the lock check's
output is printed. The stand-in ``make`` on PATH, and stand-ins for the programs that
``.ci/run`` would otherwise install (as a non-root user it installs nothing), keep the run
to a few milliseconds of shell.
"""

from __future__ import annotations

import re
import shutil
import subprocess
from pathlib import Path

import pytest

from tools.nbtools import ROOT

# make's targets: "venv", "test", "lock-check", "hub-test". The two that must overlap
# each wait (at most WAIT_S, then fail) for the other to have started: run one after the
# other, either order, they fail.
MAKE = """#!/usr/bin/env bash
here="$(dirname "$0")"
echo "$1" >> "$here/calls"
wait_for() {{
  for _ in $(seq 1 {steps}); do [ -e "$here/$1" ] && return 0; sleep 0.05; done; return 1
}}
case "$1" in
  test)       touch "$here/test-started"; wait_for lock-started || exit 7
              echo "tests said this"; exit "$(cat "$here/test-status")" ;;
  lock-check) touch "$here/lock-started"; wait_for test-started || exit 8
              echo "lock-check said this"; exit "$(cat "$here/lock-status")" ;;
  *)          exit 0 ;;
esac
"""
WAIT_S = 30  # a stand-in waits this long for the other: far more than a loaded machine takes


def _readme_test_command() -> str:
    """The test command of the README's Quick start."""
    text = (ROOT / "README.md").read_text(encoding="utf-8")
    block = re.search(r"## Quick start.*?```bash\n(.*?)```", text, re.S)
    assert block, "README has no Quick start block"
    (line,) = [ln for ln in block.group(1).splitlines() if ln.startswith("make test")]
    return line.split("#")[0].split()[1]


def _run(
    tmp_path: Path, test_status: int, lock_status: int
) -> tuple[subprocess.CompletedProcess, list[str]]:
    repo = tmp_path / "repo"
    (repo / ".ci").mkdir(parents=True)
    shutil.copy(ROOT / ".ci" / "run", repo / ".ci" / "run")
    bin_ = tmp_path / "bin"
    bin_.mkdir()
    (bin_ / "make").write_text(MAKE.format(steps=int(WAIT_S / 0.05)))
    # non-root (nothing installed), and every program .ci/run looks for present
    (bin_ / "id").write_text("#!/bin/sh\necho 1000\n")
    for name in ("chromium", "pdftotext", "node", "npm", "bwrap", "apt-get"):
        (bin_ / name).write_text("#!/bin/sh\nexit 0\n")
    for f in bin_.iterdir():
        f.chmod(0o755)
    (bin_ / "test-status").write_text(str(test_status))
    (bin_ / "lock-status").write_text(str(lock_status))
    path = f"{bin_}:/usr/bin:/bin"
    r = subprocess.run(
        ["bash", str(repo / ".ci" / "run")],
        env={"PATH": path, "HOME": str(tmp_path)},
        capture_output=True,
        text=True,
        timeout=4 * WAIT_S,
    )
    calls = (bin_ / "calls").read_text().split() if (bin_ / "calls").exists() else []
    return r, calls


def test_ci_runs_the_readme_test_command_beside_the_lock_check(tmp_path):
    r, calls = _run(tmp_path, 0, 0)
    assert r.returncode == 0, r.stdout + r.stderr
    assert _readme_test_command() == "test"
    assert sorted(calls) == ["lock-check", "test", "venv"]  # not root: no hub-test
    assert calls[0] == "venv"  # before either: lock-check's pip is not being installed
    assert "tests said this" in r.stdout and "lock-check said this" in r.stdout


@pytest.mark.parametrize("test_status, lock_status", [(2, 0), (0, 2), (2, 2)])
def test_either_failing_fails_ci_and_says_which(tmp_path, test_status, lock_status):
    r, calls = _run(tmp_path, test_status, lock_status)
    assert r.returncode != 0
    assert "lock-check said this" in r.stdout  # the check's output, printed either way
    assert ("make lock-check FAILED" in r.stdout) == bool(lock_status)
    assert ("make test FAILED" in r.stdout) == bool(test_status)
