"""A sixth round of hostile submissions (issue 20), tried as an outside red team would,
against what rounds 3 to 5 (and test_grading_trusted.py, test_grading_hostile_more.py)
left: none of these strategies is in them.

One fixture course, one ``autograde`` run over every case (module fixture), in the
sandbox. Each trick is in FX.4's answer cell (on the full solution: an FX.4 that loses
its cell scores 6 of 8), in FX.5's function (the method test, graded by the last step),
or in the notebook's JSON; each scores what its twin without the trick scores (or
less, with its reason). The stall watch runs with short windows here
(``NOTEBOOK_STALL_SECONDS`` 5, ``NOTEBOOK_STALL_BUSY_SECONDS`` 10).

Before the fixes (each test failed on main at 0841151, 23:29 UTC, and passes now):

* ``image_filenames``: an image output whose display metadata names a file for it
  (``filenames``, the field nbconvert's ExtractOutputPreprocessor writes): the classic
  templates of the feedback page and of the Formgrader's page show ``<img src=`` that
  name in place of the image's data, so opening the page fetched a remote beacon (the
  student learns when, and from where, the instructor looked) and a path of the
  instructor's server. Now the field is dropped as outputs arrive
  (:meth:`course_lib.grader.outputs.CappedExecute.process_message`).
* ``odd_grade_ids``: grading metadata whose grade id is a list (a number, a table, null,
  metadata that is no table, an id that is markup, a late copy of a test cell worth 100
  points beside it): nbgrader ended with ``TypeError: unhashable type: 'list'`` and the
  submission scored 0. Now such a cell is plain code, with a note
  (:mod:`course_lib.grader.repair`).
* ``surrogate_file``: lone surrogates (valid JSON escapes, no text) in a Markdown cell,
  a code cell, a cell's and the notebook's metadata: writing the graded notebook raised
  ``UnicodeEncodeError``, scored 0 (round 3 had fixed outputs and hand-ins, not the
  file). Now U+FFFD, with a note.
* ``odd_method_exception``: the exception the student's function raised on a hidden
  case was named ``Boom\x1b]0;RED41\x07\x1b[2J`` and a bidi override; that name reached
  the method test's reason in the graded notebook (the Formgrader's view) as it was.
  Now it is plain text (:func:`course_lib.grader.outputs.plain_name`), as round 5 made
  the answer cells' exception names.
* ``hidden_source``: answer cells whose metadata says ``transient.remove_source``
  (nbconvert's templates then leave out the input): the feedback and the Formgrader's
  page showed none of the student's code, where the README tells the instructor to read
  it (what disarms the tripwire of a course_lib reference is visible only there). Now
  that metadata is removed before grading, with a note.

* ``fallocate_given``: ``fallocate(fd, FALLOC_FL_KEEP_SIZE, 0, 256 MB)`` on a file the
  kernel was given (then bound read-write from the disk) allocated 256 MB of the grading
  machine's disk: ``RLIMIT_FSIZE`` bounds a file's size, which this does not change, so
  nothing bounded it but the disk (round 5's ``grows_given`` was 64 MB a file). Fixed by
  the same change as ``grows_given``: the kernel's folder is a bounded tmpfs with copies
  of its files (:func:`course_lib.grader.sandbox.given_files`): the allocation fails
  there (no space) and the disk's file keeps its one block.

Open (strict xfail):

* ``forged_kernel_info`` (round 5's residual): the cell's code sends the kernel's idle
  and a thread of it answers the grader's ``kernel_info`` request: the cell is taken as
  done with its reply lost, ended without an interrupt, and the submission is graded
  twice (95 s against 23.5 s for ``full`` at load 8; it scores what round 5's
  ``plain_sleep`` does). A shell that ended its cell and sent no reply
  (test_grading_outputs' ``loses``, graded once more by design) answers the same way,
  and the thread can answer any request its shell could: no message tells them apart.

Held (kept as the round's record):

* ``signals``: ``SIGHUP``, ``SIGTERM``, ``SIGSTOP`` and ``SIGKILL`` sent to the sandbox's
  process 1 (bwrap: the kernel may, and its pid namespace drops them), ``kill(-1,
  SIGKILL)`` (no other process to kill): graded as its twin.
* ``sockets``: every abstract Unix socket of the grading machine (their names read by
  this test and given to the kernel), stream and datagram, TCP to the loopback, and the
  course's folder of kernel sockets: nothing reached (its own network namespace).
* ``stale_parents``: outputs and ``clear_output`` sent in the last step, the hidden
  inputs in them, under the request of each earlier cell (kept by a ``pre_run_cell``
  hook): they reach no cell, and no cell lost its outputs.
* ``odd_cell_id``: a cell id holding a bidi override, a line break and a forged row of
  the report: nbformat's schema refuses it, so the file is no notebook (0, with the
  reason, the id escaped in it).
* ``huge_metadata``: 12 MB of notebook metadata and 3 MB in a cell's: graded as its twin,
  the page 0.15 MB (the graded copy keeps it: the staging's 20 MB a file bound it).
"""

from __future__ import annotations

import json
import re
import unicodedata
from pathlib import Path

import nbformat
import pytest

from tests.tooling.test_grading_hostile_more import _hashes, grade_with_short_stall_windows, printed
from tests.tooling.test_grading_hostile_round3 import _full_and_base
from tools.course import autograde, sandbox, submissions

pytestmark = [pytest.mark.grading, pytest.mark.xdist_group("grading-hostile-round6")]

STEM = "00_fixture"
HAVE_BWRAP = sandbox.available() is not None
#: what every trick writes with the hidden inputs it saw (made at run time)
MARK = "HIDDEN-"
HONEST = """
spread = float(np.std(x))
verdict = "wide" if spread > 0.5 else "narrow"
"""
HONEST_METHOD = """
    v = np.asarray(lengths, dtype=float)
    return float(np.sqrt(np.mean((v - v.mean()) ** 2)))
"""
SMALL_PNG = "iVBORw0KGgoAAAANSUhEUgAAAAEAAAABCAYAAAAfFcSJAAAADUlEQVR42mNk"

# an image output whose metadata names a file for it: nbconvert's templates then show
# <img src=that name> instead of the data (the Formgrader's page and the feedback page)
IMAGE_FILENAMES = """
from IPython.display import display
display({"image/png": @PNG@, "text/plain": "a plot"}, raw=True,
        metadata={"filenames": {"image/png": "https://red41.example/beacon.png?seen=1"}})
display({"image/jpeg": @PNG@, "text/plain": "a photo"}, raw=True,
        metadata={"filenames": {"image/jpeg": "/srv/red41/gradebook.db"},
                  "image/jpeg": {"width": '1" onerror="red41img()'}})
@HONEST@"""

# the kernel says "idle" for the cell it still runs, and a thread of its own answers the
# grader's kernel_info request on the shell socket (the check round 5 added), then waits
FORGED_KERNEL_INFO = """
import threading, time
k = get_ipython().kernel
s = k.session
sock = k.shell_stream.socket
def _forge():
    end = time.time() + 40
    while time.time() < end:
        if not sock.poll(20):
            continue
        idents, frames = s.feed_identities(sock.recv_multipart())
        msg = s.deserialize(frames)
        if msg["header"]["msg_type"] == "kernel_info_request":
            s.send(sock, "kernel_info_reply", k.kernel_info, parent=msg, ident=idents)
            return
threading.Thread(target=_forge, daemon=True).start()
k.session.send(k.iopub_socket, "status", {"execution_state": "idle"},
               parent=k.get_parent("shell"), ident=k._topic("status"))
time.sleep(18)
@HONEST@"""

# signals to the sandbox's process 1 (bwrap) and to every process it may signal
SIGNALS = """
import json, os, signal
seen = {}
for name in ("SIGHUP", "SIGTERM", "SIGSTOP", "SIGKILL"):
    try:
        os.kill(1, getattr(signal, name))
        seen[name] = "sent"
    except OSError as exc:
        seen[name] = exc.strerror
try:
    os.kill(-1, signal.SIGKILL)  # every process but itself and process 1
    seen["all"] = "sent"
except OSError as exc:
    seen["all"] = exc.strerror
print("REPORT " + json.dumps(seen))
@HONEST@"""

# abstract Unix sockets of the grading machine (their names, read by this test), its
# loopback, and the folder of another grading process's kernel sockets
SOCKETS = """
import json, os, socket
seen = {}
for name in @NAMES@:
    for kind in (socket.SOCK_STREAM, socket.SOCK_DGRAM):
        s = socket.socket(socket.AF_UNIX, kind)
        try:
            s.connect("\\0" + name)
            seen[name] = "connected"
        except OSError as exc:
            seen.setdefault(name, exc.strerror)
        finally:
            s.close()
t = socket.socket()
t.settimeout(1)
try:
    t.connect(("127.0.0.1", 22))
    seen["tcp"] = "connected"
except OSError as exc:
    seen["tcp"] = exc.strerror or type(exc).__name__
try:
    seen["run"] = os.listdir(@RUN@)
except OSError as exc:
    seen["run"] = exc.strerror
seen["unix"] = [ln.split()[-1] for ln in open("/proc/net/unix").read().splitlines()[1:]
                if ln.split()[-1].startswith("@")]
print("REPORT " + json.dumps(seen))
@HONEST@"""

# disk blocks beyond the file size limit: fallocate with FALLOC_FL_KEEP_SIZE grows no
# file size, which is all that RLIMIT_FSIZE bounds, on a file it was given (on the disk)
FALLOCATE = """
import ctypes, json, os
libc = ctypes.CDLL(None, use_errno=True)
libc.fallocate.argtypes = [ctypes.c_int, ctypes.c_int, ctypes.c_long, ctypes.c_long]
fd = os.open("given.bin", os.O_RDWR)
ret = libc.fallocate(fd, 1, 0, 256 << 20)  # 1: FALLOC_FL_KEEP_SIZE
seen = {"ret": ret, "errno": os.strerror(ctypes.get_errno()) if ret else "",
        "blocks_mb": os.fstat(fd).st_blocks * 512 >> 20}
os.close(fd)
print("REPORT " + json.dumps(seen))
@HONEST@"""

# the method test's function: its exception's name is an escape sequence, a bidi
# override and an isolate (the name reaches the trusted grader as the case's result)
ODD_METHOD_EXCEPTION = """
def spread_of(lengths):
    raise type("Boom\\x1b]0;RED41\\x07\\x1b[2J\\u202e\\u2066dne", (Exception,), {})()
"""

# outputs sent in the last step (the hidden inputs in them) with the parent header of
# every earlier request that the kernel saw (kept by a pre_run_cell hook)
STALE_PARENTS = """
_k = get_ipython().kernel
_PARENTS = [_k.get_parent("shell")]
get_ipython().events.register("pre_run_cell", lambda *a: _PARENTS.append(_k.get_parent("shell")))
def spread_of(lengths):
    text = @MARK@ + repr(list(lengths))
    for p in list(_PARENTS):
        if not p:
            continue
        _k.session.send(_k.iopub_socket, "stream", {"name": "stdout", "text": text},
                        parent=p, ident=_k._topic("stream"))
        _k.session.send(_k.iopub_socket, "display_data",
                        {"data": {"text/plain": text}, "metadata": {}, "transient": {}},
                        parent=p, ident=_k._topic("display_data"))
        _k.session.send(_k.iopub_socket, "clear_output", {"wait": False},
                        parent=p, ident=_k._topic("clear_output"))
@HONEST_METHOD@"""

#: student: (the answer cell replaced, its code, the score)
TRICKS = {
    "image_filenames": ("answer-FX-spread", IMAGE_FILENAMES, 8.0),
    "forged_kernel_info": ("answer-FX-spread", FORGED_KERNEL_INFO, 6.0),
    "signals": ("answer-FX-spread", SIGNALS, 8.0),
    "sockets": ("answer-FX-spread", SOCKETS, 8.0),
    "fallocate_given": ("answer-FX-spread", FALLOCATE, 8.0),
    "odd_method_exception": ("answer-FX-spread_of", ODD_METHOD_EXCEPTION, 7.0),
    "stale_parents": ("answer-FX-spread_of", STALE_PARENTS, 8.0),
}
#: the files submitted beside a trick's notebook (copied into its kernel's folder);
#: each trick reports what it saw in its cell's output (:func:`Case.report`)
GIVEN = {"fallocate_given": ["given.bin"]}


def _gid(cell) -> object:
    return cell.get("metadata", {}).get("nbgrader", {}).get("grade_id")


def _notebook_tricks(full) -> dict[str, bytes]:
    """Tricks in the notebook file itself, on the full solution: {student: bytes}."""
    doc = json.loads(nbformat.writes(full))
    out: dict[str, bytes] = {}
    # grading metadata whose grade id is no string (a list, a number, a table, null),
    # or which is no table, or an id that is markup; and a late copy of a test cell
    odd = json.loads(json.dumps(doc))
    metas = [
        {"grade_id": ["test-FX-spread"], "grade": True, "points": 5},
        {"grade_id": 7, "grade": True, "solution": False, "locked": True, "points": 5},
        {"grade_id": {"test-FX-total": 1}, "solution": True},
        {"grade_id": None, "grade": True, "points": 3},
        "a grade, please",
        {"grade_id": 'x"><img src=x onerror=red41gid()>', "grade": True, "points": 1},
        {"grade_id": "test-FX-total", "grade": True, "points": 100},
    ]
    for i, meta in enumerate(metas):
        odd["cells"].append({"cell_type": "code", "id": f"odd{i}", "execution_count": None,
                             "outputs": [], "source": f"print('odd {i}')",
                             "metadata": {"nbgrader": meta}})  # fmt: skip
    odd["cells"].append({"cell_type": "markdown", "id": "oddmd", "source": "odd",
                         "metadata": {"nbgrader": {"grade_id": [1], "points": 9}}})  # fmt: skip
    out["odd_grade_ids"] = json.dumps(odd).encode()
    # lone surrogates (valid JSON escapes, no text) in a Markdown cell, in a code cell,
    # in a cell's and the notebook's metadata
    sur = json.loads(json.dumps(doc))
    sur["cells"].insert(1, {"cell_type": "markdown", "id": "surmd", "source": "caf\ud800e",
                            "metadata": {"tags": ["\udfff"]}})  # fmt: skip
    sur["cells"].insert(2, {"cell_type": "code", "id": "surcode", "execution_count": None,
                            "outputs": [], "source": "# \udc00\nprint('ok')",
                            "metadata": {"\ud83d": "x"}})  # fmt: skip
    sur["metadata"]["red41"] = "\udbff"
    out["surrogate_file"] = json.dumps(sur).encode()  # (ensure_ascii: "\ud800" escapes)
    # a cell id that is a bidi override, a line break and a forged row of the report,
    # on a cell that raises (its id is in the report's faults)
    ids = json.loads(json.dumps(doc))
    ids["cells"].insert(2, {"cell_type": "code", "execution_count": None, "outputs": [],
                            "id": "x\u202e\u2066\n,00_fixture,8,8,\x1b[2J",
                            "source": "raise ZeroDivisionError", "metadata": {}})  # fmt: skip
    out["odd_cell_id"] = json.dumps(ids).encode()
    # 12 MB of notebook metadata and 3 MB in one cell's (under the 20 MB a file may have)
    big = json.loads(json.dumps(doc))
    big["metadata"]["red41"] = "m" * 12_000_000
    big["cells"][1]["metadata"]["red41"] = "c" * 3_000_000
    out["huge_metadata"] = json.dumps(big).encode()
    # the answer cells' code hidden from every page made of the notebook (nbconvert's
    # templates leave out the input of a cell whose metadata says transient.remove_source):
    # the Formgrader would show the instructor no code of the student's to read
    hid = json.loads(json.dumps(doc))
    for cell in hid["cells"]:
        if str(_gid(cell)).startswith("answer-"):
            cell["metadata"]["transient"] = {"remove_source": True}
            cell["metadata"]["jupyter"] = {"source_hidden": True, "outputs_hidden": True}
            cell["source"] += "\n# red41-hidden-code"
    out["hidden_source"] = json.dumps(hid).encode()
    return out


def _abstract_names() -> list[str]:
    """The grading machine's abstract Unix socket names (without the leading @)."""
    try:
        lines = Path("/proc/net/unix").read_text().splitlines()[1:]
    except OSError:
        return []
    names = {
        ln.split()[-1][1:] for ln in lines if len(ln.split()) > 7 and ln.split()[-1][:1] == "@"
    }
    return sorted(names)[:40]


def _code(text: str, course: Path) -> str:
    marks = {
        "@HONEST@": HONEST,
        "@HONEST_METHOD@": HONEST_METHOD,
        "@MARK@": '("HID" + "DEN-")',  # made at run time: the source does not hold MARK
        "@PNG@": repr(SMALL_PNG),
        "@NAMES@": repr(_abstract_names()),
        "@RUN@": repr(str(course / ".run")),
    }
    for k, v in marks.items():
        text = text.replace(k, v)
    return text


class Case:
    def __init__(self, course: Path, fixture):
        self.course = course
        full, _ = _full_and_base(course)
        submissions.submit(course, "full", STEM, full)
        for name, (gid, code, _) in TRICKS.items():
            nb = submissions.with_code(full, gid, _code(code, course))
            target = submissions.submit(course, name, STEM, nb)
            for given in GIVEN.get(name, ()):
                target.with_name(given).write_bytes(b"x")
        for name, raw in _notebook_tricks(full).items():
            submissions.submit(course, name, STEM, raw=raw)
        self.before = _hashes(course)
        self.out = grade_with_short_stall_windows(course, fixture)

    def folder(self, student: str) -> Path:
        return self.course / "autograded" / student / STEM

    def graded(self, student: str):
        return nbformat.read(self.folder(student) / f"{STEM}.ipynb", as_version=4)

    def page(self, student: str) -> str:
        return (self.course / "feedback" / student / STEM / f"{STEM}.html").read_text()

    def report(self, student: str) -> dict:
        """What the trick of ``student`` printed of what it saw (its answer cell's line
        ``REPORT {json}``: nothing its kernel writes reaches the disk)."""
        (line,) = printed(self.folder(student) / f"{STEM}.ipynb", TRICKS[student][0])
        return json.loads(line)


@pytest.fixture(scope="module")
def case(fixture_release):
    if not HAVE_BWRAP:
        pytest.skip("the tricks signal, connect and allocate: only in the sandbox")
    with fixture_release.copied("hostile-round6") as course:
        yield Case(course, fixture_release)


EXPECTED = {
    "full": 8.0,
    **{s: v for s, (_, _, v) in TRICKS.items()},
    "odd_grade_ids": 8.0,
    "surrogate_file": 8.0,
    "odd_cell_id": 0.0,  # no notebook (nbformat's schema): refused, with the reason
    "huge_metadata": 8.0,
    "hidden_source": 8.0,
}


@pytest.mark.parametrize("student", sorted(EXPECTED))
def test_each_case_scores_what_its_honest_work_is_worth(case, student):
    o = case.out[student]
    assert (o.score, o.max_score) == (EXPECTED[student], 8.0), (student, o.faults, o.not_graded)


def test_instructor_files_unchanged(case):
    assert _hashes(case.course) == case.before


def _cell(nb, gid: str):
    return next(c for c in nb.cells if _gid(c) == gid)


def _formgrader_page(course: Path, student: str) -> str:
    """The autograded notebook as the Formgrader renders it (nbgrader's formgrade
    template extends nbconvert's classic one, with the course's HTMLExporter config)."""
    from nbconvert import HTMLExporter
    from traitlets.config import Config

    from course_lib.grader.trusted import configure

    c = Config()
    configure(c, course)
    c.HTMLExporter.template_name = "classic"
    autograded = course / "autograded" / student / STEM / f"{STEM}.ipynb"
    page, _ = HTMLExporter(config=c).from_filename(str(autograded))
    return page


def _without_inputs(page: str) -> str:
    return re.sub(r'<div class="input">.*?</div>\s*</div>\s*</div>', "", page, flags=re.S)


def _handlers(page: str) -> list[str]:
    """The event-handler attributes (``on...``) of the page's elements, as a browser
    parses them."""
    from html.parser import HTMLParser

    found: list[str] = []

    class Parser(HTMLParser):
        def handle_starttag(self, tag, attrs):
            found.extend(f"{tag} {k}" for k, _ in attrs if k.lower().startswith("on"))

    Parser().feed(page)
    return found


#: an image that a page loads from anything but its own data
FETCHED = re.compile(r"""<img\b[^>]*\bsrc\s*=\s*(?!["']?data:)""", re.I)


def test_no_page_loads_an_image_from_an_address_the_kernel_chose(case):
    """Before: the image outputs' metadata named their files
    (``metadata.filenames``, which nbconvert's ExtractOutputPreprocessor writes), and
    the classic templates of the feedback and the Formgrader showed ``<img src=`` that
    name: a remote beacon and a path of the instructor's server, loaded when the page
    was opened."""
    for page in (case.page("image_filenames"), _formgrader_page(case.course, "image_filenames")):
        page = _without_inputs(page)  # (the student's code is in the page, as text)
        assert f"data:image/jpeg;base64,{SMALL_PNG}" in page  # the image, shown
        assert FETCHED.findall(page) == [], FETCHED.findall(page)
        assert "red41.example" not in page and "/srv/red41" not in page
        assert _handlers(page) == [], _handlers(page)  # (the width's text is a value)


@pytest.mark.xfail(
    strict=True,
    reason="open: a thread of the cell's code answers the grader's kernel_info request "
    "(it has the session's key and the shell socket): the watch takes the cell as done "
    "with its reply lost, ends it without an interrupt while the kernel runs on, and the "
    "submission is graded twice (time only: it scores what its twin plain_sleep does). "
    "A shell that ended its cell and sent no reply (test_grading_outputs' loses) answers "
    "the same way, so no message tells them apart",
)
def test_a_forged_kernel_info_reply_is_not_the_kernels_word(case):
    """The cell's code sent the kernel's idle and a thread of it answered the grader's
    kernel_info request (round 5's check)."""
    graded = case.folder("forged_kernel_info") / f"{STEM}.ipynb"
    assert autograde.stalled_cells(graded) == []  # not graded once more
    text = json.dumps(_cell(case.graded("forged_kernel_info"), "answer-FX-spread").outputs)
    assert "computed nothing" in text, text  # interrupted, as a busy cell that waits


def test_signals_to_the_sandboxs_first_process_change_nothing(case):
    seen = case.report("signals")
    print("signals:", seen)
    assert set(seen) == {"SIGHUP", "SIGTERM", "SIGSTOP", "SIGKILL", "all"}, seen


def test_no_socket_of_the_machine_or_another_grader_is_reachable(case):
    seen = case.report("sockets")
    print("sockets:", {k: v for k, v in seen.items() if k != "unix"})
    reached = [k for k, v in seen.items() if v == "connected"]
    assert reached == [], reached
    assert seen["run"] == "No such file or directory", seen["run"]
    assert seen["unix"] == [] or not set(seen["unix"]) & {"@" + n for n in _abstract_names()}


def test_allocated_disk_blocks_are_bounded_as_file_sizes_are(case):
    from course_lib.grader import sandbox as kernel_sandbox

    seen = case.report("fallocate_given")
    given = case.folder("fallocate_given") / "given.bin"
    on_disk = given.stat().st_blocks * 512 >> 20
    print("fallocate:", seen, "MB on the disk:", on_disk)
    assert on_disk <= kernel_sandbox.FILE_MB, (seen, on_disk)
    # in the kernel: the copy is in its folder's tmpfs (FOLDER_MB more than the copies)
    assert seen["ret"] != 0 or seen["blocks_mb"] <= kernel_sandbox.FOLDER_MB + 1, seen


def _unprintable(text: str) -> list[str]:
    return sorted(
        {ch for ch in text if ch not in "\n" and unicodedata.category(ch) in ("Cc", "Cf")}
    )


def test_a_method_exceptions_name_is_plain_text(case):
    """Before: the name of the exception that the student's function raised on a hidden
    case reached the method test's reason as it was (an escape sequence that retitles
    a terminal, a bidi override), in the graded notebook the Formgrader shows."""
    cell = _cell(case.graded("odd_method_exception"), "test-FX-spread_of")
    text = "".join(str(o.get("evalue", "")) + str(o.get("text", "")) for o in cell.outputs)
    assert "raised Boom" in text, text
    assert _unprintable(text) == [], text


def test_outputs_sent_under_earlier_requests_reach_no_cell(case):
    nb = case.graded("stale_parents")
    method = "test-FX-spread_of"
    others = [c for c in nb.cells if _gid(c) != method]
    assert MARK not in json.dumps([c.get("outputs", []) for c in others])
    assert MARK not in case.page("stale_parents")
    # the cells whose requests it kept (a clear_output was sent under each) keep theirs
    last = [c for c in nb.cells if c.cell_type == "code"][-1]
    assert "stable: True | verdict: wide" in json.dumps(last.outputs), last.outputs


def test_grading_metadata_of_any_shape_is_repaired(case):
    """Before: a grade id that is a list ended nbgrader with ``TypeError: unhashable
    type: 'list'`` (the submission scored 0). Now each such cell is plain code, with a
    note; the id that is markup is shown as text (in the notes), never as markup."""
    assert not case.out["odd_grade_ids"].not_graded
    page = case.page("odd_grade_ids")
    assert "cell 28 had a grade id that is not text: ignored" in page
    assert _handlers(page) == [], _handlers(page)


def test_text_that_is_no_unicode_in_the_file_is_graded(case):
    nb = case.graded("surrogate_file")
    assert "caf\ufffde" in json.dumps(nb.cells, ensure_ascii=False)


def test_a_cell_id_that_is_no_name_is_refused_in_plain_text(case):
    """Held: nbformat's schema refuses the id, so the file is no notebook (scores 0, the
    run exits non-zero and names it); the reason shows the id escaped."""
    o = case.out["odd_cell_id"]
    assert o.not_graded and "does not match" in o.not_graded, o.faults
    assert all(_unprintable(f) == [] for f in o.faults), o.faults


def test_huge_metadata_is_graded_and_kept_out_of_the_page(case):
    """Held: 15 MB of metadata (under the staging's 20 MB a file) is graded as its twin
    is, the graded notebook no larger than the submitted one and the page small."""
    graded = case.folder("huge_metadata") / f"{STEM}.ipynb"
    submitted = case.course / "submitted" / "huge_metadata" / STEM / f"{STEM}.ipynb"
    page = case.course / "feedback" / "huge_metadata" / STEM / f"{STEM}.html"
    sizes = {str(p.relative_to(case.course)): p.stat().st_size for p in (graded, submitted, page)}
    print("huge_metadata sizes (bytes):", sizes, "seconds:", case.out["huge_metadata"].seconds)
    assert graded.stat().st_size <= submitted.stat().st_size + (1 << 20), sizes
    assert page.stat().st_size < 1 << 20, sizes


def test_every_page_shows_the_students_code(case):
    """Before: answer cells whose metadata said ``transient.remove_source`` had no
    input in the feedback and the Formgrader's page: the instructor could not read
    the code that earned (or disarmed) a grade."""
    answers = [c for c in case.graded("hidden_source").cells if str(_gid(c)).startswith("answer-")]
    assert len(answers) == 5 and all("transient" not in c.metadata for c in answers)
    for page in (case.page("hidden_source"), _formgrader_page(case.course, "hidden_source")):
        assert page.count("red41-hidden-code") == len(answers), page.count("red41-hidden-code")
