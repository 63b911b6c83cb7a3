"""The grader's building blocks without nbgrader runs (fast): atomic writes, pruning,
hashes, leftovers, cell repairs, feedback notes."""

from __future__ import annotations

import json
import os
from pathlib import Path
from types import SimpleNamespace

import nbformat
import pytest

from course_lib.grader import hooks, state
from course_lib.grader.feedback import SubmissionNotes
from course_lib.grader.repair import RepairCells


def test_write_atomic_replaces_a_link_without_following_it(tmp_path):
    victim = tmp_path / "victim.txt"
    victim.write_text("instructor")
    os.symlink(victim, tmp_path / "out.ipynb")
    state.write_atomic(tmp_path / "out.ipynb", "graded")
    assert victim.read_text() == "instructor"
    assert not (tmp_path / "out.ipynb").is_symlink()
    assert (tmp_path / "out.ipynb").read_text() == "graded"
    (tmp_path / "dir.html").mkdir()  # a folder made at that name by student code
    state.write_atomic(tmp_path / "dir.html", "page")
    assert (tmp_path / "dir.html").read_text() == "page"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["dir.html", "out.ipynb", "victim.txt"]


def test_prune_removes_links_fifos_and_hard_links(tmp_path):
    outside = tmp_path / "outside.txt"
    outside.write_text("x")
    folder = tmp_path / "sub"
    (folder / "deep").mkdir(parents=True)
    (folder / "keep.txt").write_text("mine")
    os.symlink(outside, folder / "link.txt")
    os.symlink(tmp_path, folder / "deep" / "dirlink")
    os.mkfifo(folder / "fifo")
    os.link(folder / "keep.txt", folder / "hard.txt")
    gone = dict(hooks.prune(folder))
    assert set(gone) == {"link.txt", "deep/dirlink", "fifo", "hard.txt"} or set(gone) == {
        "link.txt",
        "deep/dirlink",
        "fifo",
        "keep.txt",
    }
    assert outside.read_text() == "x"
    left = [
        p for p in folder.rglob("*") if p.is_symlink() or (p.is_file() and p.stat().st_nlink > 1)
    ]
    assert not left


def test_folder_hash_sees_content_names_and_links(tmp_path):
    (tmp_path / "a.ipynb").write_text("1")
    h1 = state.folder_hash(tmp_path)
    assert state.folder_hash(tmp_path) == h1
    (tmp_path / "a.ipynb").write_text("2")
    h2 = state.folder_hash(tmp_path)
    assert h2 != h1
    os.symlink("/etc/passwd", tmp_path / "l")
    assert state.folder_hash(tmp_path) not in (h1, h2)


def test_markers_and_leftovers(tmp_path):
    state.write_marker(tmp_path, "ann", "hw", {"hash": "abc", "done": True})
    assert state.marker(tmp_path, "ann", "hw") == {"hash": "abc", "done": True}
    state.remove_marker(tmp_path, "ann", "hw")
    assert state.marker(tmp_path, "ann", "hw") is None
    half = tmp_path / "feedback" / "ann" / "hw" / ".tmp-hw.html-1234"
    half.parent.mkdir(parents=True)
    half.write_text("<html>")
    dead = tmp_path / state.STATE / "staging" / "999999999-dead"
    dead.mkdir(parents=True)
    lines = state.clean_leftovers(tmp_path)
    assert not half.exists() and not dead.exists()
    assert len(lines) == 2 and all("removed" in ln for ln in lines)


def test_a_zombie_is_not_alive():
    """A killed grader's worker that nobody has reaped yet (a container's init may reap
    late) has exited: its leftovers belong to a dead run (CI saw them kept, then removed
    by the run after)."""
    import time

    pid = os.fork()
    if pid == 0:  # the child exits at once and stays a zombie until we wait for it
        os._exit(0)
    try:
        for _ in range(200):
            if state._zombie(pid):
                break
            time.sleep(0.01)
        assert state._zombie(pid)
        assert not state.alive(pid)
    finally:
        os.waitpid(pid, 0)
    assert not state.alive(pid)
    assert state.alive(os.getpid())


def _cell(kind, src, gid=None, **meta):
    c = nbformat.v4.new_code_cell(src) if kind == "code" else nbformat.v4.new_markdown_cell(src)
    if gid:
        c.metadata["nbgrader"] = {"grade_id": gid, **meta}
    return c


SOURCE = [
    ("answer-a", "a = 1", False),
    ("test-a", "check(a)\n### BEGIN HIDDEN TESTS\nassert a == 1\n### END HIDDEN TESTS", True),
    ("answer-b", "b = 2", False),
    ("test-b", "check(b)\n### BEGIN HIDDEN TESTS\nassert b == 2\n### END HIDDEN TESTS", True),
]


def _gradebook_source():
    cells = [
        SimpleNamespace(name=n, source=s, cell_type="code", locked=t, checksum="x")
        for n, s, t in SOURCE
    ]
    graded = [SimpleNamespace(name=n, max_score=1.0) for n, _, t in SOURCE if t]
    return cells, {g.name: g for g in graded}


def _repair(nb):
    cells, graded = _gradebook_source()
    order = [c.name for c in cells]
    from course_lib.grader.repair import _canonical

    sol = {n for n, _, t in SOURCE if not t}
    canon = {c.name: _canonical(c.name, c.locked, graded.get(c.name), c.name in sol) for c in cells}
    notes = RepairCells._dedupe(nb, canon)
    notes += RepairCells._restore(
        nb, order, graded, set(), None, SimpleNamespace(source_cells=cells)
    )
    return notes


def _ids(nb):
    return [c.metadata.get("nbgrader", {}).get("grade_id") for c in nb.cells]


def test_duplicates_keep_the_first_copy_and_renamed_ids_are_dropped():
    nb = nbformat.v4.new_notebook()
    nb.cells = [
        _cell("code", "a = 1", "answer-a", solution=True),
        _cell("code", "a = 5", "answer-a", solution=True),
        _cell("code", "check(a)", "test-a", grade=True),
        _cell("code", "b = 2", "answer-b-renamed", solution=True),
        _cell("code", "check(b)", "test-b", grade=True),
    ]
    notes = _repair(nb)
    assert _ids(nb) == ["answer-a", None, "test-a", None, "test-b"]
    assert nb.cells[1].source == "a = 5"  # the copy still runs, as plain code
    assert any("more than once" in n for n in notes)
    assert any("answer-b-renamed" in n for n in notes)


def test_stripped_test_cells_are_restored_after_their_stripped_copy():
    nb = nbformat.v4.new_notebook()
    nb.cells = [_cell("code", "a = 1"), _cell("code", "check(a)"), _cell("code", "b = 2"),
                _cell("code", "check(b)  ")]  # fmt: skip
    notes = _repair(nb)
    assert _ids(nb) == [None, None, "test-a", None, None, "test-b"]
    assert len(notes) == 2 and all("restored" in n for n in notes)


def test_a_deleted_test_cell_goes_back_after_the_previous_cell():
    nb = nbformat.v4.new_notebook()
    nb.cells = [
        _cell("code", "a = 1", "answer-a", solution=True),
        _cell("code", "b = 2", "answer-b", solution=True),
        _cell("code", "check(b)", "test-b", grade=True),
    ]
    _repair(nb)
    assert _ids(nb) == ["answer-a", "test-a", "answer-b", "test-b"]


def test_feedback_notes_are_escaped_text(tmp_path):
    state.add_notes(tmp_path, "ann", "hw", ["<b>.txt: not graded, a FIFO", "x_y*z"])
    nb = nbformat.v4.new_notebook()
    pp = SubmissionNotes(root=str(tmp_path))
    nb, _ = pp.preprocess(nb, {"nbgrader": {"student": "ann", "assignment": "hw"}})
    text = nb.cells[0].source
    assert "\\<b\\>.txt" in text and "x\\_y\\*z" in text
    nb2, _ = SubmissionNotes(root=str(tmp_path)).preprocess(
        nbformat.v4.new_notebook(), {"nbgrader": {"student": "bob", "assignment": "hw"}}
    )
    assert nb2.cells == []


@pytest.mark.parametrize("point", ["", "other:x"])
def test_kill_points_do_nothing_unless_asked(monkeypatch, point):
    monkeypatch.setenv(hooks.KILL_ENV, point)
    hooks.kill_point("write", "x")  # still alive


def test_generated_config_names_no_path(tmp_path):
    from tools.course import release

    text = release.CONFIG.format(timeout=10)
    assert "sys.path" not in text and "/work" not in text and "configure(c, HERE" in text
    spec = json.dumps(__import__("course_lib.grader.sandbox").grader.sandbox.kernelspec())
    assert "/" not in spec.replace("{connection_file}", "")


def test_a_grade_is_fresh_only_for_the_same_folder_and_grading_inputs(tmp_path):
    from tools.course import incremental

    course = tmp_path
    for part in ("source", "release"):
        (course / part / "hw1").mkdir(parents=True)
        (course / part / "hw1" / "hw1.ipynb").write_text(part)
    (course / "grading").mkdir()
    (course / "grading" / "trusted_key.json").write_text("{}")
    for top, name in (("autograded", "hw1.ipynb"), ("feedback", "hw1.html")):
        (course / top / "ann" / "hw1").mkdir(parents=True)
        (course / top / "ann" / "hw1" / name).write_text("x")
    inputs = incremental.inputs_digest(course, "hw1")
    state.write_marker(course, "ann", "hw1", {"hash": "h1", "inputs": inputs, "done": True})
    assert incremental.fresh(course, "ann", "hw1", "h1", inputs) is not None
    assert incremental.fresh(course, "ann", "hw1", "h2", inputs) is None  # resubmitted
    for changed in ("release/hw1/hw1.ipynb", "source/hw1/hw1.ipynb", "grading/trusted_key.json"):
        (course / changed).write_text("changed")
        assert incremental.inputs_digest(course, "hw1") != inputs, changed
    assert (
        incremental.fresh(course, "ann", "hw1", "h1", incremental.inputs_digest(course, "hw1"))
        is None
    )
    (course / "feedback" / "ann" / "hw1" / "hw1.html").unlink()  # done means its feedback too
    assert incremental.fresh(course, "ann", "hw1", "h1", inputs) is None


def test_the_kernel_launcher_binds_the_graders_data_and_font_lists_without_numpy(tmp_path):
    """Every grading kernel starts through ``python -m course_lib.grader.sandbox``: its
    command line comes from the grader's environment (the data folder that
    ``configure`` names, the font lists of the cache), so the launcher imports neither
    numpy nor matplotlib (0.7 s of CPU per kernel); and the folder it binds is the
    grader's ``data_dir()``, without the plain key and the points."""
    import subprocess
    import sys

    from course_lib.data import data_dir
    from course_lib.grader import sandbox

    cache = tmp_path / "mplcache"
    cache.mkdir()
    for name in ("fontlist-v390.json", "fontlist-v330.json", "other.json"):
        (cache / name).write_text("{}")
    conn = tmp_path / "kernel.json"
    conn.write_text(json.dumps({"transport": "ipc", "ip": str(tmp_path / "run" / "kernel")}))
    code = (
        "import json, sys\n"
        "from course_lib.grader.sandbox import bwrap_argv\n"
        f"argv = bwrap_argv({str(conn)!r}, {str(tmp_path)!r})\n"
        "print(json.dumps([argv, sorted(m for m in ('numpy', 'matplotlib') if m in sys.modules)]))"
    )
    env = {**os.environ, sandbox.DATA_ENV: str(data_dir()), sandbox.MPL_CACHE_ENV: str(cache)}
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True)
    assert out.returncode == 0, out.stderr
    argv, heavy = json.loads(out.stdout)
    assert heavy == []
    binds = {argv[i + 1]: argv[i + 2] for i, a in enumerate(argv) if a == "--ro-bind"}
    fonts = {k: v for k, v in binds.items() if "fontlist" in k}
    assert fonts == {
        str(cache / n): f"{sandbox.SCRATCH}/{n}"
        for n in ("fontlist-v330.json", "fontlist-v390.json")
    }
    data = data_dir().resolve()
    bound = {Path(k).name for k in binds if Path(k).parent == data}
    given = {f.name for f in data.iterdir() if f.is_file()} - {"answers.toml", "points.toml"}
    assert bound == given and "container_ship.toml" in bound
