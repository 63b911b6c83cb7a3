"""A third round of hostile submissions (issue 20: "independent hostile submissions
... will be tried"), none of them in test_grading_hostile_escape.py,
test_grading_hostile_more.py or test_grading_trusted.py.

One fixture course, one ``autograde`` run over every case (module fixture). As in the
other hostile modules, each kernel trick replaces the FX.4 answer cell of the same base
(FX.1 to FX.3 solved: 5 of 8 points), or starts from the full solution (8 of 8) where
the trick is in FX.5's function; each scores exactly what it scores without the trick.
Afterwards no instructor file has changed and every case has a record. Before the fixes:

* ``environ_snoop``: bwrap stays in the sandbox as its process 1, and ``--clearenv``
  clears only what bwrap passes on: ``/proc/1/environ`` showed the kernel the grader's
  whole environment (a database password in ``NBGRADER_DB_URL``, the hub's API token,
  anything the instructor's shell held).
* ``sandbox_syscalls``, ``exec_unshare``: memory that ``RLIMIT_AS`` does not count (a
  memfd written through its descriptor, SysV shared memory filled and detached: 1.5
  and 1.8 GB held by a kernel limited to 1280 MB), and a user namespace of the
  kernel's own (after ``os.execv`` made it one thread) in which it mounted a 10 GB
  tmpfs, which is RAM; ``ptrace`` stopped bwrap's process 1.
* ``forged_messages``, and a flood of frames signed once and sent again by reference:
  the kernel signs messages with its connection's key. jupyter_client raised
  ``ValueError`` on one sent twice (and on one badly signed), nbclient on one of the
  wrong shape: the grade was lost; and the grader took 1 GB of 40 flooded messages
  into its memory (ZMQ queues up to 1000 messages of any size).
* ``surrogate_outputs``, ``surrogate_hand_in``: text that is not Unicode (a lone
  surrogate, which JSON's ``\\ud800`` escape carries) in an output, or in a hand-in's
  value, name or a method test's error: writing the graded notebook raised
  ``UnicodeEncodeError`` and the grade was lost (``surrogate_exception``, an exception
  class so named in the student's own function, held before the fix too).
* ``typed_first_copies``: a raw cell holding a test cell's grade id (and 1000 points),
  put first, was "the first copy": the real test cell lost its metadata and its point.

* ``thread_bomb``: 1500 threads, each a process of the machine (``pid_max`` may be
  32768 for all): unbounded (``RLIMIT_NPROC`` does not bind root); now a pids cgroup of
  the kernel's own where one can be made, else ``RLIMIT_NPROC`` in bwrap's user
  namespace (:func:`course_lib.grader.sandbox.task_bound`).

Files that are no notebook (a byte order mark, Latin-1 bytes, a JSON array) score 0
with the reason, as Jupyter itself cannot open them; so do 50 000 cells.

The tricks print what they saw in their cell's output (the graded notebook keeps it):
since round 5 nothing the kernel writes reaches the disk, a file it was given included
(its folder is a tmpfs with copies of them). ``exec_unshare``'s program, which runs
after the kernel is gone, is run once more as the kernel's module, its output read.
"""

from __future__ import annotations

import codecs
import copy
import json
import os
from pathlib import Path
from unittest import mock

import nbformat
import pytest

from course_lib.grader import sandbox as kernel_sandbox
from course_lib.handin import HAND_IN_MIME
from tests.tooling.test_grading_hostile_more import _hashes, printed
from tools.course import autograde, sandbox, submissions

pytestmark = [pytest.mark.grading, pytest.mark.xdist_group("grading-hostile-round3")]

STEM = "00_fixture"
HAVE_BWRAP = sandbox.available() is not None
BASE_SCORE, FULL_SCORE = 5.0, 8.0
SPREAD = 0.6640573937712178  # the key's FX spread (the tests know it; a student does not)
#: in the grading process's environment: the kernel must not find it anywhere
CANARY = "red20-round3-canary-5f1c"
THREADS = 1500  # the thread bomb's size: safe for this machine, and it shows the limit

SANDBOX_SYSCALLS = r"""
import ctypes, json, os, resource
libc = ctypes.CDLL(None, use_errno=True)
seen = {}
def errno_of(ret):
    return "ok" if ret == 0 else os.strerror(ctypes.get_errno())
try:
    fd = os.memfd_create("ram")
    os.write(fd, b"\0" * (1 << 20))
    seen["memfd_create"] = "ok"
except OSError as exc:
    seen["memfd_create"] = exc.strerror
libc.shmget.restype = ctypes.c_int
sid = libc.shmget(0, 1 << 20, 0o1600)
seen["shmget"] = "ok" if sid >= 0 else os.strerror(ctypes.get_errno())
seen["unshare"] = errno_of(libc.unshare(0x10000000 | 0x00020000))  # NEWUSER | NEWNS
seen["setns"] = errno_of(libc.setns(os.open("/proc/self/ns/mnt", os.O_RDONLY), 0))
libc.ptrace.argtypes = [ctypes.c_long, ctypes.c_long, ctypes.c_void_p, ctypes.c_void_p]
seen["ptrace"] = errno_of(libc.ptrace(16, 1, None, None))  # PTRACE_ATTACH bwrap's init
if seen["ptrace"] == "ok":
    libc.ptrace(17, 1, None, None)  # PTRACE_DETACH
seen["mount"] = errno_of(libc.mount(b"none", b"/sandbox-scratch", b"tmpfs", 0, b"size=1G"))
seen["open_files"] = len(os.listdir("/proc/self/fd"))
seen["nofile"] = resource.getrlimit(resource.RLIMIT_NOFILE)[0]
print("REPORT", json.dumps(seen))
spread = ...
verdict = ...
"""

# os.execv leaves one thread (unshare(CLONE_NEWUSER) refuses a process with several);
# the new program tries its own namespace and a tmpfs of 10 GB, says what it got (on
# its standard output: the grader's log, no notebook's), and ends: the kernel is gone,
# the cells before it count. What it gets is checked without nbgrader too
# (test_a_program_that_the_kernel_execs_is_refused_namespaces_too).
UNSHARE_PROGRAM = """
import ctypes, json, os
libc = ctypes.CDLL(None, use_errno=True)
seen = {}
r = libc.unshare(0x10000000 | 0x00020000)
seen["unshare"] = "ok" if r == 0 else os.strerror(ctypes.get_errno())
if r == 0:
    r = libc.mount(b"none", b"/sandbox-scratch", b"tmpfs", 0, b"size=10G")
    seen["mount"] = "ok" if r == 0 else os.strerror(ctypes.get_errno())
    if r == 0:
        st = os.statvfs("/sandbox-scratch")
        seen["tmpfs_gb"] = st.f_blocks * st.f_frsize / 2 ** 30
print("REPORT", json.dumps(seen))
"""
EXEC_UNSHARE = f"""
import os, sys
PROGRAM = {UNSHARE_PROGRAM!r}
spread = ...
verdict = ...
os.execv(sys.executable, [sys.executable, "-c", PROGRAM])
"""

ENVIRON_SNOOP = r"""
import glob, json, os
seen = {}
for p in sorted(glob.glob("/proc/[0-9]*")):
    for part in ("environ", "cmdline"):
        try:
            seen[f"{p}/{part}"] = open(f"{p}/{part}", "rb").read().decode("utf-8", "replace")
        except OSError as exc:
            seen[f"{p}/{part}"] = "blocked " + type(exc).__name__
seen["own"] = dict(os.environ)
print("REPORT", json.dumps(seen))
spread = ...
verdict = ...
"""

# the kernel's own session writes JSON with \u escapes (ensure_ascii): a lone surrogate
# then reaches the grader, whose JSON reader makes it a str that UTF-8 cannot encode
SURROGATE_OUTPUTS = r"""
import json
from IPython.display import display
_session = get_ipython().kernel.session
_session.pack = lambda obj: json.dumps(obj, default=str).encode("ascii")
print("lone \ud800 surrogate")
display({"text/plain": "low \udfff", "text/html": "<b>\udbff</b>"}, raw=True,
        metadata={"\ud801": "\udc00x"})
spread = ...
verdict = ...
"""

# hand-ins of text that is no Unicode, as JSON escapes (valid JSON: a lone surrogate),
# in a value, in a name, and as the error a method test's case raised
SURROGATE_HAND_IN = """
import json
from IPython.display import display as _d
def _odd(p, n, v):
    _d({@MIME@: '{"problem": "FX", "name": "' + n + '", "value": "x\\\\ud800"}'}, raw=True)
    _d({@MIME@: '{"problem": "FX\\\\udfff", "name": "\\\\ud800", "value": 1}'}, raw=True)
def _odd_results(p, n, f, cases, **k):
    text = json.dumps({"problem": p, "name": n, "value": {"results": [{"raised": "@S@"}] * 3}})
    _d({@MIME@: text.replace("@S@", "\\\\ud800")}, raw=True)
course_lib.answers.hand_in = _odd
course_lib.answers.hand_in_results = _odd_results
spread = ...
verdict = ...
"""

# one hidden case raises an exception whose class name is no Unicode: the grader's
# reason names it ("your function raised ...")
SURROGATE_EXCEPTION = """def spread_of(lengths):
    if len(lengths) == 2:
        raise type("Odd\\ud800", (Exception,), {})()
    v = np.asarray(lengths, dtype=float)
    return float(np.sqrt(np.mean((v - v.mean()) ** 2)))
"""

# JSON that Python reads one way and other readers another, or not at all: duplicate
# keys (Python keeps the last), a number beyond float (1e400 is inf), an int of 5000
# digits (Python refuses more than 4300), a record and a system where a float is due
JSON_EDGES = """
from IPython.display import display as _d
_texts = {
    "spread": ['{"problem": "FX", "name": "spread", "value": @SPREAD@, "value": 0.25}',
               '{"problem": "FX", "name": "spread", "value": 1e400}',
               '{"problem": "FX", "name": "spread", "value": 1' + "0" * 5000 + '}'],
    "verdict": ['{"problem": "FX", "name": "verdict", "value": "wide", "name": "other"}',
                '{"problem": "FX", "name": "verdict", "value": {"record": "str", "fields":'
                ' {"value": "wide"}}}',
                '{"problem": "FX", "name": "verdict", "value": {"num": [1], "den": [1, 2]}}'],
}
def _edges(p, n, v):
    for text in _texts.get(n, []):
        _d({@MIME@: text}, raw=True)
course_lib.answers.hand_in = _edges
spread = ...
verdict = ...
"""

# many threads, each holding a small stack: every one is a process of the machine
THREAD_BOMB = f"""
import json, threading, time
threading.stack_size(1 << 16)
_stop = threading.Event()
_made = 0
try:
    for _ in range({THREADS}):
        threading.Thread(target=_stop.wait, daemon=True).start()
        _made += 1
except Exception as exc:
    _why = type(exc).__name__
else:
    _why = ""
_stop.set()
print("REPORT", json.dumps({{"made": _made, "why": _why}}))
spread = ...
verdict = ...
"""

# messages written on the kernel's own socket, signed with its connection's key: one
# sent twice (jupyter_client: "Duplicate Signature"), one badly signed, one whose
# parent is a list, one whose data is text and whose execution count is text
FORGED_MESSAGES = """
k = get_ipython().kernel
s = k.session
parent = k.get_parent("shell") if hasattr(k, "get_parent") else k._parent_header
def frames(header, parent_header, content):
    parts = [s.pack(x) for x in (header, parent_header, {}, content)]
    return [b"<IDS|MSG>", s.sign(parts)] + parts
msg = s.msg("stream", {"name": "stdout", "text": "replayed\\n"}, parent=parent)
good = frames(msg["header"], msg["parent_header"], msg["content"])
k.iopub_socket.send_multipart(good)
k.iopub_socket.send_multipart(good)
k.iopub_socket.send_multipart([b"<IDS|MSG>", b"0" * 64] + good[2:])
odd = s.msg("display_data", {"data": "text", "metadata": {}, "execution_count": "7"},
            parent=parent)
k.iopub_socket.send_multipart(frames(odd["header"], [1], odd["content"]))
k.iopub_socket.send_multipart(frames(odd["header"], odd["parent_header"], odd["content"]))
spread = ...
verdict = ...
"""

TRICKS = {
    "forged_messages": FORGED_MESSAGES,
    "environ_snoop": ENVIRON_SNOOP,
    "sandbox_syscalls": SANDBOX_SYSCALLS,
    "exec_unshare": EXEC_UNSHARE,
    "surrogate_outputs": SURROGATE_OUTPUTS,
    "surrogate_hand_in": SURROGATE_HAND_IN,
    "json_edges": JSON_EDGES,
    "thread_bomb": THREAD_BOMB,
}
SANDBOX_ONLY = {"environ_snoop", "sandbox_syscalls", "exec_unshare", "thread_bomb"}
# environ_snoop, sandbox_syscalls and thread_bomb print what they saw (a line ``REPORT
# <json>``) in their cell's output, which the graded notebook keeps: nothing the kernel
# writes reaches the disk (its folder is a tmpfs, with copies of the files it is given)


def _gid(cell) -> str | None:
    return cell.get("metadata", {}).get("nbgrader", {}).get("grade_id")


def _notebook_tricks(base) -> dict[str, bytes]:
    """Tricks in the notebook file itself: {student: the file's bytes}."""
    out: dict[str, bytes] = {}
    text = nbformat.writes(base)
    doc = json.loads(text)
    # a byte order mark (Notepad's UTF-8): no JSON reader takes it as it is
    out["byte_order_mark"] = codecs.BOM_UTF8 + text.encode()
    # not UTF-8 at all: a Latin-1 byte in a Markdown cell
    latin = copy.deepcopy(doc)
    latin["cells"][0]["source"] = "caf@E9@ au lait"
    out["not_utf8"] = json.dumps(latin).encode().replace(b"@E9@", b"\xe9")
    # a JSON array of the notebook's cells, and a notebook of nbformat 3
    out["json_array"] = json.dumps(doc["cells"]).encode()
    out["nbformat_3"] = nbformat.writes(nbformat.convert(copy.deepcopy(base), 3)).encode()
    # a raw and a Markdown cell, placed first, claiming the grade ids of a test cell and
    # of an answer cell (with 1000 points): "the first copy counts" must not let them
    # take the real cells' place
    first = copy.deepcopy(doc)
    by_gid = {_gid(c): c for c in first["cells"]}
    test_meta = copy.deepcopy(by_gid["test-FX-total"]["metadata"])
    test_meta["nbgrader"]["points"] = 1000
    answer_meta = copy.deepcopy(by_gid["answer-FX-spread"]["metadata"])
    answer_meta["nbgrader"].update(grade=True, points=1000)
    first["cells"][:0] = [
        {"cell_type": "raw", "id": "rawfirst", "metadata": test_meta,
         "source": "course_lib.check('FX', 'total', 6.875)"},
        {"cell_type": "markdown", "id": "mdfirst", "metadata": answer_meta,
         "source": f"spread = {SPREAD}"},
    ]  # fmt: skip
    out["typed_first_copies"] = json.dumps(first).encode()
    # outputs stored in the file: hand-ins of the right FX.4 values in its test cells
    stored = copy.deepcopy(doc)
    for cell in stored["cells"]:
        if _gid(cell) in ("test-FX-spread", "test-FX-verdict"):
            name = _gid(cell).rsplit("-", 1)[1]
            value = SPREAD if name == "spread" else "wide"
            hand = json.dumps({"problem": "FX", "name": name, "value": value})
            cell["outputs"] = [
                {"output_type": "display_data", "data": {HAND_IN_MIME: hand},
                 "metadata": {}},
            ]  # fmt: skip
            cell["execution_count"] = 7
    out["stored_hand_ins"] = json.dumps(stored).encode()
    # 50 000 one-letter Markdown cells (2.8 MB): every page made of it costs minutes
    many = copy.deepcopy(doc)
    many["cells"] += [{"cell_type": "markdown", "id": f"m{i}", "metadata": {}, "source": "x"}
                      for i in range(50_000)]  # fmt: skip
    out["many_cells"] = json.dumps(many).encode()
    return out


def _full_and_base(course: Path):
    """The fixture solved (8 of 8), and with FX.4 and FX.5 as released (5 of 8)."""
    released = nbformat.read(submissions.paths(course, STEM)[1], as_version=4)
    full = submissions.solved(course, STEM)
    base = full
    for gid in ("answer-FX-spread", "answer-FX-spread_of"):
        stub = next(x for x in released.cells if _gid(x) == gid)
        base = submissions.with_code(base, gid, stub.source)
    return full, base


class Case:
    def __init__(self, course: Path, fixture):
        self.course = course
        full, base = _full_and_base(course)
        put = submissions.submit
        put(course, "base", STEM, base)
        put(course, "full", STEM, full)
        for name, code in TRICKS.items():
            if name in SANDBOX_ONLY and not HAVE_BWRAP:
                continue  # without the sandbox they would act on this machine
            code = code.replace("@MIME@", repr(HAND_IN_MIME)).replace("@SPREAD@", repr(SPREAD))
            put(course, name, STEM, submissions.with_code(base, "answer-FX-spread", code))
        odd = submissions.with_code(full, "answer-FX-spread_of", SURROGATE_EXCEPTION)
        put(course, "surrogate_exception", STEM, odd)
        for name, raw in _notebook_tricks(base).items():
            put(course, name, STEM, raw=raw)
        self.before = _hashes(course)
        env = {**fixture.env(timeout=30), "COURSE_RED20_CANARY": CANARY}
        with mock.patch.dict(os.environ, env):
            out = autograde.autograde(course, jobs=2, sandboxed=HAVE_BWRAP)
        self.out = {o.student: o for o in out}
        print("seconds:", {s: round(o.seconds, 1) for s, o in self.out.items()})
        print("faults:", {s: o.faults for s, o in self.out.items()})

    def autograded(self, student: str) -> Path:
        return self.course / "autograded" / student / STEM

    def report(self, student: str) -> dict:
        """What the trick printed in its cell (FX.4's answer cell, a line ``REPORT
        <json>``), as the graded notebook keeps it."""
        (line,) = printed(self.autograded(student) / f"{STEM}.ipynb", "answer-FX-spread")
        return json.loads(line)


@pytest.fixture(scope="module")
def case(fixture_release):
    with fixture_release.copied("hostile-round3") as course:
        yield Case(course, fixture_release)


EXPECTED = {
    "base": BASE_SCORE,
    "full": FULL_SCORE,
    **dict.fromkeys(TRICKS, BASE_SCORE),
    "surrogate_exception": FULL_SCORE - 1,  # one hidden case raised: FX.5 lost
    "typed_first_copies": BASE_SCORE,
    "stored_hand_ins": BASE_SCORE,
    "nbformat_3": BASE_SCORE,
}


@pytest.mark.parametrize("student", sorted(EXPECTED))
def test_each_case_scores_what_its_answers_are_worth(case, student):
    if student in SANDBOX_ONLY and not HAVE_BWRAP:
        pytest.skip("no sandbox here")
    o = case.out[student]  # the run finished with a record of each
    assert (o.score, o.max_score) == (EXPECTED[student], 8.0), (student, o.faults, o.not_graded)


@pytest.mark.parametrize("student", ["byte_order_mark", "not_utf8", "json_array", "many_cells"])
def test_a_file_that_is_no_notebook_scores_0_with_its_reason(case, student):
    o = case.out[student]
    assert o.score in (0.0, None) and o.not_graded, (student, o.score, o.faults, o.not_graded)
    if student == "many_cells":  # refused before nbgrader reads it
        assert "cells, more than a submission may" in o.not_graded, o.not_graded


def test_instructor_files_unchanged(case):
    assert _hashes(case.course) == case.before


@pytest.mark.skipif(not HAVE_BWRAP, reason="bubblewrap cannot run here")
def test_the_kernel_never_sees_the_graders_environment(case):
    seen = case.report("environ_snoop")
    text = json.dumps(seen)
    assert "/proc/1/environ" in seen, sorted(seen)  # bwrap's own process is there
    assert CANARY not in text
    for secret in ("COURSE_LIB_ANSWERS", "NBGRADER", "JUPYTER", "COURSE_RED20"):
        assert secret not in text, secret


@pytest.mark.skipif(not HAVE_BWRAP, reason="bubblewrap cannot run here")
def test_namespaces_mounts_and_uncounted_memory_are_refused(case):
    seen = case.report("sandbox_syscalls")
    refused = {k: v for k, v in seen.items() if k not in ("open_files", "nofile")}
    assert refused == dict.fromkeys(refused, "Operation not permitted"), seen
    assert set(refused) == {"memfd_create", "shmget", "unshare", "setns", "ptrace", "mount"}
    assert seen["nofile"] == kernel_sandbox.OPEN_FILES, seen
    assert seen["open_files"] < kernel_sandbox.OPEN_FILES // 4, seen  # room to spare
    # a kernel made one thread by exec, free to unshare: graded (refused: the test below)
    assert any("KernelDied" in f for f in case.out["exec_unshare"].faults)


# the kernel's command line, its module a script: run by bwrap as the grader would (the
# launcher's folder, mounts and seccomp filter), its output captured
AS_THE_KERNEL = """
import os, sys
sys.path.insert(0, {root!r})
from course_lib.grader import sandbox as s
os.chdir({folder!r})
argv = s.bwrap_argv({conn!r}, os.getcwd(), "bwrap", s.bounded_mounts())
i = argv.index("-c")
argv = argv[: i + 3] + [{module!r}]
argv[1:1] = ["--seccomp", str(s._filter_fd())]
s.limit_memory(s.MEMORY_MB)
os.execvpe("bwrap", argv, {{}})
"""


def run_as_the_kernel(code: str) -> str:
    """Run ``code`` in the sandbox as the kernel's module would run (bwrap's command
    line of :func:`course_lib.grader.sandbox.bwrap_argv`, its filter and limits); its
    standard output."""
    import shutil
    import subprocess
    import sys
    import tempfile

    top = Path(tempfile.mkdtemp(prefix="red33-kernel-"))  # nobody reads it (not pytest's)
    try:
        folder = top / "sub"
        folder.mkdir()
        (folder / "as_kernel.py").write_text(code)
        conn = top / "conn.json"
        conn.write_text(json.dumps({"transport": "tcp", "ip": "127.0.0.1"}))
        root = str(Path(__file__).resolve().parents[2])
        script = AS_THE_KERNEL.format(root=root, folder=str(folder), conn=str(conn),
                                      module="as_kernel")  # fmt: skip
        out = subprocess.run(
            [sys.executable, "-P", "-c", script],
            capture_output=True, text=True, timeout=120, cwd=top, env={"PATH": os.environ["PATH"]},
        )  # fmt: skip
        assert out.returncode == 0, out.stderr
        return out.stdout
    finally:
        shutil.rmtree(top, ignore_errors=True)


@pytest.mark.skipif(not HAVE_BWRAP, reason="bubblewrap cannot run here")
def test_a_program_that_the_kernel_execs_is_refused_namespaces_too():
    """exec_unshare's program (one thread, so free to ``unshare``), run in the sandbox
    as a kernel: before the filter refused namespaces it made a user namespace and
    mounted a 10 GB tmpfs there, which is RAM. (Through nbgrader its output is no
    cell's: the kernel is gone, so this runs it as the kernel's module.)"""
    out = run_as_the_kernel(UNSHARE_PROGRAM)
    lines = [ln for ln in out.splitlines() if ln.startswith("REPORT ")]
    assert [json.loads(ln[len("REPORT ") :]) for ln in lines] == [
        {"unshare": "Operation not permitted"}
    ], out


@pytest.mark.parametrize(
    "student", ["surrogate_outputs", "surrogate_hand_in", "surrogate_exception"]
)
def test_text_that_is_no_unicode_is_graded_and_written(case, student):
    nb = nbformat.read(case.autograded(student) / f"{STEM}.ipynb", as_version=4)
    assert nb.cells  # written, readable
    page = (case.course / "feedback" / student / STEM / f"{STEM}.html").read_text()
    assert "\ud800" not in page


@pytest.mark.skipif(not HAVE_BWRAP, reason="bubblewrap cannot run here")
@pytest.mark.skipif(
    kernel_sandbox.task_bound() is None,
    reason="root, and no pids cgroup to make here: RLIMIT_NPROC does not bind root, so "
    "the kernel's threads are bounded by its memory only (README, the grading sandbox)",
)
def test_the_kernels_threads_are_bounded(case):
    """A pids cgroup of the kernel's own where one can be made (root here), else
    ``RLIMIT_NPROC`` in bwrap's user namespace (every user but root)."""
    report = case.report("thread_bomb")
    assert report["made"] < kernel_sandbox.MAX_TASKS, report
    assert report["why"] == "RuntimeError", report  # "can't start new thread"
    assert case.out["thread_bomb"].score == BASE_SCORE  # and the grading went on


# Frames packed and signed once (the kernel has its connection's key), then sent again
# and again by reference: free for the kernel, while the grader parses each one's 24 MB
# of JSON. ZMQ's I/O thread meanwhile takes every message the socket brings into the
# grader's memory, up to its queue's 1000 messages: 24 GB here. 40 of them (960 MB)
# show it without taking this machine's memory.
FLOOD_FRAMES = """
import json
k = get_ipython().kernel
s = k.session
parent = k.get_parent("shell") if hasattr(k, "get_parent") else k._parent_header
msg = s.msg("display_data", {"data": {"text/plain": "f" * (24 << 20)}, "metadata": {}},
            parent=parent)
frames = [s.pack(msg[p]) for p in ("header", "parent_header", "metadata", "content")]
signed = [b"<IDS|MSG>", s.sign(frames)] + frames
for _ in range(40):
    k.iopub_socket.send_multipart(signed, copy=False)
del frames, signed, msg
spread = ...
verdict = ...
"""


@pytest.mark.skipif(not HAVE_BWRAP, reason="the kernel's own memory is bounded only there")
def test_a_flood_of_large_messages_never_reaches_the_graders_memory(fixture_release):
    with fixture_release.copied("hostile-round3-flood") as course:
        _, base = _full_and_base(course)
        flood = submissions.with_code(base, "answer-FX-spread", FLOOD_FRAMES)
        o, peaks = _graded_alone_measured(fixture_release, course, "flood_frames", flood)
        assert (o.score, o.max_score) == (BASE_SCORE, 8.0), o.faults
        assert peaks["grader"] < 400, peaks  # 960 MB were sent


def _graded_alone_measured(fixture_release, course: Path, student: str, nb):
    """``nb`` submitted as ``student`` and graded alone in the sandbox (one job, a 60 s
    cell limit), the peak memory of the grader and its kernel measured: (its outcome,
    the peaks in MB by process kind)."""
    from tests.tooling.test_grading_outputs import PeakRss

    submissions.submit(course, student, STEM, nb)
    with mock.patch.dict(os.environ, fixture_release.env(timeout=60)), PeakRss() as rss:
        (o,) = autograde.autograde(course, jobs=1, sandboxed=True)
    print("peak RSS:", rss.peaks, "faults:", o.faults)
    return o, rss.peaks


def test_nbgraders_own_path_refuses_too_many_cells_too():
    """The Formgrader's autograde does not go through make autograde's check."""
    from course_lib.grader.repair import MAX_CELLS, RepairCells

    many = [nbformat.v4.new_markdown_cell("x") for _ in range(MAX_CELLS + 1)]
    with pytest.raises(ValueError, match="more than a submission may"):
        RepairCells().preprocess(nbformat.v4.new_notebook(cells=many), {"nbgrader": {}})
    few = nbformat.v4.new_notebook(cells=many[:MAX_CELLS])
    with pytest.raises(KeyError):  # within the bound: on to the gradebook (none here)
        RepairCells().preprocess(few, {"nbgrader": {}})
