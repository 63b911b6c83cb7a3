"""Test builds made once per content and kept in ``build/`` between runs.

A costly build that many tests only read (the handout sites of the browser tests) is
made by the first test that needs it and kept under ``build/<name>/<key>/``, where the
key hashes every file the build reads (:func:`digest`). The next session with the same
key, or the other xdist worker, reads it: a file lock makes a second worker wait for the
first one's build rather than run its own, and a build is used only once it is complete
(a marker file written last; a build that raised leaves no entry, so the next session
builds, and fails, again). ``NOTEBOOK_CACHE=0`` builds afresh in every session, as
:mod:`tools.executed` does for the executions.

What a key must cover: a stale build that hides a failure is a defect, so a key errs
on the side of rebuilding (``tests/tooling/test_build_cache.py`` checks that changing a
notebook, course_lib, the renderer or the environment changes it).
"""

from __future__ import annotations

import fcntl
import hashlib
import json
import os
import shutil
import sys
import tempfile
import time
from collections.abc import Callable, Iterable, Iterator
from contextlib import contextmanager
from pathlib import Path

import nbformat

from tools import course_imports
from tools.executed import DEPENDENCIES, TOOLS, programs, reuse
from tools.nbtools import BUILD, ROOT

COMPLETE = ".complete"
SKIP = ("__pycache__", "node_modules")  # folders no key reads
# an older entry is removed once it is this old (s): a session still reading it, as when
# a test file runs while another session runs, keeps it
STALE_SECONDS = 6 * 3600


def files_under(root: Path, paths: Iterable[str]) -> list[Path]:
    """Every file of ``paths`` (relative to ``root``; a folder counts with all its files,
    ``__pycache__`` and ``node_modules`` left out), sorted; a missing path counts as none."""
    found: set[Path] = set()
    for p in paths:
        path = root / p
        if path.is_file():
            found.add(path)
        for folder, subfolders, names in os.walk(path):  # nothing when not a folder
            subfolders[:] = [d for d in subfolders if d not in SKIP]
            found.update(Path(folder) / n for n in names)
    return sorted(found)


def program(name: str) -> str:
    """Which external program a build runs (``node``, or a path such as chromium's): its
    resolved path, size and modification time, or ``absent``."""
    where = shutil.which(name)
    if where is None or not Path(where).exists():
        return f"{name}: absent"
    real = Path(where).resolve()
    st = real.stat()
    return f"{name}: {real} {st.st_size} {st.st_mtime_ns}"


def digest(root: Path, paths: Iterable[str], extra: Iterable[str] = ()) -> str:
    """The key of a build: the interpreter's version, ``COURSE_LIB_KEY``'s file when set
    (as :func:`tools.executed.environment_digest`), the name and bytes of every file of
    ``paths`` under ``root`` and the strings ``extra``."""
    h = hashlib.sha256(sys.version.encode() + b"\0")
    key = os.environ.get("COURSE_LIB_KEY")
    if key:
        h.update(b"COURSE_LIB_KEY\0" + (Path(key).read_bytes() if Path(key).exists() else b""))
    for f in files_under(root, paths):
        h.update(str(f.relative_to(root)).encode() + b"\0" + f.read_bytes() + b"\0")
    for s in extra:
        h.update(s.encode() + b"\0")
    return h.hexdigest()[:20]


def loaded_tools() -> list[str]:
    """The modules of ``tools/`` this process has imported (relative paths): after importing
    a build's entry module, the code that build runs, whatever its modules are called."""
    tools = str(ROOT / "tools") + os.sep
    found = set()
    for module in list(sys.modules.values()):
        f = getattr(module, "__file__", None)
        if isinstance(f, str) and f.startswith(tools):
            found.add(os.path.relpath(f, ROOT))
    return sorted(found)


def execution_inputs(root: Path | None = None, sources: Iterable[str] = ()) -> tuple[str, ...]:
    """What the executions of the notebooks ``sources`` (paths under ``root``: notebooks or
    folders of them) and the modules of ``tools/`` this process loaded depend on
    (:func:`tools.executed.execution_files`): the course_lib modules they can import, the
    data, the locks and the executing tools. All of course_lib when ``root`` is None, when a
    source is not a notebook (its notebooks are made while building) or when a notebook's
    imports cannot be bounded."""
    rest = tuple(DEPENDENCIES[1:]) + tuple(TOOLS)
    if root is None:
        return tuple(DEPENDENCIES) + rest
    code = [(root / t).read_text(encoding="utf-8") for t in loaded_tools() if (root / t).is_file()]
    for s in sources:
        path = root / s
        found = sorted(path.glob("*.ipynb")) if path.is_dir() else [path]
        if not found or any(f.suffix != ".ipynb" for f in found):
            return tuple(DEPENDENCIES) + rest
        for f in found:
            nb = nbformat.from_dict(json.loads(f.read_text(encoding="utf-8")))  # no validation
            code += programs(nb, frames=True)
    lib = course_imports.closure(root, code)
    if lib is None:
        return tuple(DEPENDENCIES) + rest
    return tuple(str(f.relative_to(root)) for f in lib) + rest


@contextmanager
def cached_build(name: str, key: str, build: Callable[[Path], None]) -> Iterator[Path]:
    """The folder ``build/<name>/<key>/`` made by ``build(folder)`` once per key (per
    session with ``NOTEBOOK_CACHE=0``). Readers must not write into it."""
    cache = BUILD / name
    cache.mkdir(parents=True, exist_ok=True)
    if not reuse():
        target = Path(tempfile.mkdtemp(prefix="session-", dir=cache))
        try:
            build(target)
            yield target
        finally:
            shutil.rmtree(target, ignore_errors=True)
        return
    target = cache / key
    with open(cache / "lock", "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)  # the other worker may be building it
        if not (target / COMPLETE).exists():
            for old in cache.iterdir():  # entries of older sources, not in use by now
                if old.is_dir() and time.time() - old.stat().st_mtime > STALE_SECONDS:
                    shutil.rmtree(old, ignore_errors=True)
            shutil.rmtree(target, ignore_errors=True)  # a build that stopped half-way
            target.mkdir()
            try:
                build(target)
            except BaseException:
                shutil.rmtree(target, ignore_errors=True)
                raise
            (target / COMPLETE).write_text(key)
    os.utime(target)  # in use: not stale for another session's clean-up
    yield target


# --- the handout sites of the browser tests (tests/browser/conftest.py) ------------------
# what a handout build reads besides the notebooks and the modules of tools/ it imports:
# the page template, MathJax's lock and typesetting script, the test's own build code
HANDOUT_FILES = (
    "tools/templates",
    "tools/mathjax",
    "tests/build_cache.py",
    "tests/browser/conftest.py",
)
MATHJAX_STAMP = "tools/mathjax/node_modules/.installed"


def handout_key(root: Path, sources: Iterable[str]) -> str:
    """The key of a handout site built from ``sources`` (paths under ``root``): those
    files, what their executions depend on (:func:`execution_inputs`: of course_lib, the
    modules the notebooks and the renderer can import), the renderer (every module of ``tools/``
    that building imports: :mod:`tools.handouts` and what it imports), its template and
    MathJax, and the chromium (PDFs) and node (MathJax) it runs."""
    from tools.handouts import CHROMIUM  # and the renderer's modules, for loaded_tools

    stamp = root / MATHJAX_STAMP
    installed = str(stamp.stat().st_mtime_ns) if stamp.exists() else "absent"
    # and, should a module be imported only while building, every handout module by name
    named = [str(f.relative_to(root)) for f in (root / "tools").glob("handout*.py")]
    inputs = execution_inputs(root, sources)
    paths = (*sources, *inputs, *loaded_tools(), *named, *HANDOUT_FILES)
    return digest(root, paths, [program(CHROMIUM), program("node"), f"mathjax {installed}"])
