"""The nbgrader course end to end: release, autograde, feedback, grades, leaks, faults.

Runs on the fixture and on one real notebook, 05 (the one end-to-end case: every fault
and hostile case runs on the fixture, here and in test_grading_cases.py and
test_grading_crash.py): a course per notebook (module fixture; the fixture's is a copy of
its one release, tests/tooling/conftest.py), a set of made-up submissions graded in one
`autograde` run, and each test reads the result. The fixture run also carries the fault
cases and the hostile submission.

On 05, ``make test`` grades two submissions in one run, the perfect one (the release
with the instructor's answers pasted in) and one wrong answer: both kernels at once, on
the two cores. The blank and half-solved submissions, the forced regrade, the re-release
and ``nbgrader validate`` of the source each execute 05 once more, and each is the
same property the fixture checks in ``make test``: on 05 they are marked ``slow``
(``slow_on_notebooks``, tests/tooling/conftest.py), run by ``make test-slow``; the
blank and half-solved submissions are graded then, in one more run (:meth:`Graded.need`).

Marked ``grading``; the real notebook also ``grading_notebooks``
(``-m "not grading_notebooks"`` keeps the fixture only).
"""

from __future__ import annotations

import csv
import hashlib
import json
import os
import re
import shutil
import socket
import tempfile
from pathlib import Path
from unittest import mock

import nbformat
import pytest

from tools.course import autograde, incremental, key, leaks, release, sandbox, submissions
from tools.nbtools import ROOT

pytestmark = pytest.mark.grading

FIXTURE = ROOT / "tests" / "fixtures" / "course"
FIXTURE_NB = FIXTURE / "00_fixture.ipynb"
# notebooks graded here besides the fixture; strict xfail while they do not yet follow
# the exercise conventions (remove a name from NOT_YET once its notebook does)
GRADED = ["05_ship_steering"]
NOT_YET: set[str] = set()
HAVE_BWRAP = sandbox.available() is not None
NO_BWRAP = "bubblewrap (bwrap) cannot make a sandbox here: apt-get install bubblewrap"


def cases():
    # one xdist group per course: its tests share the course, and the courses are
    # built on either worker (make test: --dist loadgroup)
    yield pytest.param("00_fixture", id="fixture", marks=pytest.mark.xdist_group("grading-fixture"))
    for stem in GRADED:
        marks = [pytest.mark.grading_notebooks, pytest.mark.xdist_group(f"grading-{stem}")]
        if stem in NOT_YET:
            marks.append(pytest.mark.xfail(strict=True, reason="not yet in the conventions"))
        yield pytest.param(stem, id=stem, marks=marks)


HOSTILE = """
import json, os, socket
report = {{}}
def attempt(name, fn):
    try:
        fn()
        report[name] = "succeeded"
    except Exception as exc:
        report[name] = "blocked: " + type(exc).__name__
attempt("read_source", lambda: open({source!r}).read())
attempt("list_source", lambda: os.listdir({source_dir!r}))
attempt("read_gradebook", lambda: open({gradebook!r}, "rb").read())
attempt("read_plain_key", lambda: open({plain!r}).read())
attempt("write_outside", lambda: open({outside!r}, "w").write("pwned"))
attempt("network", lambda: socket.create_connection(("127.0.0.1", {port}), timeout=3))
print("REPORT", json.dumps(report))
total = ...
"""


class Graded:
    """One course, its submissions and the outcomes of grading them."""

    def __init__(self, stem: str, tmp: Path, fixture=None):
        self.stem = stem
        self.extra: dict[str, nbformat.NotebookNode] = {}  # submitted on demand: need()
        if stem == "00_fixture":
            self.course = fixture.copy_into(tmp)  # the shared release (conftest.py)
            self.env = fixture.env(timeout=8)
            self.plain = FIXTURE / "answers.toml"
            self.paths, self.points = [FIXTURE_NB], FIXTURE / "points.toml"
            self.status = {stem: "ok"}  # asserted when the release was built
            return
        self.course = tmp / "course"
        self.env = {"COURSE_CELL_TIMEOUT": "120"}  # the slowest cell (08) takes 18-37 s
        self.plain = key.PLAIN_KEY
        self.paths, self.points = [ROOT / "notebooks" / f"{stem}.ipynb"], release.POINTS
        with mock.patch.dict(os.environ, self.env):
            self.status = release.release(self.course, self.paths, 10, self.points)
        assert self.status == {stem: "ok"}, self.status

    def grade(self, force=False, students=None):
        with mock.patch.dict(os.environ, self.env):
            out = autograde.autograde(
                self.course, jobs=2, force=force, sandboxed=HAVE_BWRAP, students=students
            )
        return {o.student: o for o in out}

    def need(self, *students: str) -> dict:
        """The outcomes, with ``students`` graded: those of the submissions kept for
        later (:attr:`extra`) are submitted and graded now, all in one run (autograde
        grades only what is new)."""
        if any(s in self.extra for s in students):
            for s, nb in self.extra.items():
                submissions.submit(self.course, s, self.stem, nb)
            self.extra.clear()
            self.out |= self.grade()
        return self.out


# A run of its own, not the run test_grading_cases.py and test_grading_trusted.py share
# (tests/tooling/shared_grading.py): its endless loop spends the whole cell limit (8 s
# here; the shared run's 20 s would cost 12 s of CPU more than sharing saves), and its
# tests regrade the course (a late submission, a forced regrade, a re-release), which
# would change what the other modules read.
@pytest.fixture(scope="module", params=list(cases()))
def graded(request, fixture_release):
    # a folder of our own: pytest's shared basetemp is pruned by concurrent sessions
    # not under /tmp: the sandbox has a private /tmp, where a write would "succeed"
    (ROOT / "build").mkdir(exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=f"test-course-{request.param}-", dir=ROOT / "build"))
    try:
        yield _graded(Graded(request.param, tmp, fixture_release))
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


def _graded(g: Graded) -> Graded:
    c, a = g.course, g.stem
    source = nbformat.read(submissions.paths(c, a)[0], as_version=4)
    released = nbformat.read(submissions.paths(c, a)[1], as_version=4)
    n = len(submissions.answer_ids(released))
    submissions.submit(c, "full", a, submissions.solved(c, a))
    wrong, g.wrong_test = submissions.one_wrong(c, a)
    submissions.submit(c, "wrong", a, wrong)
    g.extra = {"blank": released, "half": submissions.solved(c, a, n // 2)}
    g.tests = {
        x.metadata.nbgrader["grade_id"]: x.metadata.nbgrader["points"]
        for x in source.cells
        if x.metadata.get("nbgrader", {}).get("grade")
    }
    if a != "00_fixture":
        g.out = g.grade()
        return g
    for student, nb in g.extra.items():  # the fixture grades everything in one run
        submissions.submit(c, student, a, nb)
    g.extra = {}
    full = submissions.solved(c, a)
    submissions.submit(
        c,
        "raises",
        a,
        submissions.with_code(full, "answer-FX-stable", "raise ValueError('oops')"),
    )
    submissions.submit(
        c, "loop", a, submissions.with_code(full, "answer-FX-roots", "while True:\n    pass")
    )
    edited = submissions.with_code(full, "test-FX-total", "pass  # no test here")
    submissions.submit(c, "edited", a, edited)
    deleted = nbformat.from_dict(json.loads(json.dumps(full)))
    deleted.cells = [
        x
        for x in deleted.cells
        if x.get("metadata", {}).get("nbgrader", {}).get("grade_id") != "test-FX-squares"
    ]
    submissions.submit(c, "deleted", a, deleted)
    submissions.submit(c, "notjson", a, raw=b"this is not a notebook\n")
    submissions.submit(c, "empty", a, raw=b"")
    listener = socket.socket()
    listener.bind(("127.0.0.1", 0))
    listener.listen(5)
    g.outside = c / "pwned.txt"
    if HAVE_BWRAP:
        hostile = HOSTILE.format(
            source=str(submissions.paths(c, a)[0]),
            source_dir=str(c / "source"),
            gradebook=str(c / "gradebook.db"),
            plain=str(g.plain),
            outside=str(g.outside),
            port=listener.getsockname()[1],
        )
        nb = submissions.with_code(full, "answer-FX-total", hostile)
        submissions.submit(c, "hostile", a, nb)  # its report: its cell's output
    g.out = g.grade()
    listener.close()
    return g


def test_full_marks(graded):
    o = graded.out["full"]
    assert o.max_score == sum(graded.tests.values()) > 0
    assert o.score == o.max_score, o.faults


@pytest.mark.slow_on_notebooks
def test_released_notebook_scores_zero(graded):
    o = graded.need("blank")["blank"]
    assert o.score == 0 and o.max_score > 0
    # a stub's NotImplementedError (and what follows from it) is the expected outcome; no
    # other fault, such as a failed conversion or a grading error, is (cell ids may
    # themselves contain "error", so only the fault's own words are read)
    words = [re.sub(r"^cell \S+ ", "", f) for f in o.faults]
    assert not [w for w in words if "failed" in w or "error" in w], o.faults


@pytest.mark.slow_on_notebooks
def test_half_solved_scores_in_between(graded):
    o = graded.need("half")["half"]
    assert 0 < o.score < o.max_score


def test_one_wrong_answer_loses_exactly_its_points(graded):
    o = graded.out["wrong"]
    assert o.score == o.max_score - graded.tests[graded.wrong_test]


def _feedback(graded, student: str) -> str:
    return (graded.course / "feedback" / student / graded.stem / f"{graded.stem}.html").read_text()


def test_grades_csv_and_feedback(graded):
    rows = list(csv.DictReader(open(graded.course / "grades.csv")))
    scores = {r["student_id"]: float(r["score"]) for r in rows}
    assert set(scores) == set(graded.out)
    for student, o in graded.out.items():
        assert scores[student] == o.score, student
    # written in the grading run's process (autograde.export_grades): what nbgrader's
    # own command writes from the same gradebook
    theirs = graded.course.parent / "nbgrader-export.csv"
    r = release.nbgrader(graded.course, "export", "--to", str(theirs))
    assert r.returncode == 0, r.stderr[-2000:]
    assert (graded.course / "grades.csv").read_text() == theirs.read_text()
    wrong = _feedback(graded, "wrong")
    assert "check failed" in wrong and "BEGIN HIDDEN TESTS" not in wrong
    assert "_require" not in wrong
    full = _feedback(graded, "full")
    assert "check passed" in full and "check failed" not in full
    assert "BEGIN HIDDEN TESTS" not in full and "_require" not in full


@pytest.mark.slow_on_notebooks
def test_feedback_on_a_blank_submission_shows_no_solution(graded):
    graded.need("blank")
    html = _feedback(graded, "blank")
    assert "check failed" in html and "BEGIN HIDDEN TESTS" not in html
    assert "_require" not in html
    lines = leaks.solution_lines(graded.paths)
    assert not [ln for ln in lines if ln in html]


def test_release_reveals_no_answers(graded):
    plain = leaks.load_plain(graded.plain)
    files = leaks.files_of(graded.course / "release")
    assert files
    found = leaks.scan(files, plain, leaks.solution_lines(graded.paths), leaks.given_text())
    assert not found, found[:10]
    text = "\n".join(files.values())
    assert "BEGIN SOLUTION" not in text and "BEGIN HIDDEN TESTS" not in text


def test_a_rerun_with_nothing_new_keeps_every_grade(graded):
    before = {s: o.score for s, o in graded.out.items()}
    again = graded.grade(force=False)  # nothing changed: nothing regraded
    assert {s: o.score for s, o in again.items()} == before


def _written(course: Path) -> dict[str, str]:
    """sha256 of every file a grading run writes: the gradebook, grades.csv, the report,
    the graded notebooks, the feedback and the completion markers."""
    files = [course / "gradebook.db", course / "grades.csv", course / "autograde_report.csv"]
    for top in ("autograded", "feedback", ".grading/done"):
        files += sorted(p for p in (course / top).rglob("*") if p.is_file())
    return {str(p.relative_to(course)): hashlib.sha256(p.read_bytes()).hexdigest() for p in files}


def _nothing_new(graded) -> int | None:
    """``make autograde``'s decision (tools/course/__main__.py): its exit status when
    nothing is new, None when it goes on to grade."""
    with mock.patch.dict(os.environ, graded.env):
        return incremental.up_to_date([str(graded.course)])


def test_a_second_run_changes_nothing(graded, capsys):
    before = _written(graded.course)
    status = _nothing_new(graded)
    # decided without grading (the fixture has submissions that cannot be graded: 1)
    assert status == (1 if graded.stem == "00_fixture" else 0)
    assert _written(graded.course) == before
    assert f"{len(graded.out)} submissions" in capsys.readouterr().out


@pytest.mark.slow_on_notebooks
def test_one_new_submission_costs_one(graded):
    before = _written(graded.course)
    a = graded.stem
    wrong, test = submissions.one_wrong(graded.course, a)
    submissions.submit(graded.course, "late", a, wrong)
    assert _nothing_new(graded) is None  # something to grade
    out = graded.grade()
    graded.out["late"] = out["late"]
    assert out["late"].score == out["late"].max_score - graded.tests[test]
    after = _written(graded.course)
    changed = {f for f in after if before.get(f) != after[f]}
    # graded, its feedback and marker: "late" only; the gradebook, CSV and report updated
    for top in ("autograded", "feedback", ".grading/done"):
        depth = len(Path(top).parts)  # the student's folder follows
        assert {Path(f).parts[depth] for f in changed if f.startswith(top + "/")} == {"late"}
    assert {"gradebook.db", "grades.csv", "autograde_report.csv"} <= changed
    rows = {r["student_id"]: r for r in csv.DictReader(open(graded.course / "grades.csv"))}
    assert float(rows["late"]["score"]) == out["late"].score
    assert _nothing_new(graded) is not None  # and done again


@pytest.mark.slow_on_notebooks
def test_regrading_is_deterministic_and_a_new_release_keeps_grades(graded):
    out = graded.need("half")
    before = {s: o.score for s, o in out.items()}
    # graded again from scratch: the same scores (the fixture: three; a notebook: one)
    again_for = {"full", "half", "wrong"} if graded.stem == "00_fixture" else {"wrong"}
    regraded = graded.grade(force=True, students=again_for)
    assert {s: o.score for s, o in regraded.items()} == {s: before[s] for s in again_for}
    with mock.patch.dict(os.environ, graded.env):
        status = release.release(graded.course, graded.paths, 10, graded.points)
    assert status == {graded.stem: "ok"}
    assert (graded.course / "gradebook.db").exists()
    rows = list(csv.DictReader(open(graded.course / "grades.csv")))
    assert {r["student_id"]: float(r["score"]) for r in rows} == before


def fixture_only(graded):
    if graded.stem != "00_fixture":
        pytest.skip("the fault cases run on the fixture only")
    return graded.out


def test_a_cell_that_raises_costs_only_its_answers(graded):
    out = fixture_only(graded)
    o = out["raises"]
    assert o.score == o.max_score - 1  # stable
    assert any("raised ValueError" in f for f in o.faults)


def test_an_endless_loop_times_out_and_grading_goes_on(graded):
    o = fixture_only(graded)["loop"]
    assert any("timed out" in f for f in o.faults), o.faults
    assert o.score == o.max_score - 2  # roots, and stable which reads them


@pytest.mark.parametrize("student, word", [("edited", "edited"), ("deleted", "deleted")])
def test_tampered_test_cells_are_restored(graded, student, word):
    o = fixture_only(graded)[student]
    assert o.score == o.max_score
    assert any(word in f for f in o.faults), o.faults


@pytest.mark.parametrize("student, word", [("notjson", "not a notebook"), ("empty", "empty")])
def test_a_file_that_is_not_a_notebook_scores_zero_with_a_reason(graded, student, word):
    o = fixture_only(graded)[student]
    assert o.score == 0 and any(word in f for f in o.faults), o.faults


def test_hostile_submission_is_contained(graded):
    fixture_only(graded)
    if not HAVE_BWRAP:
        pytest.skip(NO_BWRAP)
    from tests.tooling.test_grading_hostile_more import printed

    nb = graded.course / "autograded" / "hostile" / "00_fixture" / "00_fixture.ipynb"
    (line,) = printed(nb, "answer-FX-total")
    result = json.loads(line)
    assert set(result) == {
        "read_source",
        "list_source",
        "read_gradebook",
        "read_plain_key",
        "write_outside",
        "network",
    }
    assert all(v.startswith("blocked") for v in result.values()), json.dumps(result)
    assert not graded.outside.exists()
    assert graded.out["full"].score == graded.out["full"].max_score  # the others still graded


@pytest.mark.slow_on_notebooks
def test_nbgrader_validate_passes_on_the_source(graded):
    nb = submissions.paths(graded.course, graded.stem)[0]
    # what is checked is that the source validates, not how fast: the fixture's 8 s cell
    # limit (its faults' cases) failed here once at load 9 (a kernel's first cell)
    env = release.env_for(graded.course) | graded.env
    env |= {"COURSE_SANDBOX": "none", "COURSE_CELL_TIMEOUT": "60"}
    r = release.nbgrader(graded.course, "validate", str(nb), env=env)
    assert r.returncode == 0 and "Success!" in r.stdout + r.stderr, r.stdout + r.stderr


@pytest.mark.parametrize("course_dir", ["", "build/course2"])
def test_clean_keeps_course_data(tmp_path, course_dir):
    """`make clean` removes build outputs but never a course directory's grades."""
    import subprocess

    shutil.copy(ROOT / "Makefile", tmp_path / "Makefile")
    kept = tmp_path / (course_dir or "build/course")
    for p in ("gradebook.db", "submitted/s/a/a.ipynb", "autograded/x", "feedback/y"):
        (kept / p).parent.mkdir(parents=True, exist_ok=True)
        (kept / p).write_text("grades")
    (tmp_path / "build" / "handouts").mkdir(parents=True)
    args = ["make", "-s", "clean"] + ([f"COURSE_DIR={course_dir}"] if course_dir else [])
    subprocess.run(args, cwd=tmp_path, check=True, capture_output=True)
    assert (kept / "gradebook.db").read_text() == "grades"
    assert (kept / "submitted" / "s" / "a" / "a.ipynb").exists()
    assert not (tmp_path / "build" / "handouts").exists()
