"""The hub's single-user environment, built so that a half-built one is never used.

``python -m tools.hub venv`` (tools/hub.py) installs the runtime lock and the hub's pins
into an environment of their own, keyed on the lock files' hash, then the course_lib
wheel and the course's settings on top::

    build/hub/venv -> envs/<lock hash>/      (a symlink, switched atomically)
    build/hub/envs/<lock hash>/.locks-installed   the locks are in (the hash)
    build/hub/envs/<lock hash>/.hub-installed     everything is in (tools.hub's digest)

* **A changed lock** gets a new environment: nothing of the old lock stays installed
  (pip over an old environment would keep packages the new lock dropped).
* **An interrupted build** leaves an environment without its stamp, which is never used:
  the next build removes it and starts again. An environment cannot be built in a
  temporary folder and renamed into place (its scripts name their interpreter by its
  path), so the stamp marks completion and ``venv`` is switched only after it.
* **The wheel step** (course_lib, settings) removes ``.hub-installed`` first and writes
  it last, so an interrupted one is redone, on the same locked environment.
* The environment ``venv`` pointed to before a switch is kept (a running hub may use it);
  older ones are removed.

>>> import pathlib, tempfile
>>> d = pathlib.Path(tempfile.mkdtemp())
>>> _ = (d / "lock.txt").write_text("numpy==2.3.4\\n")
>>> a = lock_digest([d / "lock.txt"], "/usr/bin/python3.11")
>>> _ = (d / "lock.txt").write_text("numpy==2.3.5\\n")
>>> a == lock_digest([d / "lock.txt"], "/usr/bin/python3.11")
False
"""

from __future__ import annotations

import hashlib
import os
import shutil
from collections.abc import Callable, Sequence
from pathlib import Path

#: pip itself, pinned (the lock is installed by this pip).
PIP = "pip==26.3"
LOCKS_STAMP = ".locks-installed"
STAMP = ".hub-installed"

Runner = Callable[[list], None]


def lock_digest(requirements: Sequence[Path], python: str) -> str:
    """The hash of what the locked part of the environment is made from: the requirement
    files (names and contents, in order), the interpreter and pip's pin."""
    h = hashlib.sha256(f"{python}\0{PIP}\0".encode())
    for f in requirements:
        h.update(f.name.encode() + b"\0" + f.read_bytes() + b"\0")
    return h.hexdigest()


def envs_dir(venv: Path) -> Path:
    """Where the environments behind the link ``venv`` live."""
    return venv.parent / "envs"


def _stamped(stamp: Path, digest: str) -> bool:
    return stamp.is_file() and stamp.read_text().strip() == digest


def locked_env(venv: Path, python: str, requirements: Sequence[Path], run: Runner) -> Path:
    """The complete environment of these requirement files: reused if its stamp says it
    is complete, else (never built, or a build was interrupted) built afresh."""
    digest = lock_digest(requirements, python)
    env = envs_dir(venv) / digest[:16]
    if _stamped(env / LOCKS_STAMP, digest):
        return env
    if env.exists() or env.is_symlink():
        print(f"{env}: an unfinished build (no {LOCKS_STAMP}): removed, building it again")
        _remove(env)
    env.parent.mkdir(parents=True, exist_ok=True)
    run([python, "-m", "venv", env])
    py = env / "bin" / "python"
    run([py, "-m", "pip", "install", "--quiet", PIP])
    reqs = [a for f in requirements for a in ("-r", f)]
    run([py, "-m", "pip", "install", "--quiet", *reqs])
    (env / LOCKS_STAMP).write_text(digest + "\n")
    return env


def is_complete(venv: Path, digest: str) -> bool:
    """Whether ``venv`` is an environment whose last build finished with ``digest``."""
    return _stamped(venv / STAMP, digest)


def begin(env: Path) -> None:
    """Before changing ``env`` (the wheel, settings): it is not complete until :func:`finish`."""
    (env / STAMP).unlink(missing_ok=True)


def finish(env: Path, venv: Path, digest: str) -> None:
    """Stamp ``env`` complete, point ``venv`` at it, remove environments no longer used."""
    (env / STAMP).write_text(digest + "\n")
    previous = switch(venv, env)
    keep = {env.resolve()} | ({previous.resolve()} if previous else set())
    for other in sorted(envs_dir(venv).iterdir()):
        if other.resolve() not in keep:
            print(f"removing the environment {other} (neither current nor previous)")
            _remove(other)


def switch(venv: Path, env: Path) -> Path | None:
    """Point the link ``venv`` at ``env`` atomically; returns its previous target. A real
    folder at ``venv`` (an environment built in place, before this layout) is removed."""
    previous = None
    if venv.is_symlink():
        previous = venv.parent / os.readlink(venv)
        if previous.resolve() == env.resolve():
            return previous
    elif venv.exists():
        print(f"{venv}: an environment of the old layout (built in place): removed")
        _remove(venv)
    tmp = venv.with_name(f".{venv.name}.link")
    tmp.unlink(missing_ok=True)
    tmp.symlink_to(os.path.relpath(env, venv.parent))
    os.replace(tmp, venv)
    return previous if previous is not None and previous.exists() else None


def _remove(path: Path) -> None:
    if path.is_symlink() or path.is_file():
        path.unlink()
    else:
        shutil.rmtree(path)
