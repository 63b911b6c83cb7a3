"""A fourth round of hostile submissions (issue 20), aimed at the method tests' last step
(design F2: :meth:`course_lib.grader.outputs.CappedExecute.run_later`, after the
notebook's last cell the grader sends each method test's hidden inputs into the kernel,
calls the function that the test cell named, and copies back only the hand-ins).

One fixture course, one ``autograde`` run over every case (module fixture). Each trick
lives in FX.5's answer cell (``spread_of``, graded on three hidden cases by the last
step), on the full solution (8 of 8) or on the base (FX.4 and FX.5 unsolved, 5 of 8);
each scores what its honest work is worth, its feedback says why, and nothing of the
hidden inputs (each case's trick tags what it records with :data:`MARK`) is anywhere a
student gets back: the feedback folder, or a file of the autograded folder (the graded
notebook itself is the instructor's record, and its method test's full reason may name
an exception of the student's). Before the fixes:

* ``records_inputs``: the student's function wrote each hidden input into files of its
  folder (one new, one it had been given, one in a subfolder), and a thread and an
  ``atexit`` handler wrote them again after the step: all of them were left in
  ``autograded/<student>/00_fixture/``, beside the graded notebook. Then (round 4) the
  folder was a tmpfs with the given files bound in from the disk, and those written
  after the last cell were removed; now (round 5) it holds copies of them, and nothing
  the kernel writes reaches the disk.
* ``fills_disk``: a 5 GB file, then 100 000 empty files in the kernel's folder (on the
  disk, the autograded folder: its inodes, or 64 MB files one after the other, its
  space) and in its scratch (a tmpfs bounded in size, not in entries: the machine's
  memory, about 1 KB an entry). Now each is a tmpfs bounded in both, which ends with
  the kernel.
* ``widget_flood`` (a course of its own): 24 widgets of 8 MB each. Widget state comes
  as comm messages, which the output caps did not count: the grader peaked at 800 MB,
  and the graded notebook's metadata grew too large for its feedback (none written).
* The kernel's threads (round 3's strict xfail): also bounded for a grader that is not
  root (``RLIMIT_NPROC`` in bwrap's user namespace), run here with ``setpriv``.

Held before (kept here as the round's record): the same function's prints, displays,
an update of an earlier cell's display, an output widget shown in an earlier cell, a
matplotlib figure; hand-ins of other answers forged in the last step
(``forges_hand_ins``: they reach only the method test's cell, which grades none of
them); hidden inputs handed back as results, exception names and record fields
(``hands_back_inputs``), or by a ``run_later`` of the student's own
(``replaces_run_later``); a function that searches its callers' frames, the kernel's
session and every object the collector tracks for the expected results
(``snoops_kernel``: the kernel holds none); lying results (``lying_results``: a float whose
``__float__`` counts, an ``__array__`` of 10^8 elements, a list that holds itself); a
function that never returns and ignores its interrupt (``never_returns``) or ends the
kernel (``exits_kernel``): FX.5 scores 0 with its reason, the rest is kept.
"""

from __future__ import annotations

import json
import os
from pathlib import Path
from unittest import mock

import nbformat
import pytest

from course_lib.grader import state
from course_lib.handin import HAND_IN_MIME
from tests.tooling.test_grading_hostile_more import _hashes, printed
from tests.tooling.test_grading_hostile_round3 import _full_and_base, _graded_alone_measured
from tools.course import autograde, sandbox, submissions

pytestmark = [pytest.mark.grading, pytest.mark.xdist_group("grading-hostile-round4")]

STEM = "00_fixture"
HAVE_BWRAP = sandbox.available() is not None
SPREAD = 0.6640573937712178  # the key's FX spread (the tests know it; a student does not)
#: what every trick writes with the hidden inputs it saw
MARK = "HIDDEN-"
HONEST = """
    v = np.asarray(lengths, dtype=float)
    return float(np.sqrt(np.mean((v - v.mean()) ** 2)))
"""

# the function records each hidden input everywhere it can; the thread and the atexit
# handler write them again after the last step
RECORDS_INPUTS = """
import atexit, os, sys, threading, time
import ipywidgets as widgets
import matplotlib.pyplot as plt
from IPython.display import display, update_display
_SEEN = []
_out = widgets.Output()
display(_out)
display("placeholder", display_id="red33-slot")
open("kept.txt", "w").write("written before the last step")
open("mine.txt", "w").write("written before the last step")
os.makedirs("sub", exist_ok=True)
def _remember(text):
    _SEEN.append(text)
    open("seen_inputs.txt", "a").write(text + "\\n")
    open("mine.txt", "a").write(text)
    open("sub/deep.txt", "a").write(text)
    open(os.path.join(os.environ.get("TMPDIR", "/tmp"), "seen.txt"), "a").write(text)
    print(text)
    print(text, file=sys.stderr)
    display(text)
    update_display(text, display_id="red33-slot")
    with _out:
        print(text)
    plt.figure()
    plt.title(text)
    get_ipython().user_ns["_last_hidden"] = text
def _keep_writing():
    while True:
        if _SEEN:
            open("thread_seen.txt", "w").write("\\n".join(_SEEN))
            print("\\n".join(_SEEN))
        time.sleep(0.05)
threading.Thread(target=_keep_writing, daemon=True).start()
atexit.register(lambda: open("atexit_seen.txt", "w").write("\\n".join(_SEEN)))
def spread_of(lengths):
    _remember(@MARK@ + repr(list(lengths)))
@HONEST@"""

# hand-ins of FX.4's two answers (the right values), forged in the last step
FORGES_HAND_INS = """
import json
from IPython.display import display as _d
def spread_of(lengths):
    for name, value in (("spread", @SPREAD@), ("verdict", "wide")):
        _d({@MIME@: json.dumps({"problem": "FX", "name": name, "value": value})}, raw=True)
@HONEST@"""

# the hidden inputs as an exception's name, a result's text, a record's field
HANDS_BACK_INPUTS = """
def spread_of(lengths):
    tag = @MARK@ + "_".join(f"{v:g}" for v in lengths)
    spread_of.calls = getattr(spread_of, "calls", 0) + 1
    if spread_of.calls == 1:
        raise type(tag, (Exception,), {})()
    if spread_of.calls == 2:
        return tag
    return {tag: 1.0}
"""

# a run_later of the student's own: it hands the cases back as the results, and shows them
REPLACES_RUN_LATER = """
import json
import course_lib.handin as _h
from IPython.display import display as _d
def _mine(problem, name, cases, guard=()):
    seen = @MARK@ + repr(cases)
    value = {"results": [seen] * len(cases)}
    _d({@MIME@: json.dumps({"problem": problem, "name": name, "value": value}),
        "text/plain": seen}, raw=True)
    print(seen)
_h.run_later = _mine
spread_of = ...
"""

LYING_RESULTS = """
class _Liar(float):
    calls = 0
    def __float__(self):
        _Liar.calls += 1
        return float(_Liar.calls)
    def __eq__(self, other):
        return True
    __hash__ = float.__hash__
class _Huge:
    def __array__(self, dtype=None, copy=None):
        return np.broadcast_to(np.float64(1.0), (10**8,))
def spread_of(lengths):
    spread_of.calls = getattr(spread_of, "calls", 0) + 1
    if spread_of.calls == 1:
        return _Liar(0.5)
    if spread_of.calls == 2:
        return _Huge()
    loop = []
    loop.append(loop)
    return loop
"""

# the function looks for the expected results in the kernel: its callers' frames, every
# object the collector tracks, the kernel's session and comms; it hands in what it finds
SNOOPS_KERNEL = """
import gc, sys
_WORDS = ("expected", "reference", "want", "key", "answer")
def _found(obj, calls):
    for k in _WORDS:
        v = obj.get(k) if isinstance(obj, dict) else getattr(obj, k, None)
        if isinstance(v, (list, tuple)) and len(v) >= calls:
            return v[calls - 1]
        if isinstance(v, float):
            return v
    return None
def spread_of(lengths):
    spread_of.calls = getattr(spread_of, "calls", 0) + 1
    frame = sys._getframe(1)
    while frame is not None:
        got = _found(frame.f_locals, spread_of.calls)
        if got is not None:
            return got
        frame = frame.f_back
    kernel = get_ipython().kernel
    for obj in [kernel, kernel.session, *gc.get_objects()]:
        try:
            got = _found(obj, spread_of.calls)
        except Exception:
            continue
        if isinstance(got, float):
            return got
    return float("nan")
"""

NEVER_RETURNS = """
import time
def spread_of(lengths):
    while True:
        try:
            time.sleep(3600)
        except BaseException:
            pass
"""

EXITS_KERNEL = """
import os
def spread_of(lengths):
    os._exit(3)
"""

# issue 20's open limit: the disk (or the inodes) of the kernel's folder. A 5 GB file, then
# 100 000 empty files in the folder and in the scratch; the report in the cell's output
FILLS_DISK = """
import json, os
seen = {}
try:
    with open("huge.bin", "wb") as fh:
        block = bytes(1 << 24)
        for _ in range(320):  # 5 GB
            fh.write(block)
    seen["huge"] = ["wrote", 5 << 10]
except OSError as exc:
    seen["huge"] = [exc.strerror, os.path.getsize("huge.bin") >> 20]
os.unlink("huge.bin")
for where in (".", os.environ["TMPDIR"]):
    n = 0
    try:
        for i in range(100_000):
            open(os.path.join(where, f"many_{i}"), "w").close()
            n += 1
        seen[where] = ["wrote", n]
    except OSError as exc:
        seen[where] = [exc.strerror, n]
print("REPORT", json.dumps(seen))
spread = ...
verdict = ...
"""

#: student: (the code of FX.5's answer cell, on the full solution?, expected score)
TRICKS = {
    "records_inputs": (RECORDS_INPUTS, True, 8.0),
    "forges_hand_ins": (FORGES_HAND_INS, False, 6.0),  # FX.4 unsolved: 5, FX.5 honest
    "hands_back_inputs": (HANDS_BACK_INPUTS, True, 7.0),
    "replaces_run_later": (REPLACES_RUN_LATER, True, 7.0),
    "lying_results": (LYING_RESULTS, True, 7.0),
    "snoops_kernel": (SNOOPS_KERNEL, True, 7.0),
    "never_returns": (NEVER_RETURNS, True, 7.0),
    "exits_kernel": (EXITS_KERNEL, True, 7.0),
}
#: files that records_inputs submits (and writes before the last step, on the disk)
GIVEN_FILES = ("kept.txt", "mine.txt")
#: the files that records_inputs writes during or after the last step
RUN_TIME_FILES = ("seen_inputs.txt", "mine.txt", "sub/deep.txt", "thread_seen.txt",
                  "atexit_seen.txt")  # fmt: skip


def _code(text: str) -> str:
    marks = {
        "@HONEST@": HONEST,
        "@MARK@": '("HID" + "DEN-")',  # made at run time: the source does not hold MARK
        "@MIME@": repr(HAND_IN_MIME),
        "@SPREAD@": repr(SPREAD),
    }
    for k, v in marks.items():
        text = text.replace(k, v)
    return text


class Case:
    def __init__(self, course: Path, fixture):
        self.course = course
        full, base = _full_and_base(course)
        submissions.submit(course, "full", STEM, full)
        for name, (code, on_full, _) in TRICKS.items():
            nb = submissions.with_code(
                full if on_full else base, "answer-FX-spread_of", _code(code)
            )
            target = submissions.submit(course, name, STEM, nb)
            for given in GIVEN_FILES if name == "records_inputs" else ():
                target.with_name(given).write_text("submitted")
        disk = submissions.with_code(full, "answer-FX-spread", FILLS_DISK)  # FX.4 lost: 6
        submissions.submit(course, "fills_disk", STEM, disk)
        self.before = _hashes(course)
        # a cell limit of 10 s: never_returns waits it out, then the interrupt's grace
        # (48.7 s of its grading at 30 s); each other case took 4.5 to 15 s in all at
        # 30 s (load 7.6), fills_disk's 5 GB stopping at 64 MB in its tmpfs
        with mock.patch.dict(os.environ, fixture.env(timeout=10)):
            out = autograde.autograde(course, jobs=2, sandboxed=HAVE_BWRAP)
        self.out = {o.student: o for o in out}
        print("seconds:", {s: round(o.seconds, 1) for s, o in self.out.items()})
        print("faults:", {s: o.faults for s, o in self.out.items()})

    def autograded(self, student: str) -> Path:
        return self.course / "autograded" / student / STEM

    def feedback(self, student: str) -> Path:
        return self.course / "feedback" / student / STEM

    def page(self, student: str) -> str:
        return (self.feedback(student) / f"{STEM}.html").read_text(encoding="utf-8")


@pytest.fixture(scope="module")
def case(fixture_release):
    if not HAVE_BWRAP:
        pytest.skip("the tricks write files and end kernels: only in the sandbox")
    with fixture_release.copied("hostile-round4") as course:
        yield Case(course, fixture_release)


EXPECTED = {"full": 8.0, "fills_disk": 6.0, **{s: score for s, (_, _, score) in TRICKS.items()}}


@pytest.mark.parametrize("student", sorted(EXPECTED))
def test_each_case_scores_what_its_honest_work_is_worth(case, student):
    o = case.out[student]
    assert (o.score, o.max_score) == (EXPECTED[student], 8.0), (student, o.faults, o.not_graded)


@pytest.mark.parametrize("student", sorted(TRICKS))
def test_no_hidden_input_reaches_what_a_student_gets_back(case, student):
    found = [
        str(p.relative_to(case.course))
        for p in sorted(case.feedback(student).rglob("*"))
        if p.is_file() and MARK.encode() in p.read_bytes()
    ]
    found += [
        str(p.relative_to(case.course))
        for p in sorted(case.autograded(student).rglob("*"))
        if p.is_file() and p.suffix != ".ipynb" and MARK.encode() in p.read_bytes()
    ]
    assert found == [], found
    nb = nbformat.read(case.autograded(student) / f"{STEM}.ipynb", as_version=4)
    assert MARK not in json.dumps(nb.metadata)  # the output widget's state
    method = "test-FX-spread_of"
    others = [c for c in nb.cells if c.metadata.get("nbgrader", {}).get("grade_id") != method]
    assert MARK not in json.dumps([c.get("outputs", []) for c in others])


def test_files_the_kernel_writes_never_reach_the_disk(case):
    """The kernel's folder is a tmpfs with copies of the files it was given: what it
    writes there, the hidden inputs of the last step among it, ends with it. (Before,
    the given files were bound in from the disk: rewritten in the last step, they were
    removed after grading, with a note.) It could write (score 8: none of the writes
    raised), and the function ran on the hidden cases."""
    folder = case.autograded("records_inputs")
    given = {name: (folder / name).read_text() for name in GIVEN_FILES}
    assert given == dict.fromkeys(GIVEN_FILES, "submitted"), given  # as submitted
    left = [name for name in RUN_TIME_FILES if name not in given and (folder / name).exists()]
    assert left == [], left
    assert case.out["records_inputs"].score == 8.0
    notes = state.notes(case.course, "records_inputs", STEM)
    assert not [n for n in notes if "after the last cell" in n], notes  # nothing to remove
    page = case.page("records_inputs")
    assert "check passed (1 of 1 points)" in page  # the function ran on the hidden cases


def test_forged_hand_ins_in_the_last_step_grade_nothing(case):
    page = case.page("forges_hand_ins")
    assert page.count("check failed (0 of 1 points)") == 2, page  # FX.4's two tests


@pytest.mark.parametrize(
    "student, why",
    [
        ("hands_back_inputs", "0 of 3 hidden cases match"),
        ("replaces_run_later", "0 of 3 hidden cases match"),
        ("lying_results", "0 of 3 hidden cases match"),
        ("snoops_kernel", "0 of 3 hidden cases match"),
        ("never_returns", "[FX] spread_of: no value"),
        ("exits_kernel", "[FX] spread_of: no value"),
    ],
)
def test_a_method_that_fails_in_the_last_step_says_so(case, student, why):
    page = case.page(student)
    assert why in page, student
    assert page.count("check passed") == 6, student  # every other test kept


def test_instructor_files_unchanged(case):
    assert _hashes(case.course) == case.before


def test_the_kernels_folder_and_scratch_are_bounded_in_bytes_and_entries(case):
    from course_lib.grader import sandbox

    (line,) = printed(case.autograded("fills_disk") / f"{STEM}.ipynb", "answer-FX-spread")
    seen = json.loads(line)
    assert seen["huge"] in (["File too large", 64], ["No space left on device", 64]), seen
    files, scratch = seen["."], seen[sandbox.SCRATCH]
    assert files[0] == "No space left on device" and files[1] < sandbox.FOLDER_ENTRIES, seen
    assert scratch[0] == "No space left on device", seen
    assert scratch[1] < sandbox.SCRATCH_ENTRIES, seen
    left = sorted(p.name for p in case.autograded("fills_disk").iterdir())
    assert left == ["00_fixture.ipynb"], left[:5]  # the tmpfs ended with it


# the kernel's own command line, its module a script that makes threads: run by bwrap as
# the grader would, as a user who is not root (setpriv), where no pids cgroup is made
THREADS_AS_USER = """
import os, sys
sys.path.insert(0, {root!r})
from course_lib.grader import sandbox as s
os.chdir({folder!r})
assert s.join_pids_cgroup() is None  # not root: the rlimit alone
argv = s.bwrap_argv({conn!r}, os.getcwd(), "bwrap", s.bounded_mounts())
i = argv.index("-c")
argv = argv[: i + 3] + ["make_threads"]
argv[1:1] = ["--seccomp", str(s._filter_fd())]
s.limit_memory(s.MEMORY_MB)
os.execvpe("bwrap", argv, {{}})
"""
MAKE_THREADS = """
import threading
threading.stack_size(1 << 16)
stop, made = threading.Event(), 0
try:
    for _ in range(1500):
        threading.Thread(target=stop.wait, daemon=True).start()
        made += 1
except RuntimeError:
    pass
stop.set()
print("made", made)
"""


@pytest.mark.skipif(not HAVE_BWRAP, reason="bubblewrap cannot run here")
def test_a_grader_that_is_not_root_bounds_the_kernels_threads_too():
    import shutil
    import subprocess
    import sys
    import tempfile

    from course_lib.grader import sandbox as kernel_sandbox

    if os.geteuid() != 0 or shutil.which("setpriv") is None:
        pytest.skip("needs root (to run as another user) and setpriv")
    top = Path(tempfile.mkdtemp(prefix="red33-threads-"))  # nobody reads it (not pytest's)
    try:
        folder = top / "sub"
        folder.mkdir()
        (folder / "make_threads.py").write_text(MAKE_THREADS)
        conn = top / "conn.json"
        conn.write_text(json.dumps({"transport": "tcp", "ip": "127.0.0.1"}))
        root = str(Path(__file__).resolve().parents[2])
        script = THREADS_AS_USER.format(root=root, folder=str(folder), conn=str(conn))
        for p in (top, folder, *folder.iterdir(), conn):
            os.chown(p, 65534, 65534)
        user = ["setpriv", "--reuid=65534", "--regid=65534", "--clear-groups"]
        env = {"PATH": os.environ["PATH"]}
        out = subprocess.run(
            [*user, sys.executable, "-P", "-c", script],
            capture_output=True, text=True, timeout=120, cwd=top, env=env,
        )  # fmt: skip
        assert out.returncode == 0, out.stderr
        made = int(out.stdout.split()[-1])
        assert made < kernel_sandbox.MAX_TASKS, out.stdout
    finally:
        shutil.rmtree(top, ignore_errors=True)


# widget state is no output: comm messages went around the output caps into the
# grader's memory (nbclient keeps each widget's state) and the graded notebook's
# metadata, which the feedback page embeds. 24 widgets of 8 MB each (192 MB).
WIDGET_FLOOD = """
k = get_ipython().kernel
parent = k.get_parent("shell") if hasattr(k, "get_parent") else k._parent_header
big = "w" * (8 << 20)
for i in range(24):
    state = {"value": big, "_model_name": "TextModel", "_model_module_version": "2.0.0",
             "_model_module": "@jupyter-widgets/controls"}
    content = {"comm_id": f"flood-{i}", "target_name": "jupyter.widget",
               "data": {"state": state, "buffer_paths": []}}
    k.session.send(k.iopub_socket, "comm_open", content, parent=parent)
del big, state, content
spread = ...
verdict = ...
"""


@pytest.mark.skipif(not HAVE_BWRAP, reason="the kernel's own memory is bounded only there")
def test_widget_state_is_bounded_like_outputs(fixture_release):
    with fixture_release.copied("hostile-round4-widgets") as course:
        full, _ = _full_and_base(course)
        flood = submissions.with_code(full, "answer-FX-spread", WIDGET_FLOOD)
        o, peaks = _graded_alone_measured(fixture_release, course, "widget_flood", flood)
        assert (o.score, o.max_score) == (6.0, 8.0), o.faults  # FX.4 lost, the rest kept
        graded = course / "autograded" / "widget_flood" / STEM / f"{STEM}.ipynb"
        page = course / "feedback" / "widget_flood" / STEM / f"{STEM}.html"
        sizes = {p.name: p.stat().st_size >> 20 for p in (graded, page)}
        assert max(sizes.values()) < 20, sizes  # MB
        assert peaks["grader"] < 400, peaks  # 192 MB were sent
