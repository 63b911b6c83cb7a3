"""Execute once, check many times: one execution of a notebook, shared by every check.

Strict nbval (:mod:`tools.nbval_executed`), the stored-outputs check (``make regen``
leaves no diff), the handout build and the grading tests all look at the same
execution of a notebook: :func:`executed` runs it once in a fresh kernel (with its
slider frames rendered at the end, in the same kernel, for the handouts) and keeps the
result in ``build/executed/`` under a key made of everything the execution depends on:

* the notebook's program: the source and tags of its code cells (not its outputs, so
  ``make regen`` does not change the key, and not its markdown);
* the modules of ``course_lib`` the program can import, directly or through each other
  (:mod:`tools.course_imports`: conservative, and checked after every execution against
  the modules the kernel loaded), the data (``data/``), the locks
  (``requirements-*.txt``), the tools that execute (this module,
  :mod:`tools.course_imports` and :mod:`tools.nbtools`) and the interpreter's version;
  ``COURSE_LIB_KEY``'s file when it is set. A change to a course_lib module that a
  notebook cannot import keeps that notebook's execution.

A second request with the same key, in the same test run or a later one, reads the file;
``NOTEBOOK_CACHE=0`` turns the reuse off (every request executes again), and a notebook
outside the repository (a test's temporary folder) is always executed afresh. Test workers
share the folder: a file lock per notebook makes the second worker wait for the first
one's execution rather than run its own.
"""

from __future__ import annotations

import fcntl
import hashlib
import json
import os
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import nbformat

from . import course_imports
from .nbtools import BUILD, ROOT, cell_timeout, execute, normalise, read

CACHE = BUILD / "executed"  # NOTEBOOK_CACHE_DIR overrides it (the benchmark's fresh runs)
# The frames cell renders every slider position at once (05: 8 s idle, over 120 s on the
# loaded machine): it has this many times the limit of a notebook cell.
FRAMES_TIMEOUT_FACTOR = 5
FRAMES_MIME = "application/x-handout-slider-frames+json"
FRAMES_CELL = f"""\
import json as _json, time as _time
from IPython.display import display as _display
from course_lib.notebook import slider_frames as _slider_frames
_t0 = _time.perf_counter()
_frames = _slider_frames()
_frames = {{"sliders": _frames, "seconds": _time.perf_counter() - _t0}}
_display({{"{FRAMES_MIME}": _json.dumps(_frames)}}, raw=True)
"""
# The last cell of every execution: which modules of course_lib the kernel loaded (their
# files), to check that the key covered them (executed() refuses an execution it did not).
MODULES_MIME = "application/x-course-lib-modules+json"
MODULES_CELL = f"""\
import json as _json, sys as _sys
from IPython.display import display as _display
_display({{"{MODULES_MIME}": _json.dumps(sorted(
    _m.__file__ for _n, _m in list(_sys.modules.items())
    if _n.split(".")[0] == "course_lib" and getattr(_m, "__file__", None)
))}}, raw=True)
"""
# What an execution depends on besides the notebook (relative to the repository):
# course_lib is narrowed to the modules the program can import (execution_files).
DEPENDENCIES = ("course_lib", "data", "requirements-runtime.txt", "requirements-dev.txt")
TOOLS = ("tools/executed.py", "tools/course_imports.py", "tools/nbtools.py")


@dataclass
class Execution:
    """One execution: the normalised notebook (what ``make regen`` stores), the frames of
    its ``handout_slider`` calls (in call order), its wall time in seconds (of the run
    that made it) and whether this request read it from ``build/executed/``."""

    notebook: nbformat.NotebookNode
    frames: list[dict]
    seconds: float
    cached: bool = False
    modules: list[str] | None = None  # the course_lib files the kernel loaded (this run)

    def errors(self) -> list[str]:
        """``"cell N: Name: message"`` for every error output of a cell not tagged
        ``raises-exception``."""
        out = []
        for i, cell in enumerate(self.notebook.cells):
            if "raises-exception" in cell.get("metadata", {}).get("tags", []):
                continue
            for o in cell.get("outputs", []):
                if o.get("output_type") == "error":
                    out.append(f"cell {i}: {o['ename']}: {o['evalue']}")
        return out


def _files(paths: tuple[str, ...]) -> list[Path]:
    found = []
    for p in paths:
        path = ROOT / p
        if path.is_dir():
            found += [f for f in path.rglob("*") if f.is_file() and "__pycache__" not in f.parts]
        elif path.exists():
            found.append(path)
    return sorted(found)


def programs(nb: nbformat.NotebookNode, frames: bool) -> list[str]:
    """The code a kernel runs for ``nb``: its code cells and the cells appended to them."""
    code = [c.source for c in nb.cells if c.cell_type == "code"]
    return [*code, *([FRAMES_CELL] if frames else []), MODULES_CELL]


def execution_files(nb: nbformat.NotebookNode | None = None, frames: bool = True) -> list[Path]:
    """The files an execution of ``nb`` depends on besides its code: the course_lib modules
    it can import (all of course_lib when ``nb`` is None or its imports cannot be bounded),
    the data, the locks and the executing tools."""
    others = _files(DEPENDENCIES[1:] + TOOLS)
    lib = None if nb is None else course_imports.closure(ROOT, programs(nb, frames))
    return sorted((_files(DEPENDENCIES[:1]) if lib is None else lib) + others)


def environment_digest(nb: nbformat.NotebookNode | None = None, frames: bool = True) -> str:
    """The hash of everything an execution of ``nb`` depends on besides its code
    (:func:`execution_files`; with ``nb`` None, all of course_lib)."""
    h = hashlib.sha256(sys.version.encode())
    for f in execution_files(nb, frames):
        h.update(str(f.relative_to(ROOT)).encode() + b"\0" + f.read_bytes() + b"\0")
    key = os.environ.get("COURSE_LIB_KEY")
    if key:
        h.update(b"COURSE_LIB_KEY\0" + (Path(key).read_bytes() if Path(key).exists() else b""))
    return h.hexdigest()


def program_digest(nb: nbformat.NotebookNode) -> str:
    """The hash of what a kernel runs: each code cell's source and tags, in order."""
    cells = [
        [c.source, sorted(c.get("metadata", {}).get("tags", []))]
        for c in nb.cells
        if c.cell_type == "code"
    ]
    return hashlib.sha256(json.dumps(cells).encode()).hexdigest()


def key(nb: nbformat.NotebookNode, variant: str, frames: bool) -> str:
    parts = [program_digest(nb), environment_digest(nb, frames), variant, str(frames)]
    return hashlib.sha256("\0".join(parts).encode()).hexdigest()[:20]


def reuse() -> bool:
    return os.environ.get("NOTEBOOK_CACHE", "1") not in ("0", "off", "no")


def run(
    source: nbformat.NotebookNode,
    cwd: Path,
    *,
    name: str,
    frames: bool = True,
    timeout: int | None = None,
) -> Execution:
    """Execute ``source`` in a fresh kernel in ``cwd`` (no cache): every cell, errors kept
    as outputs (as nbval does, each cell reports its own), then, with ``frames``, the
    slider frames in the same kernel. A stalled cell or a dead kernel runs the notebook
    once more (:func:`tools.nbtools.execute`)."""
    t0 = time.perf_counter()
    nb = nbformat.from_dict(json.loads(json.dumps(source)))
    if frames:
        nb.cells.append(nbformat.v4.new_code_cell(FRAMES_CELL))
    limit = cell_timeout() if timeout is None else timeout

    def per_cell(cell) -> int:
        return limit * FRAMES_TIMEOUT_FACTOR if cell.source == FRAMES_CELL else limit

    nb.cells.append(nbformat.v4.new_code_cell(MODULES_CELL))
    done = execute(nb, cwd, name=name, timeout=limit, allow_errors=True, timeout_func=per_cell)
    modules = None
    for out in done.cells.pop().outputs:
        if MODULES_MIME in out.get("data", {}):
            modules = json.loads(out["data"][MODULES_MIME])
    sliders: list[dict] = []
    if frames:
        last = done.cells.pop()
        for out in last.outputs:
            if FRAMES_MIME in out.get("data", {}):
                sliders = json.loads(out["data"][FRAMES_MIME])["sliders"]
    return Execution(normalise(done), sliders, time.perf_counter() - t0, modules=modules)


class KeyMissedModule(RuntimeError):
    """An execution loaded a course_lib module that its key does not cover."""


def check_key_covers(result: Execution, source: nbformat.NotebookNode, frames: bool) -> None:
    """Raise :class:`KeyMissedModule` when the kernel loaded a course_lib file that
    :func:`execution_files` left out of the key (a stale execution could then be reused)."""
    if result.modules is None:
        return  # the kernel died before the last cell: its errors are the outputs
    covered = {str(f.resolve()) for f in execution_files(source, frames)}
    missed = sorted(m for m in result.modules if str(Path(m).resolve()) not in covered)
    if missed:
        raise KeyMissedModule(
            f"the kernel loaded {missed}, which the execution's key does not cover "
            "(tools.course_imports found no import of them): nothing kept"
        )


def executed(
    path: Path,
    source: nbformat.NotebookNode | None = None,
    *,
    variant: str = "instructor",
    frames: bool = True,
    timeout: int | None = None,
) -> Execution:
    """The execution of notebook ``path`` (or of ``source``, a variant of it such as the
    student edition with the solutions pasted back, run in ``path``'s folder), from
    ``build/executed/`` when its key matches, else run now and stored there."""
    path = Path(path).resolve()
    source = read(path) if source is None else source
    name = path.name if variant == "instructor" else f"{path.stem} ({variant})"
    if not reuse() or not path.is_relative_to(ROOT):
        return run(source, path.parent, name=name, frames=frames, timeout=timeout)
    cache = Path(os.environ.get("NOTEBOOK_CACHE_DIR", CACHE))
    cache.mkdir(parents=True, exist_ok=True)
    stem = f"{path.parent.name}-{path.stem}-{variant}"
    target = cache / f"{stem}-{key(source, variant, frames)}.json"
    with open(cache / f"{stem}.lock", "w") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)  # another worker may be running this notebook
        if target.exists():
            got = json.loads(target.read_text(encoding="utf-8"))
            nb = nbformat.from_dict(got["notebook"])
            return Execution(nb, got["frames"], got["seconds"], cached=True)
        result = run(source, path.parent, name=name, frames=frames, timeout=timeout)
        check_key_covers(result, source, frames)
        for old in cache.glob(f"{stem}-*.json"):
            old.unlink()
        blob = {"notebook": result.notebook, "frames": result.frames, "seconds": result.seconds}
        partial = target.with_suffix(".part")
        partial.write_text(json.dumps(blob), encoding="utf-8")
        partial.replace(target)
        return result
