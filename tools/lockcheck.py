"""Every pinned package has a wheel for every supported Python (``make lock-check``).

For each lock (``requirements-runtime.txt``, ``requirements-dev.txt``) and each version
of :data:`VERSIONS`, pip resolves the pins for that interpreter without installing
anything (``pip install --dry-run --no-deps --only-binary=:all: --python-version V``),
so a pin that has no wheel for 3.12 or 3.13 is found on a machine that has only 3.11.
A pin that must differ between versions takes an environment marker in the lock
(``pkg==1.0; python_version < "3.13"`` and ``pkg==1.1; python_version >= "3.13"``).
"""

from __future__ import annotations

import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent  # (no nbtools: runs before the venv exists)

VERSIONS = ("3.11", "3.12", "3.13")
LOCKS = ("requirements-runtime.txt", "requirements-dev.txt")


def check(lock: str, version: str) -> str | None:
    """None if every pin of ``lock`` has a wheel for ``version``, else pip's complaint."""
    with tempfile.TemporaryDirectory() as target:
        cmd = [sys.executable, "-m", "pip", "install", "--dry-run", "-q", "--no-deps"]
        cmd += ["--only-binary=:all:", "--python-version", version, "--target", target]
        cmd += ["--disable-pip-version-check", "-r", str(ROOT / lock)]
        r = subprocess.run(cmd, capture_output=True, text=True, check=False)
    if r.returncode == 0:
        return None
    lines = [ln for ln in r.stderr.splitlines() if ln.startswith("ERROR")]
    return "\n".join(lines) or r.stderr.strip()


def main(argv: list[str]) -> int:
    versions = argv or list(VERSIONS)
    failed = 0
    for lock in LOCKS:
        for v in versions:
            problem = check(lock, v)
            print(f"{lock} on Python {v}: {'every pin has a wheel' if not problem else 'FAILED'}")
            if problem:
                print("  " + problem.replace("\n", "\n  "))
                failed += 1
    return 1 if failed else 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
