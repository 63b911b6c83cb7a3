"""An execution kept in build/executed/ (tools.executed) is keyed by the course_lib modules
its notebook can import (tools.course_imports), not by all of course_lib: a change to a
module the notebook does not import keeps the entry, a change to one it imports, directly
or through another module, drops it; and an execution whose kernel loaded a module the key
missed is refused, so the narrowing cannot hide a stale result.
"""

from __future__ import annotations

import shutil
from pathlib import Path

import build_cache  # tests/ is on sys.path (pytest's rootdir insertion)
import nbformat
import pytest

from tools import course_imports, executed
from tools.nbtools import ROOT, read

SUBMARINE = "notebooks/03_submarine_pitch.ipynb"


@pytest.fixture(scope="module")
def tree(tmp_path_factory) -> Path:
    """A copy of what an execution's key reads."""
    root = tmp_path_factory.mktemp("repo")
    ignore = shutil.ignore_patterns("__pycache__", "node_modules")
    for folder in ["course_lib", "data", "notebooks", "tools"]:
        shutil.copytree(ROOT / folder, root / folder, ignore=ignore)
    for lock in ROOT.glob("requirements-*.txt"):
        shutil.copy2(lock, root / lock.name)
    return root


def key_after(tree: Path, monkeypatch, rel: str) -> tuple[str, str, str, str]:
    """(execution key of 03, site key) before and after a comment is appended to ``rel``
    (put back afterwards)."""
    monkeypatch.setattr(executed, "ROOT", tree)
    nb = read(tree / SUBMARINE)
    before = executed.key(nb, "instructor", True), build_cache.handout_key(tree, ["notebooks"])
    f = tree / rel
    text = f.read_bytes()
    try:
        f.write_bytes(text + b"\n# a change\n")
        after = executed.key(nb, "instructor", True), build_cache.handout_key(tree, ["notebooks"])
    finally:
        f.write_bytes(text)
    return before + after


def test_a_module_the_notebook_does_not_import_keeps_its_entry(tree, monkeypatch):
    # 03 (submarine pitch) imports no cable model; 04 does, so the site is rebuilt
    names = {f.name for f in executed.execution_files(read(tree / SUBMARINE))}
    assert "cables.py" not in names and "submarine.py" in names
    key, site, key2, site2 = key_after(tree, monkeypatch, "course_lib/cables.py")
    assert key2 == key
    assert site2 != site


@pytest.mark.parametrize(
    "rel",
    [
        "course_lib/submarine.py",  # imported by the notebook
        "course_lib/_checks.py",  # imported through course_lib._validate only
        "course_lib/__init__.py",  # the package every import runs
        "data/dsrv.toml",  # the data: all of it, in every key
        "tools/course_imports.py",  # how the modules are found
    ],
)
def test_a_module_the_notebook_imports_drops_its_entry(tree, monkeypatch, rel):
    key, site, key2, site2 = key_after(tree, monkeypatch, rel)
    assert key2 != key, rel
    assert site2 != site, rel


def test_a_module_no_notebook_imports_keeps_the_site(tree, monkeypatch):
    """A module of course_lib that no notebook and no loaded module of tools/ imports (the
    grader's). The site's key also covers the course_lib modules that the loaded modules
    of tools/ import, and which are loaded depends on the process (a make test worker has
    imported the grading tools, which import the grader): here, the build's own."""
    build = [str(f.relative_to(ROOT)) for f in (ROOT / "tools").glob("handout*.py")]
    build += ["tools/executed.py", "tools/nbtools.py", "tools/student.py"]
    monkeypatch.setattr(build_cache, "loaded_tools", lambda: sorted(build))
    read_ = set(build_cache.execution_inputs(tree, ["notebooks"]))
    lib = {str(f.relative_to(tree)) for f in (tree / "course_lib").rglob("*.py")}
    assert "course_lib/cables.py" in read_ and "course_lib/submarine.py" in read_
    outside = sorted(lib - read_)
    assert outside, "every module of course_lib is in the site's key"
    key, site, key2, site2 = key_after(tree, monkeypatch, outside[0])
    assert (key2, site2) == (key, site), outside[0]


def names(source: str, package: str | None = None) -> frozenset[str]:
    return course_imports.names_in(source, package)


def test_every_way_of_naming_a_module_counts():
    assert names("import course_lib.steering as s") == {"course_lib.steering"}
    assert "course_lib.pid" in names("from course_lib import pid")
    assert "course_lib.lqg" in names("import course_lib\nx = course_lib.lqg.lqr(1)")
    assert "course_lib.hydro" in names("def f():\n    from course_lib.hydro import x")
    assert "course_lib.poles" in names('verify_method("P", "f", f, [], "course_lib.poles:g")')
    assert "course_lib.kelly" in names('getattr(course_lib, "kelly")')
    # a module of the package: relative imports and the lazy table's names
    assert "course_lib.answers" in names("from .answers import verify", "course_lib")
    assert "course_lib.data" in names('_LAZY = {"load_data": "data"}', "course_lib")
    assert "course_lib.grader.state" in names("from . import state", "course_lib.grader")
    assert "course_lib.data" in names("from ..data import x", "course_lib.grader")
    # prose is not an import; IPython syntax parses
    assert names('"""See course_lib.cables."""\n# course_lib.kelly\nx = 1') == set()
    ipython = names("%matplotlib inline\nimport course_lib.pid")
    assert "course_lib.pid" in ipython and course_imports.EVERYTHING not in ipython


def test_what_cannot_be_bounded_is_everything(tree):
    assert names("import course_lib as cl\ncl.cables.f()") == {course_imports.EVERYTHING}
    assert names("def (:") == {course_imports.EVERYTHING}
    assert course_imports.closure(tree, ["import course_lib as cl"]) is None
    nb = nbformat.v4.new_notebook()
    nb.cells = [nbformat.v4.new_code_cell("import course_lib as cl")]
    lib = {f for f in executed.execution_files(nb) if "course_lib" in f.parts}
    # every file of the package, its data (the Formgrader's page template) included
    every = {f for f in (ROOT / "course_lib").rglob("*") if f.is_file()}
    assert lib == {f for f in every if "__pycache__" not in f.parts}
    assert any(f.suffix != ".py" for f in lib)


def test_an_execution_whose_kernel_loaded_a_module_the_key_missed_is_refused(tmp_path):
    """One small kernel run: the last cell reports the course_lib files the kernel loaded
    (every execution runs it); a module imported by a name built at run time, which no
    static reading can see, is caught by that report."""
    nb = nbformat.v4.new_notebook()
    nb.cells = [
        nbformat.v4.new_code_cell("import course_lib.constants"),
        nbformat.v4.new_code_cell(
            'import importlib\nimportlib.import_module("course_lib" + ".pid")'
        ),
    ]
    result = executed.run(nb, tmp_path, name="key check", frames=False)
    loaded = {Path(m).name for m in result.modules or []}
    assert {"__init__.py", "constants.py", "pid.py"} <= loaded
    with pytest.raises(executed.KeyMissedModule, match="pid.py"):
        executed.check_key_covers(result, nb, frames=False)
    nb.cells[1].source = "import course_lib.pid"
    executed.check_key_covers(result, nb, frames=False)  # now covered
