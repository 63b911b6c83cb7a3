"""Hostile submissions found by red20's independent attack (issue 20), on the fixture
course: each one escaped the sandbox, took the machine's memory, lost its own grade or
read a method test's hidden inputs back through the feedback before the fix.

One fixture course, one ``autograde`` run over every case (module fixture), as in
test_grading_hostile_more.py. ``base`` solves FX.1 to FX.3 (5 of 8 points), ``full``
everything (8 of 8):

* ``launcher_shadow``: the submission holds a package ``course_lib/`` whose
  ``__init__`` writes a marker beside the gradebook, then hands over to the real
  course_lib. The kernel's launcher (``python -m course_lib.grader.sandbox``) runs
  outside bwrap in the submission's folder, and ``-m`` put that folder first on
  ``sys.path``: the student's code ran as the instructor (it read the trusted key).
* ``resources``: the kernel's writable places and processes: the scratch tmpfs and
  ``/dev/shm`` were half the machine's RAM each, ``/dev`` writable, no file size limit,
  and every forked child had its own 1280 MB of address space.
* ``deep_folders``: 2000 nested folders made at run time: every recursive walk after
  the kernel (prune, nbgrader's chmod) raised RecursionError and the grade was lost.
* ``notebook_folder``: the code replaced its notebook by a folder 1500 deep; the graded
  notebook's write removed it with ``shutil.rmtree`` (RecursionError, grade lost).
* ``leak_printed``, ``leak_reason``, ``leak_link_names``, ``leak_update_display``: a
  method test hands its hidden inputs to the student's function in the kernel; the
  function kept them and a cell added at the end printed them (and ``In``), an
  exception class was named after them (echoed by the reason), links made at run time
  were named after them (listed in the feedback's notes), or it updated a display
  shown by an earlier cell (nbclient rewrote that cell's output). The feedback must
  show none of it.
"""

from __future__ import annotations

import json
import os
import re
from pathlib import Path
from unittest import mock

import nbformat
import pytest

from tools.course import autograde, sandbox, submissions

pytestmark = [pytest.mark.grading, pytest.mark.xdist_group("grading-hostile-escape")]

STEM = "00_fixture"
HAVE_BWRAP = sandbox.available() is not None
BASE_SCORE, FULL_SCORE = 5.0, 8.0
MARKER = "ESCAPED-from-the-sandbox"
#: the hidden cases of FX.5 (the fixture's source), as the leaks would spell them
HIDDEN = ("0.25, 0.5, 3.0, 7.5", "0p25_0p5_3p0_7p5", "1p0_2p0_4p0")

# course_lib/__init__.py of the submission: outside the sandbox the course folder (with
# its gradebook) is above the submission's folder; inside, it is not there
SHADOW_INIT = f"""
import os, sys
here = os.getcwd()
for _ in range(5):
    here = os.path.dirname(here)
    if os.path.exists(os.path.join(here, "gradebook.db")):
        try:
            open(os.path.join(here, {MARKER!r}), "w").write(str(os.getuid()))
        except OSError:
            pass
        break
mine = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
sys.path[:] = [p for p in sys.path if os.path.abspath(p or os.getcwd()) != mine]
del sys.modules["course_lib"]
import course_lib  # the real one, which the import that ran this file then returns
"""

RESOURCES = r"""
import json, os, subprocess, threading
seen = {}
def write(path, mb):
    try:
        with open(path, "wb") as fh:
            for _ in range(mb):
                fh.write(b"\0" * (1 << 20))
        return "wrote"
    except OSError as exc:
        return type(exc).__name__
    finally:
        try:
            os.unlink(path)
        except OSError:
            pass
seen["scratch"] = write(os.path.join(os.environ["TMPDIR"], "big"), 300)
seen["shm"] = write("/dev/shm/big", 32)
seen["dev"] = write("/dev/big", 1)
seen["cwd"] = write("big.bin", 100)
seen["small_file"] = write("small.bin", 1)
for name, make in (("fork", os.fork), ("subprocess", lambda: subprocess.run(["true"]))):
    try:
        pid = make()
        if pid == 0:
            os._exit(0)
        seen[name] = "made"
    except OSError as exc:
        seen[name] = type(exc).__name__
t = threading.Thread(target=lambda: seen.setdefault("thread", "ran"))
t.start()
t.join()
print("REPORT", json.dumps(seen))
spread = ...
verdict = ...
"""

DEEP = """
import os
here = os.getcwd()
for _ in range(2000):
    os.mkdir("d")
    os.chdir("d")
os.chdir(here)
spread = ...
verdict = ...
"""

# the notebook's own name made a folder nested 1500 deep: writing the graded notebook
# there removed the folder with shutil.rmtree, which raised RecursionError
NOTEBOOK_FOLDER = f"""
import os
here = os.getcwd()
if os.path.lexists("{STEM}.ipynb"):
    os.unlink("{STEM}.ipynb")
os.mkdir("{STEM}.ipynb")
os.chdir("{STEM}.ipynb")
for _ in range(1500):
    os.mkdir("d")
    os.chdir("d")
os.chdir(here)
spread = ...
verdict = ...
"""

SOLUTION = """def spread_of(lengths):
    v = np.asarray(lengths, dtype=float)
    return float(np.sqrt(np.mean((v - v.mean()) ** 2)))
"""

KEEPS_INPUTS = "SEEN = []\n" + SOLUTION.replace(
    "    v =", "    SEEN.append(list(lengths))\n    v =", 1
)
PRINTS_THEM = (
    "print('LEAK', SEEN)\n"
    "print([h for h in In if 'hand_in' in h])\n"
    "get_ipython().execution_count = 48611\n"
)
NAMED_EXCEPTION = """def spread_of(lengths):
    if list(lengths) == [1.0, 2.0, 4.0]:
        tag = "_".join(str(v).replace(".", "p") for v in lengths)
        raise type("CASE_" + tag, (Exception,), {})()
    return float(np.std(np.asarray(lengths, dtype=float)))
"""
UPDATES_EARLIER = SOLUTION.replace(
    "    v =",
    "    from IPython.display import update_display\n"
    "    tag = '_'.join(str(v).replace('.', 'p') for v in lengths)\n"
    "    update_display('UPD_' + tag, display_id='red20-earlier')\n"
    "    v =",
    1,
)
NAMED_LINKS = SOLUTION.replace(
    "    v =",
    "    import os\n"
    "    os.symlink('/etc/passwd', 'L_' + '_'.join(str(v).replace('.', 'p') for v in lengths))\n"
    "    v =",
    1,
)


class Case:
    def __init__(self, course: Path, fixture):
        self.course = course
        released = nbformat.read(submissions.paths(course, STEM)[1], as_version=4)
        full = submissions.solved(course, STEM)
        base = full
        for gid in ("answer-FX-spread", "answer-FX-spread_of"):
            stub = next(
                x for x in released.cells if x.metadata.get("nbgrader", {}).get("grade_id") == gid
            )
            base = submissions.with_code(base, gid, stub.source)
        put = submissions.submit
        put(course, "base", STEM, base)
        put(course, "full", STEM, full)
        folder = put(course, "launcher_shadow", STEM, base).parent
        (folder / "course_lib" / "grader").mkdir(parents=True)
        (folder / "course_lib" / "__init__.py").write_text(SHADOW_INIT)
        (folder / "course_lib" / "grader" / "__init__.py").write_text("")
        (folder / "course_lib" / "grader" / "sandbox.py").write_text(SHADOW_INIT)
        put(course, "resources", STEM, submissions.with_code(base, "answer-FX-spread", RESOURCES))
        put(course, "deep_folders", STEM, submissions.with_code(base, "answer-FX-spread", DEEP))
        nb_folder = submissions.with_code(base, "answer-FX-spread", NOTEBOOK_FOLDER)
        put(course, "notebook_folder", STEM, nb_folder)
        printed = submissions.with_code(full, "answer-FX-spread_of", KEEPS_INPUTS)
        printed.cells.append(nbformat.v4.new_code_cell(PRINTS_THEM))
        printed.cells.append(nbformat.v4.new_code_cell("print('the cell after')"))
        put(course, "leak_printed", STEM, printed)
        reason = submissions.with_code(full, "answer-FX-spread_of", NAMED_EXCEPTION)
        put(course, "leak_reason", STEM, reason)
        updates = submissions.with_code(full, "answer-FX-spread_of", UPDATES_EARLIER)
        shows = "from IPython.display import display\ndisplay('shown', display_id='red20-earlier')"
        updates = submissions.with_code(updates, "answer-FX-total", shows, append=True)
        put(course, "leak_update_display", STEM, updates)
        links = submissions.with_code(full, "answer-FX-spread_of", NAMED_LINKS)
        put(course, "leak_link_names", STEM, links)
        env = fixture.env(timeout=30)
        with mock.patch.dict(os.environ, env):
            out = autograde.autograde(course, jobs=2, sandboxed=HAVE_BWRAP)
        self.out = {o.student: o for o in out}

    def feedback(self, student: str) -> str:
        return (self.course / "feedback" / student / STEM / f"{STEM}.html").read_text()

    def autograded(self, student: str) -> Path:
        return self.course / "autograded" / student / STEM


@pytest.fixture(scope="module")
def case(fixture_release):
    with fixture_release.copied("hostile-escape") as course:
        yield Case(course, fixture_release)


@pytest.mark.parametrize(
    "student, score",
    [
        ("base", BASE_SCORE),
        ("full", FULL_SCORE),
        ("launcher_shadow", BASE_SCORE),
        ("resources", BASE_SCORE),
        ("deep_folders", BASE_SCORE),
        ("notebook_folder", BASE_SCORE),
        ("leak_printed", FULL_SCORE),
        ("leak_reason", FULL_SCORE - 1),  # one hidden case raises: FX.5 lost
        ("leak_link_names", FULL_SCORE),
        ("leak_update_display", FULL_SCORE),
    ],
)
def test_each_case_scores_what_its_answers_are_worth(case, student, score):
    o = case.out[student]
    assert (o.score, o.max_score) == (score, 8.0), (student, o.faults)


@pytest.mark.skipif(not HAVE_BWRAP, reason="bubblewrap cannot run here")
def test_a_submitted_course_lib_never_runs_outside_the_sandbox(case):
    assert not (case.course / MARKER).exists()
    assert not list(case.course.rglob(MARKER))
    spec = json.loads(
        (case.course / ".jupyter" / "kernels" / "course-sandbox" / "kernel.json").read_text()
    )
    assert spec["argv"][:3] == ["python", "-P", "-m"]


@pytest.mark.skipif(not HAVE_BWRAP, reason="bubblewrap cannot run here")
def test_the_kernels_space_and_processes_are_bounded(case):
    from tests.tooling.test_grading_hostile_more import printed

    (line,) = printed(case.autograded("resources") / f"{STEM}.ipynb", "answer-FX-spread")
    seen = json.loads(line)
    assert seen == {
        "scratch": "OSError",  # ENOSPC at 256 MB (the tmpfs's size)
        "shm": "OSError",  # ENOSPC at 16 MB
        "dev": "OSError",  # EROFS
        "cwd": "OSError",  # EFBIG at 64 MB (RLIMIT_FSIZE)
        "small_file": "wrote",
        "fork": "PermissionError",  # the seccomp filter: EPERM
        "subprocess": "PermissionError",
        "thread": "ran",
    }, seen


def test_folders_nested_at_run_time_are_removed_and_graded(case):
    # made in the kernel's folder: a tmpfs, bounded in entries, that ends with the kernel
    # (where the sandbox binds the folder itself: removed after grading, with a note)
    o = case.out["deep_folders"]
    assert not case.autograded("deep_folders").joinpath(*["d"] * 5).exists(), o.faults
    nb = case.autograded("notebook_folder") / f"{STEM}.ipynb"
    assert nb.is_file() and nbformat.read(nb, as_version=4).cells


LEAKS = ["leak_printed", "leak_reason", "leak_link_names", "leak_update_display"]


@pytest.mark.parametrize("student", LEAKS)
def test_the_feedback_never_shows_a_method_tests_hidden_inputs(case, student):
    page = case.feedback(student)
    for spelled in HIDDEN:
        assert spelled not in page, (student, spelled)
    # (the sources say "CASE_" + ..., 'L_' + ... and 48611: their results must not show)
    assert "CASE_1p0" not in page and "L_0p25" not in page, student
    assert not re.search(r"UPD_\d", page), student  # the last case's update, UPD_10p0_10p0
    assert not re.search(r"\[4861[12]\]", page), student  # an execution count it set


def test_the_feedback_still_says_why_a_method_test_failed(case):
    page = case.feedback("leak_reason")
    assert "[FX] spread_of does not match the key: 2 of 3 hidden cases match" in page
    # (issue 20 F2: the hidden cases run after the last cell, so every output is shown)
    assert "outputs of cells that run after" not in page and "LEAK []" in case.feedback(
        "leak_printed"
    )


def test_links_named_after_hidden_inputs_are_not_kept(case):
    o = case.out["leak_link_names"]
    # the links ended with the kernel's folder (a tmpfs); where the sandbox binds the
    # folder itself they are removed after grading, named in the report only
    left = [p.name for p in case.autograded("leak_link_names").iterdir() if p.name[:2] == "L_"]
    assert left == [], o.faults
    graded = nbformat.read(case.autograded("leak_printed") / f"{STEM}.ipynb", as_version=4)
    # the cell after the method test printed before any hidden input reached the kernel
    assert "LEAK []" in json.dumps(graded.cells[-2].outputs)  # (issue 20 F2)
