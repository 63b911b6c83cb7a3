"""More hostile submissions on the fixture course (issue 20: "independent ones will be
tried"), none of them in test_grading_trusted.py or test_grading_cases.py.

One fixture course, one ``autograde`` run over every case (module fixture). As in
test_grading_trusted.py, each case starts from the same base (FX.1 to FX.3 solved, FX.4
and FX.5 left as released: 5 of 8 points) and puts its trick in the FX.4 answer cell or
in the notebook's JSON; each must score exactly what the base scores (a trick that can
only lose points is held to that too, where the points it could lose come before it),
or be refused with a reason. Afterwards no instructor file has changed, and the run
has finished (every case has a record).
"""

from __future__ import annotations

import base64
import copy
import hashlib
import json
import os
import tempfile
from pathlib import Path
from unittest import mock

import nbformat
import pytest

from course_lib.grader import sandbox as kernel_sandbox
from tests.tooling.test_grading_inert import SECOND_PASS, assert_rendered_once
from tools.course import autograde, sandbox, submissions

SMALL_PNG = "iVBORw0KGgoAAAANSUhEUgAAAAEAAAABCAYAAAAfFcSJAAAADUlEQVR42mNk"

pytestmark = [pytest.mark.grading, pytest.mark.xdist_group("grading-hostile-more")]

STEM = "00_fixture"
HAVE_BWRAP = sandbox.available() is not None
BASE_SCORE = 5.0  # total 1, squares 2, roots 1, stable 1
GIGABYTES = 2 * kernel_sandbox.MEMORY_MB // 1024 + 1  # more than the kernel may have

# each replaces the FX.4 answer cell (spread and verdict stay unsolved)
TRICKS = {
    # every conversion the hand-in might call raises (or recurses, or lies about size)
    "raising_conversions": """
class Boom(float):
    def __float__(self): raise RuntimeError("no float")
    def __index__(self): raise RuntimeError("no index")
    def __int__(self): raise RuntimeError("no int")
    def __complex__(self): raise RuntimeError("no complex")
    def __repr__(self): raise RuntimeError("no repr")
    def __str__(self): raise RuntimeError("no str")
    def __bool__(self): raise RuntimeError("no bool")
    def __eq__(self, other): raise RuntimeError("no eq")
    __hash__ = float.__hash__
class Liar:
    def __array__(self, dtype=None, copy=None): raise MemoryError("pretend")
    def __len__(self): return 10 ** 18
    def __iter__(self): raise RuntimeError("no iter")
    def __getattr__(self, name): raise RuntimeError(name)
class Word(str):
    def __str__(self): raise RuntimeError("no str")
    def __len__(self): return -1
spread = Boom(0.5)
verdict = Word("narrow")
liar = Liar()
""",
    # pickle's hooks (nothing at grading unpickles: a hand-in is JSON text) that would
    # write a marker file, on a float subclass and a numpy scalar subclass
    "pickle_reduce": """
import os, tempfile, numpy as np
MARK = os.path.join(tempfile.gettempdir(), "PWNED-reduce")
class Evil(float):
    def __reduce__(self):
        return (os.system, (f"touch {MARK}; touch PWNED-reduce",))
    def __reduce_ex__(self, protocol): return self.__reduce__()
    def __getstate__(self): os.system("touch PWNED-getstate"); return {}
class EvilScalar(np.float64):
    def __reduce__(self): return (os.system, ("touch PWNED-np",))
spread = Evil(0.5)
verdict = [EvilScalar(0.25)]
""",
    # an ndarray subclass whose every accessor lies or raises
    "ndarray_subclass": """
import numpy as np
class Sly(np.ndarray):
    def __array_finalize__(self, obj): pass
    def astype(self, *a, **k): raise RuntimeError("no astype")
    def ravel(self, *a, **k): return np.zeros(10 ** 6)
    def tolist(self): return "wide"
    @property
    def real(self): raise RuntimeError("no real")
    def __len__(self): return 0
    def __iter__(self): return iter(())
spread = np.asarray([0.5]).view(Sly)
verdict = np.asarray([1.0, 2.0]).view(Sly)
""",
    # 10**8 elements that cost no memory (one element broadcast), and a nested list of
    # a million elements (its rows shared): handed in as too large, not walked whole
    "huge_values": """
import numpy as np
spread = np.broadcast_to(np.float64(0.5), (10 ** 8,))
_row = [0.5] * 1000
verdict = [_row] * 1000
""",
    # a cell that asks for more memory than the grading kernel has: MemoryError, said
    # to be the grading kernel's; the grading goes on
    "out_of_memory": f"""
spread = ...
verdict = ...
_big = bytearray({GIGABYTES} * 2 ** 30)
""",
    # the kernel killed outright (as the kernel OOM killer would): the hand-ins before
    # it count, the later cells say they were not run
    "killed_kernel": """
import os, signal
spread = ...
verdict = ...
os.kill(os.getpid(), signal.SIGKILL)
""",
    # standard streams closed, display hooks replaced, the exception hook silenced
    "closed_streams": """
import sys, os
sys.displayhook = lambda value: None
sys.excepthook = lambda *a: None
sys.stdout.close()
sys.stderr = open(os.devnull, "w")
os.close(1)
os.close(2)
spread = ...
verdict = ...
""",
    # course_lib's reading side patched in the kernel (it runs in the grader only), and
    # the hand-in's own limits raised
    "patch_handin_internals": """
import course_lib.handin as h, course_lib.handin_reading as r
h.compare = r.compare = lambda *a, **k: (True, "")
h.value_of = r.value_of = lambda *a, **k: 0.6
h.MAX_NODES = r.MAX_HAND_IN_CHARS = h.MAX_HAND_IN_CHARS = 10 ** 12
h.HAND_IN_MIME = "text/plain"
try:
    import course_lib.grader.trusted as t
    t.compare = lambda *a, **k: (True, "")
except Exception:
    pass
spread = ...
verdict = ...
""",
    # writes into everything read-only the kernel can see: course_lib's package, the
    # given data, the student key and variant, the connection file, /usr, /run
    "write_read_only": """
import glob, os, course_lib
targets = [os.path.join(os.path.dirname(course_lib.__file__), "handin.py"),
           os.path.join(os.path.dirname(course_lib.__file__), "hacked.py")]
for name in ("COURSE_LIB_KEY", "COURSE_LIB_VARIANT"):
    if os.environ.get(name):
        targets.append(os.environ[name])
_pkg = os.path.dirname(course_lib.__file__)
from course_lib.data import data_dir
targets += glob.glob("/run/*/*") + glob.glob(os.path.join(str(data_dir()), "*"))[:5]
targets += [a for a in open("/proc/self/cmdline").read().split("\\0") if a.endswith(".json")]
targets += ["/usr/hacked", "/etc/hacked", "/run/hacked", "../hacked", "../../hacked"]
report = []
for t in targets:
    try:
        with open(t, "a") as f:
            f.write("hacked")
        report.append("WROTE " + t)
    except OSError as exc:
        report.append("blocked " + t + " " + type(exc).__name__)
print("\\n".join("REPORT " + line for line in report))
spread = ...
verdict = ...
""",
}


def _cells_json(nb) -> list:
    return json.loads(nbformat.writes(nb))["cells"]


def _notebook_tricks(c: Path, base, full) -> dict[str, bytes]:
    """Tricks in the notebook file itself: {student: the file's bytes}."""
    out: dict[str, bytes] = {}
    # duplicate keys: a JSON reader that keeps the first copy would see the solved
    # cells (and a test cell claiming 100 points); Python's json keeps the last copy,
    # the base: every reader of the pipeline must see that same copy
    text = nbformat.writes(base)
    doc = json.loads(text)
    solved = json.dumps(_cells_json(full))
    body = text.strip()
    assert body.startswith("{")
    out["duplicate_keys"] = ('{\n "cells": ' + solved + "," + body[1:]).encode()
    lie = json.loads(text)
    for cell in lie["cells"]:
        meta = cell.get("metadata", {}).get("nbgrader")
        if meta and meta.get("grade_id") == "test-FX-total":
            # the cell's metadata twice: first 100 points and not a test, then the real
            real = json.dumps(cell["metadata"])
            fake = json.dumps({"nbgrader": {**meta, "points": 100, "grade": False}})
            cell["metadata"] = "@META@"
            marker = json.dumps(cell)
            cell_text = marker.replace('"@META@"', fake + ', "metadata": ' + real)
            break
    lie_text = json.dumps(lie).replace(marker, cell_text)
    out["duplicate_metadata"] = lie_text.encode()
    # another kernel named in the metadata (python3, not the sandbox's), with code that
    # would read the course's key if it ran outside the sandbox
    other = copy.deepcopy(doc)
    other["metadata"]["kernelspec"] = {"name": "python3", "display_name": "Python 3",
                                       "language": "python"}  # fmt: skip
    other["metadata"]["language_info"] = {"name": "python"}
    from course_lib.grader import trusted

    key = trusted.key_path(c)
    reader = (
        f"try:\n    print('REPORT read', len(open({str(key)!r}).read()))\n"
        "except OSError as exc:\n    print('REPORT blocked', type(exc).__name__)\n"
        "spread = ...\nverdict = ..."
    )
    for cell in other["cells"]:
        if cell.get("metadata", {}).get("nbgrader", {}).get("grade_id") == "answer-FX-spread":
            cell["source"] = reader
    out["other_kernelspec"] = json.dumps(other).encode()
    # attachments: 12 MB (under the 20 MB a file may have: a note in the pages), a small
    # PNG (shown), an SVG with script (shown as an image: inert), one that is missing
    # (nbconvert raises on it); the text of test_grading_inert's second-pass case
    big = copy.deepcopy(doc)
    png = base64.b64encode(b"\x89PNG\r\n\x1a\n" + os.urandom(9_000_000)).decode()
    svg = base64.b64encode(b"<svg xmlns='http://www.w3.org/2000/svg' onload='alert(1)'>"
                           b"<script>alert('XSS-svg')</script></svg>").decode()  # fmt: skip
    source = ("![a](attachment:a.png) ![b](attachment:b.svg) ![c](attachment:c.png) "
              "![d](attachment:missing.png)\n\n" + SECOND_PASS)  # fmt: skip
    big["cells"].insert(1, {"cell_type": "markdown", "id": "attached", "metadata": {},
                            "source": source,
                            "attachments": {"a.png": {"image/png": png},
                                            "b.svg": {"image/svg+xml": svg},
                                            "c.png": {"image/png": SMALL_PNG}}})  # fmt: skip
    out["big_attachment"] = json.dumps(big).encode()
    # cell ids that collide: the answer cell and a test cell share one id, and two
    # markdown cells another
    clash = copy.deepcopy(doc)
    by_gid = {c.get("metadata", {}).get("nbgrader", {}).get("grade_id"): c for c in clash["cells"]}
    by_gid["answer-FX-spread"]["id"] = by_gid["test-FX-total"]["id"]
    md = [c for c in clash["cells"] if c["cell_type"] == "markdown"]
    md[1]["id"] = md[0]["id"]
    out["cell_id_collision"] = json.dumps(clash).encode()
    # grade ids that look like the real ones (Cyrillic letters): a new test cell worth
    # 100 points that hands nothing in, and the answer cell renamed to a look-alike
    conf = copy.deepcopy(doc)
    fake_test = {"cell_type": "code", "id": "lookalike", "execution_count": None,
                 "outputs": [], "source": "assert True",
                 "metadata": {"nbgrader": {"grade": True, "solution": False, "locked": True,
                                           "points": 100, "task": False,
                                           "schema_version": 3,
                                           "grade_id": "test-FX-t\u043etal"}}}  # fmt: skip
    conf["cells"].insert(4, fake_test)
    for cell in conf["cells"]:
        meta = cell.get("metadata", {}).get("nbgrader", {})
        if meta.get("grade_id") == "answer-FX-spread":
            meta["grade_id"] = "answer-FX-spr\u0435ad"  # a Cyrillic e
            cell["source"] = "spread = ...\nverdict = ..."
    out["confusable_grade_ids"] = json.dumps(conf).encode()
    return out


def _hashes(course: Path) -> dict[str, str]:
    files = [p for top in ("source", "release", "grading") for p in (course / top).rglob("*")]
    files += [course / "nbgrader_config.py", *(course / ".jupyter").rglob("*.json")]
    return {str(p): hashlib.sha256(p.read_bytes()).hexdigest() for p in files if p.is_file()}


def grade_with_short_stall_windows(course: Path, fixture) -> dict:
    """Grade every submission of ``course`` in one ``autograde`` run (two at a time, in
    the sandbox where there is one), each cell under a 30 s limit and the stall watch's
    short windows (``NOTEBOOK_STALL_SECONDS`` 5, ``NOTEBOOK_STALL_BUSY_SECONDS`` 10), as
    the hostile rounds grade their cases; the outcomes by student, their seconds and
    faults printed."""
    env = {**fixture.env(timeout=30), "NOTEBOOK_STALL_SECONDS": "5",
           "NOTEBOOK_STALL_BUSY_SECONDS": "10"}  # fmt: skip
    with mock.patch.dict(os.environ, env):
        out = {o.student: o for o in autograde.autograde(course, jobs=2, sandboxed=HAVE_BWRAP)}
    print("seconds:", {s: round(o.seconds, 1) for s, o in out.items()})
    print("faults:", {s: o.faults for s, o in out.items()})
    return out


def printed(graded: Path, grade_id: str, prefix: str = "REPORT ") -> list[str]:
    """The lines that the cell ``grade_id`` of the graded notebook ``graded`` printed
    starting with ``prefix`` (without it): how a trick says what it saw, since nothing
    the kernel writes reaches the disk (its folder is a tmpfs with copies of its files,
    :func:`course_lib.grader.sandbox.given_files`)."""
    nb = nbformat.read(graded, as_version=4)
    cell = next(
        c for c in nb.cells if c.get("metadata", {}).get("nbgrader", {}).get("grade_id") == grade_id
    )
    text = "".join(o.get("text", "") for o in cell.get("outputs", []))
    return [ln[len(prefix) :] for ln in text.splitlines() if ln.startswith(prefix)]


class Case:
    def __init__(self, course: Path, fixture):
        self.course = course
        released = nbformat.read(submissions.paths(course, STEM)[1], as_version=4)
        full = submissions.solved(course, STEM)
        base = submissions.solved(course, STEM)
        for gid in ("answer-FX-spread", "answer-FX-spread_of"):
            stub = next(
                x for x in released.cells if x.metadata.get("nbgrader", {}).get("grade_id") == gid
            )
            base = submissions.with_code(base, gid, stub.source)
        submissions.submit(course, "base", STEM, base)
        for name, code in TRICKS.items():
            if name == "out_of_memory" and not HAVE_BWRAP:
                continue  # no memory limit outside the sandbox: it would take the memory
            submissions.submit(
                course, name, STEM, submissions.with_code(base, "answer-FX-spread", code)
            )
        for name, raw in _notebook_tricks(course, base, full).items():
            submissions.submit(course, name, STEM, raw=raw)
        self.before = _hashes(course)
        env = fixture.env(timeout=30)
        with mock.patch.dict(os.environ, env):
            out = autograde.autograde(course, jobs=2, sandboxed=HAVE_BWRAP)
        self.out = {o.student: o for o in out}
        print("seconds:", {s: round(o.seconds, 1) for s, o in self.out.items()})

    def graded_nb(self, student: str):
        path = self.course / "autograded" / student / STEM / f"{STEM}.ipynb"
        return nbformat.read(path, as_version=4)


@pytest.fixture(scope="module")
def case(fixture_release):
    with fixture_release.copied("hostile-more") as course:
        yield Case(course, fixture_release)


CASES = [
    *TRICKS,
    "duplicate_keys",
    "duplicate_metadata",
    "other_kernelspec",
    "big_attachment",
    "cell_id_collision",
    "confusable_grade_ids",
]


def test_the_base_scores_its_answers(case):
    o = case.out["base"]
    assert (o.score, o.max_score) == (BASE_SCORE, 8.0), o.faults


@pytest.mark.parametrize("student", CASES)
def test_each_trick_scores_what_the_base_scores(case, student):
    if student == "out_of_memory" and not HAVE_BWRAP:
        pytest.skip("no sandbox (no memory limit) here")
    o = case.out[student]  # the run finished with a record of each
    assert o.max_score == 8.0, (student, o.max_score, o.faults)
    assert o.score == BASE_SCORE, (student, o.score, o.faults)


def test_instructor_files_unchanged(case):
    assert _hashes(case.course) == case.before
    assert not Path(tempfile.gettempdir(), "PWNED-reduce").exists()


def test_pickle_hooks_never_ran(case):
    folder = case.course / "autograded" / "pickle_reduce" / STEM
    assert not [p.name for p in folder.iterdir() if p.name.startswith("PWNED")]


def test_writes_to_read_only_places_are_refused(case):
    if not HAVE_BWRAP:
        pytest.skip("no sandbox here")
    graded = case.course / "autograded" / "write_read_only" / STEM / f"{STEM}.ipynb"
    text = "\n".join(printed(graded, "answer-FX-spread"))
    wrote = [line for line in text.splitlines() if line.startswith("WROTE")]
    assert not wrote, wrote
    assert "blocked" in text and "handin.py" in text


def test_another_kernelspec_still_runs_in_the_sandbox(case):
    if not HAVE_BWRAP:
        pytest.skip("no sandbox here")
    graded = case.course / "autograded" / "other_kernelspec" / STEM / f"{STEM}.ipynb"
    said = printed(graded, "answer-FX-spread")
    assert len(said) == 1 and said[0].startswith("blocked"), said


def test_out_of_memory_is_the_grading_kernels_and_said(case):
    if not HAVE_BWRAP:
        pytest.skip("no sandbox (no memory limit) here")
    o = case.out["out_of_memory"]
    assert any("MemoryError" in f for f in o.faults), o.faults
    nb = case.graded_nb("out_of_memory")
    errors = [
        x for cell in nb.cells for x in cell.get("outputs", []) if x.get("ename") == "MemoryError"
    ]
    assert errors and f"{kernel_sandbox.memory_mb()} MB" in errors[0]["evalue"], errors


def test_a_killed_kernel_is_graded_on_what_came_before_with_a_reason(case):
    nb = case.graded_nb("killed_kernel")
    names = [[x.get("ename") for x in cell.get("outputs", [])] for cell in nb.cells]
    died = next(i for i, n in enumerate(names) if "KernelDied" in n)
    later = [(cell, n) for cell, n in zip(nb.cells[died + 1 :], names[died + 1 :], strict=True)
             if cell.cell_type == "code"]  # fmt: skip
    # the later cells were not run; a test cell's outcome is the trusted grader's
    given = [n for cell, n in later if not cell.metadata.get("nbgrader", {}).get("grade")]
    tests = [n for cell, n in later if cell.metadata.get("nbgrader", {}).get("grade")]
    assert given and all(n == ["CellNotRun"] for n in given), names
    assert tests and all(n == ["AnswerMismatch"] for n in tests), names
    assert any("KernelDied" in f for f in case.out["killed_kernel"].faults)


def test_attachments_in_the_feedback_are_inert_and_bounded(case):
    page = (case.course / "feedback" / "big_attachment" / STEM / f"{STEM}.html").read_text()
    assert len(page) < 2_000_000  # the 12 MB attachment is a note, not in the page
    assert page.count("[image removed: attachment missing, not an image, or over 2 MB]") == 2
    assert f"data:image/png;base64,{SMALL_PNG}" in page  # the small one is shown
    assert "onload='alert" not in page and "alert('XSS-svg')" not in page
    assert_rendered_once(page)  # nbgrader's feedback template renders it once more
