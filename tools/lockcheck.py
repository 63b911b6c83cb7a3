"""Every pinned package has a wheel for every supported Python (``make lock-check``).

For each lock (``requirements-runtime.txt``, ``requirements-dev.txt``) and each version
of :data:`VERSIONS` (the oldest release of each: ``3.11`` is 3.11.0), pip resolves the
pins for that interpreter without installing anything (``pip install --dry-run
--no-deps --only-binary=:all: --python-version V``), so a pin that has no wheel for 3.12
or 3.13, or that needs a later 3.11 than 3.11.0, is found on a machine with one Python.

A pin that must differ between versions has an environment marker in the lock. pip
evaluates a requirement's marker against the interpreter that runs it, not the
``--python-version`` it resolves for, so the check evaluates the markers itself (for
version V) and gives pip the pins that apply to V, markers removed.

``make lock`` writes the markers (``python -m tools.lockcheck markers LOCK IN...``): a
line of a ``.in`` file such as ``soupsieve==2.10; python_full_version < "3.11.5"`` goes
into the lock as it is, and the pin the lock's interpreter resolved for that package
gets the other side, ``; python_full_version >= "3.11.5"``.
"""

from __future__ import annotations

import re
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent  # (no nbtools: runs before the venv exists)
VERSIONS = ("3.11", "3.12", "3.13")
LOCKS = ("requirements-runtime.txt", "requirements-dev.txt")
BELOW = re.compile(r'^([A-Za-z0-9_.\-]+)==\S+\s*;\s*python_full_version\s*<\s*"([\d.]+)"\s*$')


def _markers():
    try:
        from packaging import markers
    except ImportError:  # a bare interpreter: pip's own copy
        from pip._vendor.packaging import markers
    return markers


def environment(version: str) -> dict[str, str]:
    """The marker environment of CPython ``version`` on this platform."""
    default_environment = _markers().default_environment

    full = version if version.count(".") == 2 else f"{version}.0"
    env = default_environment()
    env.update(python_version=".".join(full.split(".")[:2]), python_full_version=full)
    env.update(implementation_version=full)
    return env


def pins_for(lock: Path, version: str) -> list[str]:
    """The pins of ``lock`` (and the locks it includes with ``-r``) that apply to
    ``version``, markers removed."""
    Marker = _markers().Marker
    out: list[str] = []
    for raw in lock.read_text().splitlines():
        line = raw.split(" #")[0].strip()
        if not line or line.startswith("#"):
            continue
        if line.startswith("-r "):
            out += pins_for(lock.parent / line[3:].strip(), version)
            continue
        pin, _, marker = line.partition(";")
        if not marker.strip() or Marker(marker.strip()).evaluate(environment(version)):
            out.append(pin.strip())
    return out


def check(lock: str, version: str) -> str | None:
    """None if every pin of ``lock`` has a wheel for ``version``, else pip's complaint."""
    with tempfile.TemporaryDirectory() as tmp:
        pins = Path(tmp) / "pins.txt"
        pins.write_text("\n".join(pins_for(ROOT / lock, version)) + "\n")
        cmd = [sys.executable, "-m", "pip", "install", "--dry-run", "-q", "--no-deps"]
        cmd += ["--only-binary=:all:", "--python-version", version]
        cmd += ["--target", str(Path(tmp) / "target"), "--disable-pip-version-check"]
        r = subprocess.run([*cmd, "-r", str(pins)], capture_output=True, text=True, check=False)
    if r.returncode == 0:
        return None
    lines = [ln for ln in r.stderr.splitlines() if ln.startswith("ERROR")]
    return "\n".join(lines[-2:]) or r.stderr.strip()


def add_markers(lock: Path, sources: list[Path]) -> None:
    """Put the ``.in`` files' ``python_full_version <`` pins into ``lock``, and the other
    side of each marker on the lock's own pin of that package."""
    below = {}
    for src in sources:
        for raw in src.read_text().splitlines():
            m = BELOW.match(raw.split(" #")[0].strip())
            if m:
                below[m.group(1).lower()] = (raw.split(" #")[0].strip(), m.group(2))
    lines = []
    for line in lock.read_text().splitlines():
        name = line.split("==")[0].strip().lower()
        if name in below and "==" in line and ";" not in line:
            pin, version = below.pop(name)
            lines += [f'{line}; python_full_version >= "{version}"', pin]
        else:
            lines.append(line)
    if below:
        raise SystemExit(f"{lock.name}: the lock pins none of {sorted(below)}")
    lock.write_text("\n".join(lines) + "\n")


def main(argv: list[str]) -> int:
    if argv[:1] == ["markers"]:
        add_markers(Path(argv[1]), [Path(a) for a in argv[2:]])
        return 0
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
