"""The builds the tests keep between runs (``tests/build_cache.py``) are rebuilt whenever
something they read changes: a stale handout site would hide a failure.

Each case changes one input in a copy of the repository's inputs and checks that the key
changes, and that a change the build does not read leaves it alone.
"""

from __future__ import annotations

import shutil
from pathlib import Path

import build_cache  # tests/ is on sys.path (pytest's rootdir insertion)
import pytest

from tools.nbtools import ROOT

INPUTS = ["notebooks", "course_lib", "data", "tools", "tests/handout_fixtures.py"]
INPUTS += ["tests/build_cache.py", "tests/browser/conftest.py"]
INPUTS += [p.name for p in ROOT.glob("requirements-*.txt")]


@pytest.fixture(scope="module")
def tree(tmp_path_factory) -> Path:
    """A copy of what the handout builds read (no node_modules, no caches)."""
    root = tmp_path_factory.mktemp("repo")
    ignore = shutil.ignore_patterns("node_modules", "__pycache__")
    for p in INPUTS:
        src = ROOT / p
        if src.is_dir():
            shutil.copytree(src, root / p, ignore=ignore)
        else:
            (root / p).parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(src, root / p)
    return root


def site_key(root: Path) -> str:
    return build_cache.handout_key(root, ["notebooks"])


def fixture_key(root: Path) -> str:
    return build_cache.handout_key(root, ["tests/handout_fixtures.py"])


def edited(root: Path, rel: str, change) -> tuple[str, str]:
    """(site key, fixture key) with ``rel`` rewritten by ``change``; the file is put back."""
    f = root / rel
    before = f.read_bytes()
    try:
        f.write_bytes(change(before))
        return site_key(root), fixture_key(root)
    finally:
        f.write_bytes(before)


def append_comment(b: bytes) -> bytes:
    return b + b"\n# a change\n"


def first_notebook(root: Path) -> str:
    return str(sorted((root / "notebooks").glob("*.ipynb"))[0].relative_to(root))


def test_the_key_is_stable(tree):
    assert site_key(tree) == site_key(tree)
    assert fixture_key(tree) == fixture_key(tree)
    assert site_key(tree) != fixture_key(tree)


def test_a_notebooks_markdown_changes_the_site_not_the_fixture_site(tree):
    nb = first_notebook(tree)
    site, fixture = edited(tree, nb, lambda b: b.replace(b'"# ', b'"# Changed ', 1))
    assert site != site_key(tree)
    assert fixture == fixture_key(tree)


@pytest.mark.parametrize(
    "rel",
    [
        "course_lib/__init__.py",  # what the kernels import
        "data/container_ship.toml",  # the source data
        "requirements-dev.txt",  # the lock
        "tools/executed.py",  # how a notebook is executed
        "tools/handouts.py",  # the renderer's modules (hand22's files)
        "tools/handout_render.py",
        "tools/student.py",  # the student edition
        "tools/templates",  # the page template (its first file)
        "tools/mathjax/package-lock.json",  # MathJax's pinned version
        "tests/build_cache.py",  # how the site is built and kept
    ],
)
def test_what_both_builds_read_changes_both_keys(tree, rel):
    path = tree / rel
    if path.is_dir():
        rel = str(sorted(f for f in path.rglob("*") if f.is_file())[0].relative_to(tree))
    assert (tree / rel).is_file(), rel
    site, fixture = edited(tree, rel, append_comment)
    assert site != site_key(tree), rel
    assert fixture != fixture_key(tree), rel


def test_the_fixture_notebooks_change_the_fixture_site_only(tree):
    site, fixture = edited(tree, "tests/handout_fixtures.py", append_comment)
    assert fixture != fixture_key(tree)
    assert site == site_key(tree)


def test_a_file_the_build_does_not_read_changes_no_key(tree):
    before = site_key(tree), fixture_key(tree)
    (tree / "README.md").write_text("a change")
    (tree / "tools" / "mathjax" / "node_modules").mkdir(exist_ok=True)
    (tree / "tools" / "mathjax" / "node_modules" / "x.js").write_text("x")
    (tree / "tools" / "__pycache__").mkdir(exist_ok=True)
    (tree / "tools" / "__pycache__" / "x.pyc").write_bytes(b"\0")
    assert (site_key(tree), fixture_key(tree)) == before


def test_a_new_renderer_module_is_in_the_key(tree, monkeypatch):
    """The renderer's modules are those of tools/ the build imports: a module added to
    it (as hand22 may) is in the key without a list to update."""
    import sys
    import types

    before = site_key(tree)
    (tree / "tools" / "handout_new.py").write_text("X = 1\n")
    module = types.ModuleType("tools.handout_new")
    module.__file__ = str(ROOT / "tools" / "handout_new.py")
    monkeypatch.setitem(sys.modules, "tools.handout_new", module)
    assert site_key(tree) != before


def test_chromium_and_the_course_key_are_in_the_key(tree, monkeypatch):
    before = site_key(tree)
    monkeypatch.setattr(build_cache, "program", lambda name: f"{name}: another build")
    assert site_key(tree) != before
    monkeypatch.undo()
    key = tree / "answers_check.json"
    key.write_text("{}")
    monkeypatch.setenv("COURSE_LIB_KEY", str(key))
    with_key = site_key(tree)
    assert with_key != before
    key.write_text('{"P1": 1}')
    assert site_key(tree) != with_key


def test_a_build_is_made_once_and_a_failed_build_leaves_no_entry(tmp_path, monkeypatch):
    monkeypatch.setattr(build_cache, "BUILD", tmp_path)
    monkeypatch.setenv("NOTEBOOK_CACHE", "1")
    calls = []

    def build(folder: Path) -> None:
        calls.append(folder)
        (folder / "page.html").write_text("ok")

    with build_cache.cached_build("site", "k1", build) as out:
        assert (out / "page.html").read_text() == "ok"
    with build_cache.cached_build("site", "k1", build) as again:
        assert again == out
    assert len(calls) == 1

    def fails(folder: Path) -> None:
        (folder / "half.html").write_text("half")
        raise RuntimeError("TeX errors")

    for _ in range(2):  # never cached: the next session fails again
        with pytest.raises(RuntimeError, match="TeX errors"):
            with build_cache.cached_build("site", "k2", fails):
                pass
        assert not (tmp_path / "site" / "k2").exists()
    with build_cache.cached_build("site", "k2", build) as out2:  # a stopped build: rebuilt
        assert (out2 / "page.html").exists() and not (out2 / "half.html").exists()


def test_no_reuse_builds_in_every_session(tmp_path, monkeypatch):
    monkeypatch.setattr(build_cache, "BUILD", tmp_path)
    monkeypatch.setenv("NOTEBOOK_CACHE", "0")
    calls = []
    for _ in range(2):
        with build_cache.cached_build("site", "k", lambda f: calls.append(f)) as out:
            assert out.exists()
        assert not out.exists()
    assert len(calls) == 2


@pytest.mark.parametrize(
    "rel",
    [
        "course_lib/__init__.py",
        "data/container_ship.toml",
        "requirements-runtime.txt",
        "tools/executed.py",
        "tools/nbtools.py",
    ],
)
def test_an_executions_key_changes_with_what_it_depends_on(tree, monkeypatch, rel):
    """The executions kept in build/executed/ (tools.executed: shared by strict nbval, the
    stored-outputs check, the handout build and grading; the pasted-solutions runs are its
    ``pasted`` variant): course_lib, the data, the locks and the executing tools."""
    from tools import executed
    from tools.nbtools import read

    monkeypatch.setattr(executed, "ROOT", tree)
    nb = read(tree / first_notebook(tree))
    keys = {v: executed.key(nb, v, False) for v in ("instructor", "pasted")}
    assert keys["instructor"] != keys["pasted"]
    f = tree / rel
    before = f.read_bytes()
    try:
        f.write_bytes(append_comment(before))
        assert all(executed.key(nb, v, False) != k for v, k in keys.items()), rel
    finally:
        f.write_bytes(before)
    assert executed.key(nb, "pasted", False) == keys["pasted"]
    code = next(c for c in nb.cells if c.cell_type == "code")
    code.source += "\nx = 1"  # the program itself
    assert executed.key(nb, "pasted", False) != keys["pasted"]
