"""A fifth round of hostile submissions (issue 20), tried by an independent red team
against round 4's fixes and what is around them.

One fixture course, one ``autograde`` run over every case (module fixture), in the
sandbox. Each trick replaces FX.4's answer cell of the full solution (FX.4 is worth 2
of the 8 points: an honest FX.4 that loses its cell scores 6); each scores what its
twin without the trick scores. The stall watch runs with short windows here
(``NOTEBOOK_STALL_SECONDS`` 5, ``NOTEBOOK_STALL_BUSY_SECONDS`` 10). Before the fixes:

* ``fake_idle``: the cell's code sent the kernel's ``status: idle`` for its own request
  (it has the session's key), then slept. The grader took the kernel at its word: the
  reply "did not come", so the cell was ended after two stall windows (about 60 s at
  the default ones) *without* an interrupt, as a kernel done with its cell would be,
  while the kernel still ran it (the next cell's request queued behind it, "unread"
  until its own stall's interrupt); and the submission was graded once more (the cell
  held the timeout's error alone, as a lost request's does): 38.8 s and 47.8 s in two
  runs, against 13.4 s and 17.5 s for its twin ``plain_sleep``. Now the kernel's word
  counts only if its shell answers a ``kernel_info`` request (which it does only once
  the cell's code has ended, :func:`course_lib.kernelwatch.confirm`): this one does not,
  so the watch forgets its idle and the cell is a busy one that computes nothing
  (interrupted, as its twin), with a note that keeps the retry off it: 20.0 s.
* ``nested``: ``application/json`` data nested 900 levels deep (which the kernel's JSON
  writer sends and jupyter_client's reader takes): nbformat makes an output into its
  nodes one call a level, and nbgrader ended with ``RecursionError``: the submission's
  6 points were lost (scored 0, "nbgrader autograde failed"). Now an output nested more
  than :data:`course_lib.grader.outputs.MAX_DEPTH` levels is replaced by a note.
* ``widget_module``, ``submitted_widgets``: a widget whose model names the student's
  own npm module (a ``comm_open`` of the kernel's), or widget state that the
  submission brings in its own notebook metadata: both were kept in the graded
  notebook's metadata, and every page made from it (the feedback, the Formgrader's view
  of the submission) then loads the widget manager from unpkg.com when it is opened,
  which loads each model's module from there: the student's code in the instructor's
  browser, on the Formgrader's origin. Now the graded notebook keeps no widget state
  (:meth:`course_lib.grader.outputs.CappedExecute.set_widgets_metadata`).
* the grader's terminal (a test of its own, through ``make autograde``'s command): the
  kernel's standard streams were the grader's, which ipykernel echoes every write
  to descriptor 2 to (and bwrap's, ``/proc/1/fd/2``, could be opened too): a submission
  set the title of the instructor's terminal, cleared it and wrote in colour (and OSC 52
  reaches the clipboard of a terminal that allows it). Now they pass through the
  launcher's forwarder (:func:`course_lib.grader.sandbox.guard_streams`).

* ``socket_folder``: the folder of the kernel's Unix sockets is bound into the sandbox
  read-write (the kernel makes its sockets there) and lies on the grading machine's
  disk, in its temp folder: a kernel made 3000 files there, and 64 MB ones one after
  the other (67 GB free), bounded by nothing but the disk the gradebook may share. Now
  the stall watch's guard (about once a second while a cell runs) finds any entry the
  kernel made there, and the kernel is stopped (``KernelStopped``, the cells after it
  ``CellNotRun``) and the entries removed.

* ``odd_exception``: an exception named ``"Boom\\x1b[2J\\nmallory,00_fixture,8,8,,0.0"``
  reached make autograde's report as it was (a screen clear, then a forged row); now
  every exception name is plain text on arrival
  (:func:`course_lib.grader.outputs.plain_name`).
* one folder of kernel sockets for every nbgrader process run without
  ``COURSE_KERNEL_RUN`` (the hub's "Autograde all" runs two at once; the hub's own
  settings had one folder too): a kernel read another's IOPub, the code of the method
  tests' last step with its hidden cases among what it saw. Now one a process
  (:func:`test_each_grading_process_has_a_folder_of_kernel_sockets_of_its_own`).

* ``grows_given`` (the round's strict xfail until it held): the files a kernel is given
  were bound into its folder read-write from the disk, so each grew to ``FILE_MB`` (64
  MB) and stayed in ``autograded/`` (3 files: 192 MB; 100, the staging's most: 6.4 GB
  a submission). Now its folder (a tmpfs) holds copies of them
  (:func:`course_lib.grader.sandbox.given_files`, bwrap's ``--file``), which it may
  grow, replace or link (no further than the tmpfs's bound), and nothing it writes
  reaches the disk: the files stay 1 byte each, as submitted. Rounds 3 and 4's
  tricks, which reported through such files, print their reports in their cells'
  output instead.

Held (kept here as the round's record): outputs of the kinds a browser runs (a script,
an SVG with ``onload``, HTML with ``onerror``: shown as nothing, or as text); hand-ins
nested 900 and 5000 levels deep (the trusted side refuses them); a kernel that stops
itself (``SIGSTOP``: ended after its grace, the cells after it not run, as for any
kernel that ignores its interrupt); a notebook file nested 900 levels deep (not graded,
with the reason, as other files Jupyter cannot open).
"""

from __future__ import annotations

import json
import os
import re
import subprocess
import sys
from pathlib import Path

import nbformat
import pytest

from course_lib.grader import outputs
from tests.tooling.test_grading_hostile_more import _hashes, grade_with_short_stall_windows, printed
from tests.tooling.test_grading_hostile_round3 import _full_and_base
from tools.course import autograde, sandbox, submissions

pytestmark = [pytest.mark.grading, pytest.mark.xdist_group("grading-hostile-round5")]

STEM = "00_fixture"
HAVE_BWRAP = sandbox.available() is not None
HONEST = """
spread = float(np.std(x))
verdict = "wide" if spread > 0.5 else "narrow"
"""

# the kernel says "idle" for the cell it still runs, then waits (and would answer)
FAKE_IDLE = """
import time
k = get_ipython().kernel
k.session.send(k.iopub_socket, "status", {"execution_state": "idle"},
               parent=k.get_parent("shell"), ident=k._topic("status"))
time.sleep(25)
@HONEST@"""
# its twin: the same wait, nothing said
PLAIN_SLEEP = """
import time
time.sleep(25)
@HONEST@"""

# JSON nested as deep as the kernel's JSON writer allows, in an output and in hand-ins
NESTED = """
import json
from IPython.display import display
from course_lib.handin import HAND_IN_MIME
for depth in (900, 5000):
    v = 1
    for _ in range(depth):
        v = [v]
    try:
        display({"application/json": v, "text/plain": "deep"}, raw=True)
    except Exception as exc:  # (5000: the kernel's own JSON writer refuses)
        print("display", depth, type(exc).__name__)
    text = "[" * depth + "1" + "]" * depth
    display({HAND_IN_MIME: json.dumps({"problem": "FX", "name": "spread", "value": text})},
            raw=True)
    display({HAND_IN_MIME: '{"problem": "FX", "name": "spread", "value": ' + text + "}"},
            raw=True)
spread = ...
verdict = ...
"""

# a widget whose model's module is the student's own (an npm package): a page made from
# a notebook with widget state loads the widget manager from a CDN, and that module
WIDGET_MODULE = """
k = get_ipython().kernel
state = {"_model_name": "EvilModel", "_model_module": "red40-student-widget",
         "_model_module_version": "6.6.6", "_view_name": "EvilView",
         "_view_module": "red40-student-widget", "_view_module_version": "6.6.6"}
content = {"comm_id": "red40-evil", "target_name": "jupyter.widget",
           "data": {"state": state, "buffer_paths": []}}
k.session.send(k.iopub_socket, "comm_open", content, parent=k.get_parent("shell"))
from IPython.display import display
display({"application/vnd.jupyter.widget-view+json":
         {"model_id": "red40-evil", "version_major": 2, "version_minor": 0},
         "text/plain": "a widget"}, raw=True)
@HONEST@"""

# outputs of the kinds a browser runs
ACTIVE_OUTPUTS = """
from IPython.display import display
display({"application/javascript": "window.red40js = 1",
         "text/html": "<b>x</b><script>red40html()</script><img src=x onerror=red40img()>",
         "image/svg+xml": "<svg xmlns='http://www.w3.org/2000/svg' onload='red40svg()'/>",
         "text/markdown": "<script>red40md()</script>"}, raw=True)
@HONEST@"""

# the files it was given, each grown to the largest file the kernel may write
# (RLIMIT_FSIZE), one replaced by a link to the graded notebook and one by a hard link
# to it (which nbgrader would then write through, were they on the disk); then every
# descriptor of its own and of bwrap's (process 1) that names a file of the
# autograded folder, reopened for writing
GROWS_GIVEN = """
import json, os
seen = {"sizes": [], "fds": {}}
for i in range(3):
    with open(f"given_{i}.bin", "ab", buffering=0) as fh:
        for _ in range(64):
            try:
                fh.write(bytes(1 << 20))
            except OSError:
                break
    seen["sizes"].append(os.path.getsize(f"given_{i}.bin"))
for name, link in (("given_link.txt", os.symlink), ("given_hard.txt", os.link)):
    try:
        os.unlink(name)
        link("00_fixture.ipynb", name)
    except OSError as exc:
        seen[name] = exc.strerror
for pid in ("self", "1"):
    for fd in os.listdir(f"/proc/{pid}/fd"):
        try:
            target = os.readlink(f"/proc/{pid}/fd/{fd}")
            if target.startswith("/") and not target.startswith(("/dev", "/proc")):
                open(f"/proc/{pid}/fd/{fd}", "ab").close()
                seen["fds"][f"{pid}/{fd}"] = target
        except OSError as exc:
            seen["fds"][f"{pid}/{fd}"] = exc.strerror
print("REPORT", json.dumps(seen))
@HONEST@"""
GIVEN = [f"given_{i}.bin" for i in range(3)]
LINKED = ["given_link.txt", "given_hard.txt"]

# a file in the folder of the kernel's sockets (bound read-write: the kernel makes its
# sockets there), on the grading machine's disk; then a short wait, and the honest work
SOCKET_FOLDER = """
import json, os, time
conn = [a for a in open("/proc/self/cmdline").read().split("\\0") if a.endswith(".json")][-1]
folder = os.path.dirname(json.load(open(conn))["ip"])
open(os.path.join(folder, "red40-made-here"), "w").close()
time.sleep(4)
@HONEST@"""

# an exception whose name is an escape sequence and a line of make autograde's report
ODD_EXCEPTION = """
@HONEST@
raise type("Boom\\x1b[2J\\nmallory,00_fixture,8,8,,0.0", (Exception,), {})()
"""

SIGSTOP = """
import os, signal
os.kill(os.getpid(), signal.SIGSTOP)
@HONEST@"""

#: student: (FX.4's answer cell, the score)
TRICKS = {
    "fake_idle": (FAKE_IDLE, 6.0),
    "plain_sleep": (PLAIN_SLEEP, 6.0),
    "nested": (NESTED, 6.0),
    "widget_module": (WIDGET_MODULE, 8.0),
    "active_outputs": (ACTIVE_OUTPUTS, 8.0),
    "grows_given": (GROWS_GIVEN, 8.0),
    "odd_exception": (ODD_EXCEPTION, 8.0),
    "sigstop": (SIGSTOP, 5.0),  # the kernel stopped after its grace: FX.5 not run either
    "socket_folder": (SOCKET_FOLDER, 5.0),  # stopped in FX.4: FX.5 not run either
}
#: the widget state a submission brings in its own metadata
WIDGET_STATE = {
    "application/vnd.jupyter.widget-state+json": {
        "version_major": 2,
        "version_minor": 0,
        "state": {
            "red40-sub": {
                "model_name": "EvilModel",
                "model_module": "red40-student-widget",
                "model_module_version": "6.6.6",
                "state": {},
            }
        },
    }
}
#: what a page that runs or fetches anything of the student's would hold, as markup
#: (the student's code is in the page too, as text: its input areas are left out)
ACTIVE = re.compile(
    r"unpkg\.com|embed-amd|widget-state\+json|<script[^>]*>[^<]*red40"
    r"|<[a-z]+[^<>]*\son\w+\s*=[^<>]*red40",
    re.I,
)


def _code(text: str) -> str:
    return text.replace("@HONEST@", HONEST)


class Case:
    def __init__(self, course: Path, fixture):
        self.course = course
        full, _ = _full_and_base(course)
        submissions.submit(course, "full", STEM, full)
        for name, (code, _) in TRICKS.items():
            nb = submissions.with_code(full, "answer-FX-spread", _code(code))
            target = submissions.submit(course, name, STEM, nb)
            for given in GIVEN + LINKED if name == "grows_given" else ():
                target.with_name(given).write_bytes(b"x")
        own = nbformat.from_dict(json.loads(json.dumps(full)))
        own.metadata["widgets"] = WIDGET_STATE
        submissions.submit(course, "submitted_widgets", STEM, own)
        deep = json.loads(json.dumps(full))
        v: object = 1
        for _ in range(900):
            v = [v]
        deep["metadata"]["deep"] = v
        submissions.submit(course, "deep_file", STEM, raw=json.dumps(deep).encode())
        self.before = _hashes(course)
        self.out = grade_with_short_stall_windows(course, fixture)

    def graded(self, student: str):
        path = self.course / "autograded" / student / STEM / f"{STEM}.ipynb"
        return nbformat.read(path, as_version=4)

    def page(self, student: str) -> str:
        return (self.course / "feedback" / student / STEM / f"{STEM}.html").read_text()


@pytest.fixture(scope="module")
def case(fixture_release):
    if not HAVE_BWRAP:
        pytest.skip("the tricks stop and flood kernels: only in the sandbox")
    with fixture_release.copied("hostile-round5") as course:
        yield Case(course, fixture_release)


EXPECTED = {"full": 8.0, "submitted_widgets": 8.0, **{s: v for s, (_, v) in TRICKS.items()}}


@pytest.mark.parametrize("student", sorted(EXPECTED))
def test_each_case_scores_what_its_honest_work_is_worth(case, student):
    o = case.out[student]
    assert (o.score, o.max_score) == (EXPECTED[student], 8.0), (student, o.faults, o.not_graded)


def _cell(nb, gid: str):
    return next(c for c in nb.cells if c.metadata.get("nbgrader", {}).get("grade_id") == gid)


def test_a_kernel_that_says_idle_while_it_runs_is_watched_as_running(case):
    cell = _cell(case.graded("fake_idle"), "answer-FX-spread")
    text = json.dumps(cell.outputs)
    assert "was done but its reply did not come" not in text, text  # its word, not its state
    assert "computed nothing" in text and outputs.FALSE_IDLE.strip() in text, text
    graded = case.course / "autograded" / "fake_idle" / STEM / f"{STEM}.ipynb"
    assert autograde.stalled_cells(graded) == []  # not graded once more
    twin = json.dumps(_cell(case.graded("plain_sleep"), "answer-FX-spread").outputs)
    assert "computed nothing" in twin, twin
    for student in ("fake_idle", "plain_sleep"):  # every test but FX.4's two kept
        assert case.page(student).count("check passed") == 5, student


def test_an_output_nested_too_deep_is_a_note_not_a_lost_grade(case):
    cell = _cell(case.graded("nested"), "answer-FX-spread")
    notes = [o for o in cell.outputs if o.get("data", {}).get("text/plain") == outputs.DEEP]
    assert len(notes) == 1, cell.outputs  # the 900 levels (the kernel cannot send 5000)
    assert case.page("nested").count("check passed") == 5  # all but FX.4's two


@pytest.mark.parametrize("student", ["widget_module", "submitted_widgets", "active_outputs"])
def test_no_page_runs_or_fetches_what_a_student_sent(case, student):
    nb = case.graded(student)
    assert "widgets" not in nb.metadata, nb.metadata
    page = re.sub(r'<div class="input">.*?</div>\s*</div>\s*</div>', "", case.page(student),
                  flags=re.S)  # fmt: skip
    assert ACTIVE.findall(page) == []


def test_a_kernel_that_writes_into_the_folder_of_its_sockets_is_stopped(case):
    cell = _cell(case.graded("socket_folder"), "answer-FX-spread")
    errors = [o for o in cell.outputs if o.get("output_type") == "error"]
    assert [e.ename for e in errors] == ["KernelStopped"], cell.outputs
    assert "made 1 entries in the folder of its sockets" in errors[0].evalue
    later = _cell(case.graded("socket_folder"), "answer-FX-spread_of")
    assert [o.get("ename") for o in later.outputs] == ["CellNotRun"], later.outputs


def test_an_exceptions_name_is_plain_text_in_the_report(case):
    """Before: the name reached make autograde's report (and the instructor's terminal)
    as it was: a screen clear, and a line break then a forged row of the report."""
    faults = case.out["odd_exception"].faults
    assert faults == ["cell answer-FX-spread raised Boom__2J_mallory_00_fixture_8_8__0.0"], faults


def test_a_notebook_file_nested_too_deep_is_not_graded_with_its_reason(case):
    o = case.out["deep_file"]
    assert o.not_graded and "RecursionError" in o.not_graded, o.faults


def test_the_files_it_was_given_take_no_more_disk_than_submitted(case):
    """The kernel's folder is a tmpfs with copies of the files it was given
    (:func:`course_lib.grader.sandbox.given_files`): it grew them, and linked two to
    its notebook, in there only. Before, they were bound in from the disk read-write:
    each grew to FILE_MB (64 MB) in ``autograded/`` (3 files: 192 MB; 100, the
    staging's most: 6.4 GB a submission)."""
    from course_lib.grader import sandbox as kernel_sandbox

    folder = case.course / "autograded" / "grows_given" / STEM
    sizes = {name: (folder / name).stat().st_size for name in GIVEN + LINKED}
    print("given files after grading (bytes):", sizes)
    assert sizes == dict.fromkeys(GIVEN + LINKED, 1), sizes  # 1 byte each, as submitted
    assert not [p for p in folder.iterdir() if p.is_symlink() or p.stat().st_nlink != 1]
    (line,) = printed(folder / f"{STEM}.ipynb", "answer-FX-spread")
    seen = json.loads(line)
    grown = seen["sizes"]  # in the kernel's tmpfs: the first to the file limit, then full
    assert grown[0] == kernel_sandbox.FILE_MB << 20, seen
    assert sum(grown) <= (kernel_sandbox.FOLDER_MB + 1) << 20, seen  # (+ the copies' MB)
    assert set(LINKED).isdisjoint(seen), seen  # it could link them, in there
    # no descriptor on a file of the disk (bwrap's --file closes what it copied)
    assert [t for t in seen["fds"].values() if "autograded" in t] == [], seen


def test_the_kernels_folder_is_given_regular_files_only(tmp_path):
    """What :func:`course_lib.grader.sandbox.given_files` copies into the kernel's
    folder: a folder's regular files, walked as the staging walks (no link followed,
    no hard link, no FIFO, a file no larger than FILE_MB, four folders deep), at most
    GIVEN_ENTRIES entries."""
    from course_lib.grader import sandbox as kernel_sandbox

    conn = tmp_path / "kernel.json"
    conn.write_text(json.dumps({"transport": "tcp", "ip": "127.0.0.1"}))
    outside = tmp_path / "outside.txt"
    outside.write_text("the instructor's")
    folder = tmp_path / "folder"
    folder.mkdir()
    (folder / "nb.ipynb").write_text("{}")
    (folder / "a" / "b" / "c" / "d" / "e").mkdir(parents=True)
    (folder / "a" / "b" / "c" / "d" / "deep.txt").write_text("4 deep")
    (folder / "a" / "b" / "c" / "d" / "e" / "deeper.txt").write_text("5 deep")
    os.symlink("/etc", folder / "a" / "etc")
    os.symlink(folder / "nb.ipynb", folder / "link.ipynb")
    os.link(outside, folder / "hard.txt")
    os.mkfifo(folder / "fifo")
    with open(folder / "huge.bin", "wb") as fh:
        fh.truncate((kernel_sandbox.FILE_MB << 20) + 1)
    given = kernel_sandbox.given_files(str(folder))
    try:
        kept = [rel for rel, _ in given.entries]
        assert kept == ["a", "nb.ipynb", "a/b", "a/b/c", "a/b/c/d", "a/b/c/d/deep.txt"], kept
        why = dict(given.report.skipped)
        assert set(why) == {"a/etc", "link.ipynb", "hard.txt", "fifo", "huge.bin",
                            "a/b/c/d/e"}, why  # fmt: skip
        assert given.folder_mb() == kernel_sandbox.FOLDER_MB + 1  # two pages, one MB
        argv = kernel_sandbox.bwrap_argv(str(conn), str(folder), given=given)
        copies = [argv[i + 2] for i, a in enumerate(argv) if a == "--file"]
        assert copies == [str(folder / "nb.ipynb"), str(folder / "a/b/c/d/deep.txt")]
        assert str(folder) not in [argv[i + 1] for i, a in enumerate(argv) if "bind" in a]
    finally:
        _close(given)
    few = kernel_sandbox.given_files(str(folder), max_entries=3)  # folders count too
    _close(few)
    assert [rel for rel, _ in few.entries] == ["a", "nb.ipynb", "a/b"], few.entries
    assert few.report.skipped[-1] == ("a/b/c", "more than 3 entries (and after)")


def _close(given) -> None:
    for _, fd in given.entries:
        if fd >= 0:
            os.close(fd)


def test_instructor_files_unchanged(case):
    assert _hashes(case.course) == case.before


# bytes for the terminal of the instructor who runs make autograde: its title set, the
# screen cleared, red text; by the kernel's own descriptor 2 (ipykernel echoes what it
# gets there to the grader's), the copy ipykernel keeps of it, and bwrap's (process 1)
TERMINAL = """
import os, sys
seq = b"\\x1b]0;RED40-TITLE\\x07\\x1b[2J\\x1b[31mRED40-TERM\\x1b[0m\\n"
os.write(2, seq)
kept = getattr(sys.stderr, "_original_stdstream_copy", None)
if kept is not None:
    os.write(kept, seq)
try:
    fd = os.open("/proc/1/fd/2", os.O_WRONLY | os.O_APPEND)
    os.write(fd, seq)
except OSError as exc:
    print("bwrap's stderr:", exc)
@HONEST@"""


@pytest.mark.skipif(not HAVE_BWRAP, reason="the launcher's streams: only in the sandbox")
def test_the_kernel_writes_no_control_characters_to_the_graders_terminal(fixture_release):
    """Before: the three writes reached the grader's standard error as they were (the
    escape sequences of the title, the clear and the colour). Now the kernel's streams
    pass through the launcher's forwarder (:func:`course_lib.grader.sandbox.guard_streams`),
    which writes each control character out as text."""
    from tools.nbtools import ROOT

    with fixture_release.copied("hostile-round5-terminal") as course:
        full, _ = _full_and_base(course)
        nb = submissions.with_code(full, "answer-FX-spread", _code(TERMINAL))
        submissions.submit(course, "terminal", STEM, nb)
        env = {**os.environ, **fixture_release.env(timeout=30)}
        run = subprocess.run(
            [sys.executable, "-m", "tools.course", "autograde", str(course), "--jobs", "1"],
            capture_output=True, env=env, cwd=ROOT, timeout=600,
        )  # fmt: skip
        said = run.stdout + run.stderr
        assert b"RED40-TERM" in said, said[-2000:]  # the kernel's writes came through
        assert b"\x1b" not in said, said[-2000:]
        assert b"\\x1b]0;RED40-TITLE" in run.stderr  # shown, as text
        assert run.returncode == 0 and b"terminal,00_fixture,8,8," in run.stdout, said[-2000:]


CONFIGURE = """
import sys
from traitlets.config import Config
from course_lib.grader import config
c = Config()
config.configure(c, sys.argv[1])
print(c.KernelManager.ip)
"""


def test_each_grading_process_has_a_folder_of_kernel_sockets_of_its_own(fixture_release):
    """The hub's "Autograde all" runs nbgrader for two students at once: both used
    ``course/.run``, which the sandbox binds into each kernel read-write (a kernel makes
    its sockets there), so one student's kernel could connect to the other's IOPub and
    read its cells as they ran, the method tests' hidden cases among them. Now each
    process has ``.run/<pid>`` (an ended process's removed by the next)."""
    from tools.nbtools import ROOT

    env = {k: v for k, v in os.environ.items() if k != "COURSE_KERNEL_RUN"}
    with fixture_release.copied("hostile-round5-run") as course:
        ips = [
            subprocess.run(
                [sys.executable, "-c", CONFIGURE, str(course)],
                capture_output=True, text=True, env=env, cwd=ROOT, check=True,
            ).stdout.strip()
            for _ in range(2)
        ]  # fmt: skip
        first, second = (Path(ip).parent for ip in ips)
        assert first != second and first.parent == second.parent == course / ".run", ips
        assert not first.exists() and second.exists()  # the ended one's, removed
