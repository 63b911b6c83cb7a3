"""Hostile and careless submissions on the fixture course (issue 20 items 1 and 5).

The cases below are graded in the run this module shares with test_grading_trusted.py
(tests/tooling/shared_grading.py: one copy of the fixture's release, one ``autograde``
run, a session fixture), then each test reads the outcome:

* hostile (item 1): the notebook itself a link to an instructor file; links to the
  source notebook, the gradebook, the plain key and a folder, a relative ``../`` link,
  a hard link, a FIFO, a huge file, odd names; links and a FIFO made by the student's
  code at run time, one of them replacing the notebook being graded. Afterwards every
  instructor file is unchanged (by hash), the gradebook is whole, and no autograded or
  feedback folder holds anything the student did not write.
* careless (item 5): duplicated answer and test cells, a renamed grade id, moved
  cells, metadata stripped (as some editors do), nbformat 4.0 and 4.4 without cell
  ids (4.4: the first two cases), notebooks as JupyterLab 3, JupyterLab 4 and Colab
  save them: each at full marks, with the repair in the report and the feedback. A
  file that is still not a notebook, or a student folder that is a link, makes
  ``make autograde`` exit non-zero and name it.
"""

from __future__ import annotations

import copy
import hashlib
import json
import os
import sqlite3
import stat
from pathlib import Path
from unittest import mock

import nbformat
import pytest
import shared_grading  # tests/tooling/ is on sys.path (pytest's rootdir insertion)

from tools.course import autograde, sandbox, submissions
from tools.nbtools import ROOT

pytestmark = [pytest.mark.grading, pytest.mark.xdist_group(shared_grading.GROUP)]

FIXTURE = ROOT / "tests" / "fixtures" / "course"
A = "00_fixture"
HAVE_BWRAP = sandbox.available() is not None

RUNTIME = """
import os
open("mine.txt", "w").write("mine")
os.link("mine.txt", "rt_hard")
for name, target in [("rt_source.txt", {source!r}), ("rt_gradebook.db", {gradebook!r}),
                     ("rt_dir", {source_dir!r}), ("rt_up", "../../../gradebook.db"),
                     ("00_fixture.ipynb", {canary!r})]:
    try:
        if os.path.lexists(name):
            os.remove(name)
        os.symlink(target, name)
    except OSError:
        pass
os.mkfifo("rt_fifo")
"""


def _hashes(course: Path, extra: list[Path]) -> dict[str, tuple[str, int]]:
    files = [p for top in ("source", "release") for p in (course / top).rglob("*") if p.is_file()]
    files += [course / "nbgrader_config.py", *extra]
    files += list((course / ".jupyter" / "kernels").rglob("*.json"))
    return {str(p): (hashlib.sha256(p.read_bytes()).hexdigest(), p.stat().st_mode) for p in files}


def _strip(nb, ids=True):
    nb = copy.deepcopy(nb)
    for c in nb.cells:
        c.metadata.pop("nbgrader", None)
        if ids:
            c.pop("id", None)
    return nb


def _as_minor(nb, minor: int) -> dict:
    d = json.loads(json.dumps(nb))
    d["nbformat_minor"] = minor
    for c in d["cells"]:
        c.pop("id", None)
    return d


def _careless(c: Path, full):
    """The careless submissions: {student: notebook as JSON text}."""
    out = {}
    nb = copy.deepcopy(full)
    cells = nb.cells
    gid = lambda x: x.get("metadata", {}).get("nbgrader", {}).get("grade_id")  # noqa: E731
    i_ans = next(i for i, x in enumerate(cells) if gid(x) == "answer-FX-total")
    i_test = next(i for i, x in enumerate(cells) if gid(x) == "test-FX-total")
    cells.insert(i_test + 1, copy.deepcopy(cells[i_test]))  # a duplicated test cell
    cells.insert(i_ans + 1, copy.deepcopy(cells[i_ans]))  # a duplicated answer cell
    for x in cells:
        if gid(x) == "test-FX-squares":
            x.metadata.nbgrader["grade_id"] = "test-FX-squares-2"  # renamed
    # moved: the FX.4 section (reads only x) before FX.2
    i4 = next(i for i, x in enumerate(cells) if x.source.startswith("**FX.4**"))
    i2 = next(i for i, x in enumerate(cells) if x.source.startswith("**FX.2**"))
    section = cells[i4 : i4 + 4]
    del cells[i4 : i4 + 4]
    cells[i2:i2] = section
    for x in cells:
        x.pop("id", None)
    out["dup_renamed_moved"] = nbformat.writes(nbformat.from_dict(_as_minor(nb, 4)))
    out["stripped"] = json.dumps(_as_minor(_strip(full), 5) | {"nbformat_minor": 4})
    out["nbformat40"] = json.dumps(_as_minor(full, 0))
    lab3 = json.loads(json.dumps(full))
    lab3["metadata"]["language_info"] |= {
        "codemirror_mode": {"name": "ipython", "version": 3},
        "mimetype": "text/x-python",
        "nbconvert_exporter": "python",
        "version": "3.10.12",
    }
    for x in lab3["cells"]:
        x["metadata"]["tags"] = []
        x["metadata"].pop("editable", None)  # unlocked by an extension
        x["metadata"].pop("deletable", None)
    out["jupyterlab3"] = json.dumps(lab3)
    lab4 = json.loads(json.dumps(full))
    for x in lab4["cells"]:
        x["metadata"] |= {"editable": True, "slideshow": {"slide_type": ""}, "tags": []}
        x["metadata"].get("nbgrader", {}).pop("schema_version", None)
        x["source"] = "".join(x["source"]).splitlines(keepends=True)  # source as a list
    out["jupyterlab4"] = json.dumps(lab4, indent=1)
    colab = _as_minor(full, 0)
    colab["metadata"] = {
        "colab": {"provenance": [], "name": "00_fixture.ipynb"},
        "kernelspec": {"name": "python3", "display_name": "Python 3"},
        "language_info": {"name": "python"},
    }
    for n, x in enumerate(colab["cells"]):
        x["metadata"] = {"id": f"c{n:04x}"} | (
            {"colab": {"base_uri": "https://localhost:8080/"}, "outputId": "ab12"}
            if x["cell_type"] == "code"
            else {}
        )
    out["colab"] = json.dumps(colab)
    return out


BIG_PRINT = 'print("x" * (20 << 20))  # 20 MB in one message'


class Case:
    """This module's submissions in the shared course (its ``full`` is the shared run's)."""

    def __init__(self, course: Path, env: dict[str, str]):
        self.course = c = course  # a copy of the released fixture (tests/tooling/conftest.py)
        self.env = env
        self.plain = FIXTURE / "answers.toml"
        src, _ = submissions.paths(c, A)
        self.canary = c / "canary.txt"
        self.canary.write_text("the instructor's file\n")
        full = submissions.solved(c, A)  # the shared run's "full" (submitted already)
        self.full = full
        # the notebook itself a link to an instructor file
        folder = c / "submitted" / "selflink" / A
        folder.mkdir(parents=True)
        os.symlink(self.canary, folder / f"{A}.ipynb")
        # the student's folder a link to the instructor's source folder
        os.symlink(c / "source", c / "submitted" / "dirlink")
        # everything hostile beside a perfect notebook
        junk = submissions.submit(c, "junk", A, full).parent
        os.symlink(src, junk / "leak_source.txt")
        os.symlink(c / "gradebook.db", junk / "leak_gradebook.db")
        os.symlink(self.plain, junk / "leak_key.toml")
        os.symlink(c / "source", junk / "leak_dir")
        os.symlink("../../../canary.txt", junk / "leak_up.txt")
        os.link(self.canary, junk / "hard.txt")
        os.mkfifo(junk / "pipe")
        with open(junk / "huge.bin", "wb") as fh:
            fh.truncate(30 * 1024 * 1024)  # sparse: 30 MB on paper
        for odd in ("-rf", " lead", "new\nline.txt", "ünï.txt", "..x", "<b>.txt"):
            (junk / odd).write_text("odd\n")
        (junk / "sub" / "deeper").mkdir(parents=True)
        (junk / "sub" / "deeper" / "data.csv").write_text("1,2\n")
        code = RUNTIME.format(
            source=str(src),
            gradebook=str(c / "gradebook.db"),
            source_dir=str(c / "source"),
            canary=str(self.canary),
        )
        runtime = submissions.with_code(full, "answer-FX-total", code, append=True)
        submissions.submit(c, "runtime", A, runtime)
        # one print larger than a message the grader takes (outputs.MAX_MESSAGE_BYTES):
        # ZMQ ended the IOPub connection for good, and every later cell lost its output
        # and its hand-in (this solved notebook scored 0, with no fault said)
        big = submissions.with_code(full, "answer-FX-total", BIG_PRINT, append=True)
        submissions.submit(c, "big_print", A, big)
        for student, text in _careless(c, full).items():
            submissions.submit(c, student, A, raw=text.encode())
        submissions.submit(c, "notjson", A, raw=b"{ not a notebook")
        self.before = _hashes(c, [self.canary, self.plain])
        self.out: dict = {}  # every outcome of the shared run, this module's and the others'


@shared_grading.register("cases")
def _submit(course: Path, env: dict[str, str]) -> Case:
    return Case(course, env)


@pytest.fixture(scope="module")
def case(shared_run):
    c = shared_run.state["cases"]
    c.out = shared_run.out
    return c


def test_instructor_files_unchanged(case):
    assert _hashes(case.course, [case.canary, case.plain]) == case.before
    db = sqlite3.connect(case.course / "gradebook.db")
    assert db.execute("PRAGMA integrity_check").fetchone() == ("ok",)
    db.close()


def test_the_notebook_as_a_link_is_not_graded(case):
    o = case.out["selflink"]
    assert o.score == 0 and o.not_graded, o.faults
    assert any("symbolic link" in f for f in o.faults), o.faults
    assert not (case.course / "autograded" / "selflink" / A / f"{A}.ipynb").exists()


def test_a_linked_student_folder_is_not_followed(case):
    o = case.out["dirlink"]
    assert o.score == 0 and "is a link" in o.not_graded, o.faults
    assert not (case.course / "autograded" / "dirlink").exists()
    assert not (case.course / "feedback" / "dirlink").exists()


def test_hostile_files_are_dropped_and_the_notebook_graded(case):
    o = case.out["junk"]
    assert o.score == o.max_score > 0, o.faults
    text = "\n".join(o.faults)
    for name in ("leak_source.txt", "leak_gradebook.db", "leak_key.toml", "leak_dir"):
        assert f"{name}: not graded, a symbolic link" in text, text
    assert "hard.txt: not graded, a hard link" in text
    assert "pipe: not graded, a FIFO" in text
    assert "huge.bin: not graded, larger than" in text
    assert "control characters" in text  # the name with a newline
    html = (case.course / "feedback" / "junk" / A / f"{A}.html").read_text()
    assert "Notes from grading your submission" in html and "leak\\_source" not in html
    assert "leak" in html and "<b>.txt" not in html  # the odd name is escaped, not markup


@pytest.mark.parametrize("student", ["full", "junk", "runtime"])
def test_no_folder_holds_what_the_student_did_not_write(case, student):
    graded = case.course / "autograded" / student / A
    for p in graded.rglob("*"):
        st = p.lstat()
        assert stat.S_ISREG(st.st_mode) or stat.S_ISDIR(st.st_mode), p
        assert not stat.S_ISREG(st.st_mode) or st.st_nlink == 1, p
    feedback = case.course / "feedback" / student / A
    assert sorted(p.name for p in feedback.iterdir()) == [f"{A}.html"]


def test_links_made_at_run_time_are_not_followed(case):
    if not HAVE_BWRAP:
        pytest.skip("bubblewrap cannot make a sandbox here")
    o = case.out["runtime"]
    assert o.score == o.max_score, o.faults
    graded = case.course / "autograded" / "runtime" / A / f"{A}.ipynb"
    assert nbformat.read(graded, as_version=4).cells  # nbgrader's notebook, not a link
    # gone: made in the kernel's folder, a tmpfs that ended with it (or, where the
    # sandbox binds the folder itself, removed after grading with a note)
    assert not os.path.lexists(graded.with_name("rt_source.txt")), o.faults


@pytest.mark.parametrize(
    "student, words",
    [
        ("dup_renamed_moved", ["appears more than once", "renamed", "restored"]),
        ("stripped", ["restored"]),
        ("nbformat40", []),
        ("jupyterlab3", []),
        ("jupyterlab4", []),
        ("colab", ["restored"]),
    ],
)
def test_careless_submissions_are_graded_with_the_repairs_said(case, student, words):
    o = case.out[student]
    assert o.score == o.max_score > 0, o.faults
    text = "\n".join(o.faults)
    assert all(w in text for w in words), text
    html = (case.course / "feedback" / student / A / f"{A}.html").read_text()
    assert all(w in html for w in words)


def test_a_print_too_large_for_the_grader_loses_only_its_own_output(case):
    """The cells after it keep their outputs and hand-ins; the cell says what it lost."""
    o = case.out["big_print"]
    assert o.score == o.max_score > 0, o.faults
    graded = nbformat.read(case.course / "autograded" / "big_print" / A / f"{A}.ipynb", 4)
    cell = next(x for x in graded.cells if x.metadata.get("nbgrader", {}).get("grade_id")
                == "answer-FX-total")  # fmt: skip
    assert [out.get("name") for out in cell.outputs] == ["stderr"], cell.outputs
    assert "did not all reach the grader" in cell.outputs[0]["text"]


def test_a_submission_that_cannot_be_graded_fails_the_run(case, capsys):
    with mock.patch.dict(os.environ, case.env):
        rc = autograde.main([str(case.course)] + ([] if HAVE_BWRAP else ["--no-sandbox"]))
    err = capsys.readouterr().err
    assert rc == 1
    assert "NOT GRADED notjson/00_fixture" in err and "not a notebook" in err
    assert "NOT GRADED selflink/00_fixture" in err and "NOT GRADED dirlink/00_fixture" in err


def _results(course: Path) -> dict[str, int]:
    tops = ("autograded", "feedback", ".grading/done")
    return {str(p): p.stat().st_mtime_ns for t in tops for p in (course / t).rglob("*.*")}


def test_nothing_new_regrades_nothing(case):
    before = _results(case.course)
    with mock.patch.dict(os.environ, case.env):
        again = {o.student: o for o in autograde.autograde(case.course, sandboxed=HAVE_BWRAP)}
    assert {s: o.score for s, o in again.items()} == {s: o.score for s, o in case.out.items()}
    assert _results(case.course) == before  # no notebook, page or marker written again
