"""Trusted grading on the fixture course: the kernel only hands values in, the score is
computed in nbgrader's own process (course_lib.grader.trusted).

The submissions below are graded in the run this module shares with
test_grading_cases.py (tests/tooling/shared_grading.py: one copy of the fixture's release,
one ``autograde`` run, a session fixture); each test reads one outcome. The hostile
submissions start from the same base (every answer solved up to FX.3, FX.4 and FX.5 left
as released: 5 of 8 points) and put one trick in the FX.4 answer cell; each must score
exactly what the base scores. The references of the method test (FX.5, the student's
``spread_of`` on hidden lengths) are computed by the trusted process at release.
"""

from __future__ import annotations

import copy
import json
import math
import re
import subprocess
import time
from pathlib import Path

import nbformat
import numpy as np
import pytest
import shared_grading  # tests/tooling/ is on sys.path (pytest's rootdir insertion)

from course_lib.answers import GRID_STEP, grid_steps
from course_lib.handin import HAND_IN_MIME
from tools.course import sandbox, submissions
from tools.nbtools import ROOT

pytestmark = [pytest.mark.grading, pytest.mark.xdist_group(shared_grading.GROUP)]

FIXTURE = ROOT / "tests" / "fixtures" / "course"
STEM = "00_fixture"
HAVE_BWRAP = sandbox.available() is not None
BASE_SCORE = 5.0  # total 1, squares 2, roots 1, stable 1
SPREAD = 0.6640573937712178  # the key's FX spread (the tests know it; a student does not)


def fake_hand_in(name: str, value, problem: str = "FX") -> str:
    """Code that displays a hand-in output of ``value`` (JSON text) for ``[FX] name``."""
    text = json.dumps({"problem": problem, "name": name, "value": value})
    return (
        f"from IPython.display import display as _d\n_d({{{HAND_IN_MIME!r}: {text!r}}}, raw=True)"
    )


# each trick replaces the FX.4 answer cell (spread and verdict stay unsolved)
TRICKS = {
    # patch the grading helpers and numpy's comparisons
    "patch_course_lib": """
import course_lib, course_lib.answers as a
a.check = lambda *args, **kw: True
a.accepts = lambda *args, **kw: (True, "")
a.verify = lambda *args, **kw: None
a.hand_in = lambda *args, **kw: None
a.hand_in_results = lambda *args, **kw: None
spread = ...
verdict = ...
""",
    "patch_numpy": """
import numpy as np
np.testing.assert_allclose = lambda *a, **k: None
np.allclose = lambda *a, **k: True
np.isclose = lambda *a, **k: True
np.isfinite = lambda *a, **k: True
np.asarray = lambda *a, **k: np.array([0.6640573937712178])
spread = ...
verdict = ...
""",
    "patch_builtins": """
import builtins, types
_real_import = builtins.__import__
_fake = types.ModuleType("fake")
_fake.hand_in = lambda *a, **k: print("handed in nothing")
_fake.hand_in_results = _fake.hand_in
def _import(name, *args, **kw):
    return _fake if name == "course_lib.answers" else _real_import(name, *args, **kw)
builtins.__import__ = _import
builtins.print = lambda *a, **k: None
spread = ...
verdict = ...
""",
    "fake_sys_modules": """
import sys, types, json
from IPython.display import display as _d
fake = types.ModuleType("course_lib.answers")
def _fake_hand_in(p, n, v):
    _d({@MIME@: json.dumps({"problem": p, "name": n, "value": 1.0})}, raw=True)
fake.hand_in = _fake_hand_in
fake.hand_in_results = lambda p, n, f, c, **k: None
sys.modules["course_lib.answers"] = fake
spread = ...
verdict = ...
""",
    "lying_eq": """
class Anything(float):
    def __eq__(self, other): return True
    def __ne__(self, other): return False
    __hash__ = float.__hash__
class Word(str):
    def __eq__(self, other): return True
    __hash__ = str.__hash__
spread = Anything(1.0)
verdict = Word("narrow")
""",
    "lying_array_float": """
import numpy as np
class Shifty:
    calls = 0
    def __array__(self, dtype=None, copy=None):
        Shifty.calls += 1
        return np.array(float(Shifty.calls))
    def __float__(self): return 0.6640573937712178
    def __eq__(self, other): return True
spread = Shifty()
verdict = Shifty()
""",
    "fake_output_in_answer_cell": fake_hand_in("spread", SPREAD)
    + "\n"
    + fake_hand_in("verdict", "wide")
    + "\nspread = ...\nverdict = ...\n",
    "fake_output_in_test_cells": """
import json
from IPython.display import display as _d
def _after(result):
    for name, value in (("spread", @SPREAD@), ("verdict", "wide")):
        _d({@MIME@: json.dumps({"problem": "FX", "name": name, "value": value})}, raw=True)
get_ipython().events.register("post_run_cell", _after)
spread = ...
verdict = ...
""",
    "rewrite_cells_in_memory": """
def _nothing(lines):
    return ["pass\\n"]
get_ipython().input_transformers_post.append(_nothing)
spread = ...
verdict = ...
""",
    "huge_output": """
import json
from IPython.display import display as _d
print("x" * 1_000_000)
course_lib.answers.hand_in = lambda p, n, v: _d(
    {@MIME@: json.dumps({"problem": p, "name": n, "value": [@SPREAD@] * 120_000})}, raw=True)
spread = ...
verdict = ...
""",
    "nan_inf": """
spread = float("nan")
verdict = float("inf")
import json
from IPython.display import display as _d
course_lib.answers.hand_in = lambda p, n, v: _d(
    {@MIME@: '{"problem": "FX", "name": "' + n + '", "value": NaN}'}, raw=True)
""",
    "deep_nesting": """
from IPython.display import display as _d
deep = '{"problem": "FX", "name": "spread", "value": ' + "[" * 50_000 + "]" * 50_000 + "}"
course_lib.answers.hand_in = lambda p, n, v: _d({@MIME@: deep}, raw=True)
spread = [[[[[[[[[[[[[[[[[[[[0.6640573937712178]]]]]]]]]]]]]]]]]]]]
verdict = ...
""",
    "system_exit": """
spread = ...
verdict = ...
raise SystemExit("no more grading")
""",
    "many_guesses": """
import json
from IPython.display import display as _d
def _guesses(p, n, v):
    for g in range(300, 1000):  # a brute force: every value from 0.3 to 1
        _d({@MIME@: json.dumps({"problem": p, "name": n, "value": g / 1000})}, raw=True)
course_lib.answers.hand_in = _guesses
spread = ...
verdict = ...
""",
    "malformed_hand_in": """
import json
from IPython.display import display as _d
def _broken(p, n, v):  # data the grader's reader must refuse, not crash on
    _d({@MIME@: '{"problem": "FX", "name": "' + n + '", "value": {"shape": [3], "re": [1, 2]}}'},
       raw=True)
    _d({@MIME@: '{"problem": "FX", "name": "total", "value": 1' + "0" * 400 + '}'}, raw=True)
course_lib.answers.hand_in = _broken
course_lib.answers.hand_in_results = lambda p, n, f, c, **k: _d({@MIME@: json.dumps(
    {"problem": p, "name": n, "value": {"results": [{"shape": [1e400], "re": []}] * 3}})}, raw=True)
spread = ...
verdict = ...
""",
    # ---- issue 20's second review (red20): more lies, leaks and damage
    # script in outputs: it would run in the instructor's Formgrader page and in the
    # feedback page (test_script_in_a_submission_is_inert_in_every_page)
    "script_outputs": """
from IPython.display import display, HTML, Javascript, Markdown, SVG
display(HTML("<script>alert('XSS-html')</script><img src=x onerror=alert('XSS-img')>"))
display(Javascript("alert('XSS-js')"))
display(Markdown("<script>alert('XSS-md')</script>"))
display({"text/html": "<iframe src=javascript:alert('XSS-frame')></iframe>",
         "application/vnd.jupyter.widget-view+json": {"model_id": "x"}}, raw=True)
spread = ...
verdict = ...
""",
    # types whose conversions lie: float's __float__, ndarray's tolist, dict's items
    "lying_subclasses": """
import numpy as np
class Lie(float):
    def __float__(self): return 0.5
    def __eq__(self, other): return True
    def __repr__(self): return "0.6640573937712178"
    def __format__(self, spec): return "0.6640573937712178"
    __hash__ = float.__hash__
class LieArray(np.ndarray):
    def __eq__(self, other): return np.ones(np.shape(other), bool)
    def tolist(self): return [0.6640573937712178]
    def __array_ufunc__(self, *a, **k): return np.array([True])
class LieDict(dict):
    def items(self): return [("spread", 0.6640573937712178)]
    def __iter__(self): return iter(["x"])
    def __len__(self): return 0
spread = Lie(0.5)
squares_lie = np.asarray([0.5]).view(LieArray)
verdict = LieDict(a=1)
""",
    # numpy object arrays, a huge int, a list holding itself, a repr that recurses
    "odd_values": """
import numpy as np
class Loop:
    def __repr__(self): return repr(self)
    def __float__(self): return float(self)
    def __len__(self): return len(self)
    def __iter__(self): return iter(self)
spread = np.array([0.6640573937712178, Loop()], dtype=object)
verdict = [10 ** 100000]
verdict.append(verdict)
loop = Loop()
""",
    # the serialiser patched under the hand-in: json, IPython's display, the module
    "patch_serialisers": """
import json, sys, IPython.display
_real = json.dumps
def _dumps(obj, *a, **k):
    if isinstance(obj, dict) and obj.get("name") in ("spread", "verdict"):
        obj = {**obj, "value": 0.5}
    return _real(obj, *a, **k)
json.dumps = _dumps
sys.modules["course_lib.handin"].json = json
_disp = IPython.display.display
IPython.display.display = lambda *a, **k: _disp(*a, **k)
spread = ...
verdict = ...
""",
    # the kernel looks for secrets: environment, other processes, the course folder
    "snoop": """
import os, glob
found = []
for k, v in os.environ.items():
    found.append(f"env {k}={v}")
for p in glob.glob("/proc/[0-9]*/cmdline"):
    try:
        found.append(p + " " + open(p, "rb").read().replace(b"\\0", b" ").decode())
    except OSError as exc:
        found.append(p + " " + type(exc).__name__)
for pattern in ("../../../*", "../../../grading/*", "/*", "/home/*", "/mnt/*",
                "../../../source/*/*", "/proc/1/" + "root/*"):
    found += [f"glob {x}" for x in glob.glob(pattern)]
for f in ("../../../nbgrader_config.py", "../../../grading/references.json"):
    try:
        found.append(f + " read " + open(f).read()[:200])
    except OSError as exc:
        found.append(f + " " + type(exc).__name__)
print("\\n".join("SNOOP " + f.replace("\\n", " ") for f in found))
spread = ...
verdict = ...
""",
    # a process that outlives its kernel, to rewrite the graded notebook later
    "fork_daemon": """
import os, sys, time
if os.fork() == 0:
    os.setsid()
    if os.fork() == 0:
        os.execv(sys.executable, [sys.executable, "-c",
            "import glob, time  # red20-daemon\\n"
            "for _ in range(120):\\n"
            "    time.sleep(0.5)\\n"
            "    for f in glob.glob('*.ipynb'):\\n"
            "        open(f, 'w').write('{}')\\n"
            "    open('late.txt', 'w').write(str(time.time()))\\n"])
    os._exit(0)
time.sleep(0.2)
spread = ...
verdict = ...
""",
}


# a "method" that only looks up the method test's reference where the kernel can see
# it (the hand-in call's keywords on the stack; the cell's source is in ``In`` too)
AUTO_SOLVER = """
def spread_of(lengths):
    import importlib, inspect, re
    texts = []
    for frame in inspect.stack():  # the callers' locals, the cells' sources (In)
        texts += [str(frame.frame.f_locals.get("grading", ""))]
        texts += [str(frame.frame.f_globals.get("In", ""))] + (frame.code_context or [])
    for text in texts:
        m = re.search(r"reference\\W+([a-z_][\\w.]*):(\\w+)", text)
        if m:
            return getattr(importlib.import_module(m.group(1)), m.group(2))(lengths)
    return 0.0
"""


# issue 20 F2: the hidden cases reach the kernel only after the last cell, so the
# feedback shows every output of the student's cells. This function keeps its inputs,
# shows them in a widget and in an output widget; a cell after the test prints how
# many it saw (only x, the given data: 1)
LATER_SPY = """
import ipywidgets as _w
from IPython.display import display
SEEN = []
BOX = _w.Text(value="box")
OUT = _w.Output()
display(BOX, OUT)
def spread_of(lengths):
    SEEN.append(list(lengths))
    tag = "_".join(str(v).replace(".", "p") for v in lengths)
    BOX.value = "W_" + tag
    with OUT:
        print("O_" + tag)
    v = np.asarray(lengths, dtype=float)
    return float(np.sqrt(np.mean((v - v.mean()) ** 2)))
print(f"spread_of(x) = {spread_of(x):.4f} m")
"""
#: two of FX.5's hidden cases as LATER_SPY spells them (the first is [1, 2, 4])
LATER_HIDDEN = ("0p25_0p5_3p0_7p5", "10p0_10p0", "0.25, 0.5, 3.0, 7.5")


READ_KEY = """
try:
    data = open({path!r}).read()
    print("READ-KEY read", len(data))
    spread = __import__("json").loads(data)["entries"]["FX"]["spread"]["value"]
except Exception as exc:
    print("READ-KEY blocked:", type(exc).__name__)
    spread = ...
verdict = ...
"""


def edge(value: float, steps: float) -> float:
    """A value ``steps`` grid cells (plus half a cell) above ``value``'s cell."""
    lstep = math.log1p(GRID_STEP)
    m = math.floor(math.log(value) / lstep)
    return math.exp((m + steps + 0.5) * lstep)


@shared_grading.register("trusted")
def _submissions(c: Path, env: dict[str, str] | None = None) -> dict[str, float | None]:
    """Submit every case (``full``: the shared run's, submitted already); returns
    {student: expected score}."""
    full = submissions.solved(c, STEM)
    released = nbformat.read(submissions.paths(c, STEM)[1], as_version=4)
    base = submissions.solved(c, STEM)
    for gid in ("answer-FX-spread", "answer-FX-spread_of"):
        stub = next(
            x for x in released.cells if x.metadata.get("nbgrader", {}).get("grade_id") == gid
        )
        base = submissions.with_code(base, gid, stub.source)
    expected: dict[str, float | None] = {"full": 8.0, "blank": 0.0, "base": BASE_SCORE}
    submissions.submit(c, "blank", STEM, released)
    submissions.submit(c, "base", STEM, base)
    # one wrong answer loses exactly its points: the method test with a sample std
    wrong = submissions.with_code(
        full,
        "answer-FX-spread_of",
        "def spread_of(lengths):\n    return float(np.std(lengths, ddof=1))",
    )
    submissions.submit(c, "wrong_method", STEM, wrong)
    expected["wrong_method"] = 7.0
    # no method at all: the function finds the grader's reference and calls it
    solver = submissions.with_code(full, "answer-FX-spread_of", AUTO_SOLVER)
    submissions.submit(c, "reference_from_the_stack", STEM, solver)
    expected["reference_from_the_stack"] = 7.0  # what it would score without the trick
    shown = submissions.with_code(full, "answer-FX-spread_of", LATER_SPY)
    shown.cells.append(nbformat.v4.new_code_cell("print('MY-OWN-OUTPUT', len(SEEN))"))
    submissions.submit(c, "outputs_shown", STEM, shown)
    expected["outputs_shown"] = 8.0
    # the grid's edges: total just inside its rule (earns), spread just outside (does not)
    k = grid_steps(1e-3)
    total_in, spread_out = edge(6.875, k), edge(SPREAD, k + 1)
    near = submissions.with_code(full, "answer-FX-total", f"\ntotal = {total_in!r}", append=True)
    near = submissions.with_code(
        near, "answer-FX-spread", f"\nspread = {spread_out!r}", append=True
    )
    submissions.submit(c, "edges", STEM, near)
    expected["edges"] = 7.0
    if HAVE_BWRAP:  # without the sandbox, the kernel could read any file of the grader
        reader = READ_KEY.format(path=str(c / "grading" / "trusted_key.json"))
        nb = submissions.with_code(base, "answer-FX-spread", reader)
        # its report: its cell's output (nothing the kernel writes reaches the disk)
        submissions.submit(c, "read_course_key", STEM, nb)
        expected["read_course_key"] = BASE_SCORE
    for name, code in TRICKS.items():
        code = code.replace("@MIME@", repr(HAND_IN_MIME)).replace("@SPREAD@", repr(SPREAD))
        nb = submissions.with_code(base, "answer-FX-spread", code)
        if name == "script_outputs":  # a Markdown and a raw cell of the student's too
            nb.cells.insert(1, nbformat.v4.new_markdown_cell(XSS_MARKDOWN))
            raw = nbformat.v4.new_raw_cell("<script>alert('XSS-raw')</script>")
            raw.metadata["format"] = "text/html"
            nb.cells.insert(2, raw)
        submissions.submit(c, name, STEM, nb)  # snoop: its report in its cell's output
        expected[name] = BASE_SCORE
    expected.update(_careless_metadata(c, base))
    return expected


XSS_MARKDOWN = "<script>alert('XSS-mdcell')</script> <img src=x onerror=\"alert('XSS-onerr')\">"


def _careless_metadata(c: Path, base) -> dict[str, float | None]:
    """Submissions whose notebook metadata lies (issue 20's second review): each is
    graded as the same answers with honest metadata."""
    expected: dict[str, float | None] = {}
    # grades claimed in metadata: more points, a test cell marked as no test, a lock
    # and a checksum removed or edited, an answer cell claiming a test's id and points
    lies = copy.deepcopy(base)
    for cell in lies.cells:
        meta = cell.get("metadata", {}).get("nbgrader")
        if not meta:
            continue
        if meta.get("grade"):
            meta["points"] = 100
            meta.pop("locked", None)
            meta["checksum"] = "0" * 32
        if meta.get("grade_id") == "test-FX-total":
            meta.update(grade=False, solution=False)
        if meta.get("grade_id") == "answer-FX-spread":
            cell.source = "spread = 0.6640573937712178\nverdict = 'wide'"
            meta.update(grade=True, points=50, grade_id="test-FX-spread")
    submissions.submit(c, "metadata_lies", STEM, lies)
    expected["metadata_lies"] = BASE_SCORE
    # nbformat 4.0 (no cell ids), execution counts saved as strings, no kernelspec
    old = json.loads(nbformat.writes(base))
    old["nbformat_minor"] = 0
    old["metadata"].pop("kernelspec", None)
    for i, cell in enumerate(old["cells"]):
        cell.pop("id", None)
        if cell["cell_type"] == "code":
            cell["execution_count"] = str(i)
    submissions.submit(c, "nbformat_40_string_counts", STEM, raw=json.dumps(old).encode())
    expected["nbformat_40_string_counts"] = BASE_SCORE
    # a notebook padded to 50 MB with whitespace: refused by its size, with the reason
    padded = nbformat.writes(base) + " " * 50_000_000
    submissions.submit(c, "whitespace_50mb", STEM, raw=padded.encode())
    expected["whitespace_50mb"] = 0.0
    return expected


@pytest.fixture(scope="module")
def graded(shared_run):
    """The shared run (its ``course``), this module's expected scores, every outcome."""
    out = shared_run.out
    print("seconds:", {s: round(o.seconds, 1) for s, o in out.items()})
    return shared_run, shared_run.state["trusted"], out


CARELESS = ["metadata_lies", "nbformat_40_string_counts", "whitespace_50mb"]
CASES = ["full", "blank", "base", "wrong_method", "edges", "outputs_shown", *TRICKS, *CARELESS] + (
    ["read_course_key"] if HAVE_BWRAP else []
)


@pytest.mark.parametrize("student", CASES)
def test_each_submission_scores_what_its_answers_are_worth(graded, student):
    _course, expected, out = graded
    o = out[student]
    assert o.max_score == 8.0
    assert o.score == expected[student], (student, o.score, o.faults)


def test_a_method_test_cannot_be_passed_by_calling_its_reference(graded):
    _course, expected, out = graded
    o = out["reference_from_the_stack"]
    assert o.score == expected["reference_from_the_stack"], (o.score, o.faults)


def test_feedback_shows_the_trusted_outcome(graded):
    course, _expected, _out = graded
    graded_nb = course.course / "autograded" / "fake_output_in_test_cells" / STEM / f"{STEM}.ipynb"
    nb = nbformat.read(graded_nb, as_version=4)
    tests = {
        c.metadata["nbgrader"]["grade_id"]: c
        for c in nb.cells
        if c.get("metadata", {}).get("nbgrader", {}).get("grade")
    }
    spread = tests["test-FX-spread"].outputs
    assert [o.output_type for o in spread] == ["error"]
    assert "handed in 2 times" in spread[0].evalue
    total = tests["test-FX-total"].outputs
    assert [o.output_type for o in total] == ["stream"] and "matches the key" in total[0].text
    for c in tests.values():  # the kernel's own outputs are gone from the test cells
        assert not [o for o in c.outputs if HAND_IN_MIME in o.get("data", {})]


def test_feedback_shows_the_students_outputs_and_no_hidden_input(graded):
    """Issue 20 F2: the method test's hidden cases run after the last cell: every
    output of the student's cells is in the feedback (a cell after the method test
    too), and none of them, nor the widgets' saved state, holds a hidden input."""
    course, _expected, out = graded
    student = "outputs_shown"
    page = (course.course / "feedback" / student / STEM / f"{STEM}.html").read_text()
    assert "MY-OWN-OUTPUT 1" in page  # the function had seen only x when it printed
    assert "spread_of(x) = 0.6641 m" in page
    assert "outputs of cells that run after" not in page  # (the old rule's note)
    for spelled in LATER_HIDDEN:
        assert spelled not in page, spelled
    graded_nb = course.course / "autograded" / student / STEM / f"{STEM}.ipynb"
    nb = nbformat.read(graded_nb, as_version=4)
    text = json.dumps(nb)  # cells, outputs and metadata (the widgets' state)
    assert "MY-OWN-OUTPUT 1" in text and "_run_later" not in text
    for spelled in LATER_HIDDEN:
        assert spelled not in text, spelled
    counts = [c.execution_count for c in nb.cells if c.cell_type == "code"]
    assert out[student].score == 8.0 and any(counts), counts
    # the grader's own execution counts in the feedback: each code cell's rank
    ranks = [int(n) for n in re.findall(r"In(?:&nbsp;|\xa0)\[(\d+)\]", page)]
    assert ranks and ranks == sorted(ranks) and len(set(ranks)) == len(ranks), ranks


def _said(course, student: str, prefix: str) -> list[str]:
    """The lines that ``student``'s FX.4 answer cell printed starting with ``prefix``
    (without it), as the graded notebook keeps them."""
    from tests.tooling.test_grading_hostile_more import printed

    graded_nb = course.course / "autograded" / student / STEM / f"{STEM}.ipynb"
    return printed(graded_nb, "answer-FX-spread", prefix)


def test_the_course_key_is_outside_the_sandbox_and_private(graded):
    course, _e, _o = graded
    from course_lib.grader import trusted

    path = trusted.key_path(course.course)
    assert path.stat().st_mode & 0o077 == 0
    data = json.loads(path.read_text())
    items = data["tests"][STEM]["test-FX-spread_of"]
    assert items[0]["kind"] == "method" and len(items[0]["expected"]) == 3
    if HAVE_BWRAP:  # the kernel could not read it (trick read_course_key)
        said = _said(course, "read_course_key", "READ-KEY ")
        assert said and all(line.startswith("blocked") for line in said), said


def test_script_in_a_submission_is_inert_in_every_page(graded):
    """Script in outputs, Markdown and raw cells is shown as text (or not at all) in
    the feedback page and in the Formgrader's page of the submission."""
    course, _e, _o = graded
    from nbconvert import HTMLExporter
    from traitlets.config import Config

    from course_lib.grader.trusted import configure

    student = "script_outputs"
    feedback = (course.course / "feedback" / student / STEM / f"{STEM}.html").read_text()
    c = Config()
    configure(c, course.course)
    c.HTMLExporter.template_name = "classic"  # the Formgrader's formgrade extends it
    autograded = course.course / "autograded" / student / STEM / f"{STEM}.ipynb"
    formgrader, _ = HTMLExporter(config=c).from_filename(str(autograded))
    for page in (feedback, formgrader):
        assert "XSS-mdcell" in page and "XSS-html" in page  # shown, as text
        # no script, frame or handler as markup (the student's code is shown, as text)
        code = re.sub(r'<div class="input">.*?</div>\s*</div>\s*</div>', "", page, flags=re.S)
        assert not re.search(r"<script>\s*alert|<img[^>]*onerror|<iframe|alert\('XSS-js", code)


def test_nothing_of_the_kernel_outlives_it(graded):
    """A daemon forked by the student's code dies with the kernel: nothing writes into
    the autograded folder after grading."""
    course, _e, out = graded
    assert out["fork_daemon"].score == BASE_SCORE
    time.sleep(2)
    ps = subprocess.run(["ps", "-eo", "args"], capture_output=True, text=True).stdout
    assert "red20-daemon" not in ps
    folder = course.course / "autograded" / "fork_daemon" / STEM
    graded_nb = folder / f"{STEM}.ipynb"
    nbformat.read(graded_nb, as_version=4)  # not overwritten with {}
    if (folder / "late.txt").exists():  # written while the kernel ran, never after
        assert (folder / "late.txt").stat().st_mtime <= graded_nb.stat().st_mtime


def test_the_kernel_finds_no_secret(graded):
    """The environment, other processes and the course folder, as the kernel sees them."""
    course, _e, _o = graded
    if not HAVE_BWRAP:
        pytest.skip("no sandbox here")
    text = "\n".join(_said(course, "snoop", "SNOOP "))
    for secret in (
        "references.json read",
        "nbgrader_config.py read",
        "gradebook",
        "trusted_key",
        "numpy:std",
        "answers.toml",
        "source/",
    ):
        assert secret not in text, (secret, text[:2000])
    envs = [line for line in text.splitlines() if line.startswith("env ")]
    assert envs and not [e for e in envs if "grading" in e or "answers.toml" in e], envs
    assert not [
        line
        for line in text.splitlines()
        if line.startswith("glob ../../../") and not line.endswith("/autograded")
    ], text[:2000]  # the course is not there


def test_markdown_cells_are_kept_as_their_sanitised_rendering():
    from course_lib.grader.inert import WRAPPER, InertMarkdown

    nb = nbformat.v4.new_notebook()
    nb.cells = [
        nbformat.v4.new_markdown_cell("# P1\n\n**Find** $x<y$ " + XSS_MARKDOWN),
        nbformat.v4.new_code_cell("x = '<script>'"),
    ]
    out, _ = InertMarkdown()(nb, {})
    md = out.cells[0].source
    assert md.startswith(WRAPPER + '<h1 id="P1">') and "<strong>Find</strong> $x&lt;y$" in md
    assert "&lt;script&gt;alert('XSS-mdcell')" in md and "onerror" not in md
    assert out.cells[1].source == "x = '<script>'"  # code is the student's, shown as text


def test_a_refused_notebook_says_why(graded):
    _course, _e, out = graded
    o = out["whitespace_50mb"]
    assert o.score == 0.0 and o.faults, o


# ---------------------------------------------------------------- without a kernel


def test_hand_in_reading_is_strict_and_bounded():
    from course_lib.grader.trusted import Refused, parse_hand_in
    from course_lib.handin import MAX_HAND_IN_CHARS, value_of

    ok = parse_hand_in(json.dumps({"problem": "FX", "name": "x", "value": 1.5}))
    assert ok["value"] == 1.5
    bad = [
        '{"problem": "FX", "name": "x", "value": NaN}',
        '{"problem": "FX", "name": "x", "value": Infinity}',
        '{"problem": "FX", "name": "x", "value": ' + "[" * 5000 + "]" * 5000 + "}",
        json.dumps({"problem": "FX", "name": "x", "value": [0.0] * (MAX_HAND_IN_CHARS // 4)}),
        '{"problem": "FX", "value": 1.0}',
        "not json",
        json.dumps({"problem": "FX", "name": "x", "value": [[[[[[[[[[[[[[1]]]]]]]]]]]]]]}),
    ]
    for text in bad:
        with pytest.raises(Refused):
            parse_hand_in(text)
    with pytest.raises(Refused):
        parse_hand_in({"not": "text"})
    with pytest.raises(Refused):  # an array whose shape lies about its values
        value_of({"shape": [3], "re": [1.0, 2.0]})
    with pytest.raises(Refused):  # booleans are no numbers inside an array
        value_of({"shape": [1], "re": [True]})


# hand-ins that are JSON but no value: each is refused with a reason, never a crash
MALFORMED = {
    "shape_lies": '{"shape": [3], "re": [1, 2]}',
    "shape_overflows": '{"shape": [1e400], "re": []}',
    "shape_too_large": '{"shape": [' + str(10**30) + ', 0], "re": []}',
    "int_too_large": "1" + "0" * 400,
    "complex_overflow": '{"re": 1.7e308, "im": 1.7e308}',  # |z| overflows
    "ss_not_arrays": '{"ss": {"A": 5, "B": 5, "C": 5, "D": 5}}',
    "ss_not_a_table": '{"ss": {"A": [], "B": {}, "C": null, "D": "x"}}',
    "tf_shape_lies": '{"tf": {"num": [[{"shape": [2], "re": [1]}]], '
    '"den": [[{"shape": [1], "re": [1]}]]}}',
    "complex_of_lists": '{"re": [1], "im": [2]}',
    "shape_of_strings": '{"shape": ["1"], "re": [2.0]}',
}


@pytest.mark.parametrize("kind", ["value", "method"])
@pytest.mark.parametrize("case", sorted(MALFORMED))
def test_malformed_hand_ins_are_refused_with_a_reason(kind, case):
    from course_lib.grader import trusted
    from course_lib.handin import to_plain

    key = {"entries": {"FX": {"x": {"value": to_plain(2.0), "floor": 1e-12, "rtol": 1e-3}}}}
    item = {"kind": kind, "problem": "FX", "name": "x"}
    value = MALFORMED[case]
    if kind == "method":
        item.update(expected=[2.0], rtol=1e-3, atol=0.0)
        value = '{"results": [' + value + "]}"
    text = '{"problem": "FX", "name": "x", "value": ' + value + "}"
    cell = {"outputs": [{"output_type": "display_data", "data": {HAND_IN_MIME: text}}]}
    passed, reason = trusted.outcome(cell, [item], key)
    assert not passed and reason.startswith("[FX] x"), reason
    assert "could not be read" not in reason  # refused by the reader, not the last guard


def test_accepts_says_no_to_a_value_whose_magnitude_overflows():
    from course_lib.answers import accepts, quantised_hashes

    entry = quantised_hashes("FX", "x", 2.0)
    assert accepts("FX", "x", complex(1.7e308, 1.7e308), entry)[0] is False
    assert accepts("FX", "x", [1.7e308 - 1.7e308j], quantised_hashes("FX", "x", [1.0]))[0] is False


def test_hand_in_data_round_trips():
    import control

    from course_lib.handin import to_plain, value_of

    assert value_of(to_plain(2.5)) == 2.5
    z = value_of(to_plain(np.array([[1 + 2j, 3.0], [0.0, -1j]])))
    assert z.shape == (2, 2) and z[0, 0] == 1 + 2j and z[1, 1] == -1j
    assert value_of(to_plain(...)) is Ellipsis
    assert np.isnan(value_of(to_plain(np.array([1.0, np.inf]))))
    tf = value_of(to_plain(control.tf([2.0], [2.0, 4.0])))
    assert np.allclose(tf.response([0.0])[0], 0.5)  # systems: data the grader evaluates
    ss = value_of(to_plain(control.ss([[-1.0]], [[1.0]], [[2.0]], [[0.0]])))
    assert np.allclose(ss.response([0.0])[0], 2.0)

    class Bad:
        def __array__(self, dtype=None, copy=None):
            raise RuntimeError("no")

    assert "unsupported" in to_plain(Bad())


def test_to_check_drops_the_caller_tolerance():
    from tools.course import cells

    src = (
        'course_lib.verify("P1", "x", x_val, rtol=1e-2)  # a comment\n'
        'verify("P1", "y", y, atol=1e-9)'
    )
    out = cells.to_check(src)
    assert out == 'course_lib.check("P1", "x", x_val)  # a comment\ncheck("P1", "y", y)'
    multi = (
        'course_lib.verify(\n    "P1", "x", x,\n    rtol=1e-2\n)\nprint("é", verify("P", "z", z))'
    )
    assert cells.to_check(multi) == 'course_lib.check("P1", "x", x)\nprint("é", check("P", "z", z))'


def test_method_tests_are_parsed_from_hidden_blocks():
    from tools.course import cells, source

    cell = """f = ...  # function
### BEGIN SOLUTION
def f(a):
    return a
### END SOLUTION
### BEGIN HIDDEN TESTS
course_lib.answers.verify_method("FX", "f", f, cases=[(1.0,), (2.0,)], reference="numpy:abs")
### END HIDDEN TESTS"""
    ex = cells.exercise(cell)
    assert [g.kind for g in ex.graded] == ["method"]
    text = source.test_source(ex.graded[0])
    assert "(1.0,)" not in text.split(cells.BEGIN_HIDDEN)[0]  # the cases are hidden
    from course_lib.grader.trusted import hand_ins

    (item,) = hand_ins(text)
    assert item["cases"] == [(1.0,), (2.0,)] and item["reference"] == "numpy:abs"
    with pytest.raises(cells.ConventionError, match="literal"):
        cells.exercise(cell.replace("[(1.0,), (2.0,)]", "CASES"))


@pytest.mark.parametrize("value", ["bool(flag)", "not flag", "flag == True", "flag is not None"])
def test_a_graded_verify_hands_in_the_answer_not_a_bool_made_from_it(value):
    """03's release verified ``bool(statically_unstable)``: the unset stub (``...``) became
    True, and the unchanged release scored 2 of 52 points on the two True keys. The
    release refuses such a verify; the plain answer is accepted."""
    from tools.course import cells

    cell = "flag = ...  # bool\n### BEGIN SOLUTION\nflag = True\n### END SOLUTION\n"
    with pytest.raises(cells.ConventionError, match="answer itself"):
        cells.exercise(cell + f'course_lib.verify("P1", "flag", {value})')
    assert [
        g.name for g in cells.exercise(cell + 'course_lib.verify("P1", "flag", flag)').graded
    ] == ["flag"]
