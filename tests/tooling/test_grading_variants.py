"""Grading against each student's own variant (issue 25), on a fixture course of its own.

``tests/fixtures/variants/00_variant.ipynb`` reads one varied quantity (``cable``
``P20.length``, declared for 04) and asks for it in nautical miles (2 points, varies)
and for half of g (1 point, the same for everyone). One release for the roster ann,
bob, cat and dan (fixed course secret), one ``autograde`` run over:

* ann: ann's own numbers typed in (a worked notebook of her variant): full marks;
* bob: ann's notebook handed in as bob: loses exactly the 2 variant-dependent points;
* cat: the formula (``L / 1852``): full marks, since the grading kernel computed with
  cat's own given data (her variant file staged for it);
* dan: the release unchanged: 0;
* eve: not on the roster at release, the formula: graded on variant 0, with the note.

Plus the lookups of ``course_lib.variants.find`` (cheap, no grading).
"""

from __future__ import annotations

import contextlib
import csv
import json
import os
import shutil
import tempfile
import types
from pathlib import Path
from unittest import mock

import nbformat
import pytest

from course_lib import variants
from course_lib.data import values
from course_lib.grader import state, trusted
from tools import variants as tv
from tools.course import autograde, incremental, key, leaks, release, sandbox, submissions
from tools.nbtools import ROOT
from tools.variants import __main__ as tv_main

pytestmark = pytest.mark.grading

FIXTURE = ROOT / "tests" / "fixtures" / "variants"
NB = FIXTURE / "00_variant.ipynb"
PLAIN = FIXTURE / "answers.toml"
POINTS = FIXTURE / "points.toml"
STEM = "00_variant"
SECRET = b"grading-variants-fixture-secret"
ROSTER = ["ann", "bob", "cat", "dan"]
ANSWER = "answer-FV-length_nmi"
HAVE_BWRAP = sandbox.available() is not None


def _key(tables):
    return {"FV": {"length_nmi": values(tables["P20"])["length"] / 1852.0}}


MODULE = types.ModuleType("fixture_variants")
MODULE.STEM = STEM  # type: ignore[attr-defined]
MODULE.key = _key  # type: ignore[attr-defined]
MODULE.CLAIMS = {}  # type: ignore[attr-defined]
MODULE.failed_claims = lambda tables, key: []  # type: ignore[attr-defined]


def _registered():
    """The fixture registered as an assignment with variants (as the notebooks are)."""
    return [
        mock.patch.dict(variants.ASSIGNMENT_DATA, {STEM: ("cable",)}),
        mock.patch.dict(tv.MODULES, {STEM: MODULE}),
    ]


def _add_students(course: Path, names: list[str]) -> None:
    from nbgrader.api import Gradebook

    with Gradebook(f"sqlite:///{course / 'gradebook.db'}") as gb:
        for name in names:
            gb.update_or_create_student(name)


def _worked(course: Path, record: dict) -> nbformat.NotebookNode:
    """A worked notebook of one variant: its numbers typed in, not computed."""
    value = record["entries"]["FV"]["length_nmi"]["value"]
    nb = submissions.solved(course, STEM)
    return submissions.with_code(nb, ANSWER, f"length_nmi = {value!r}  # worked out by hand")


@pytest.fixture(scope="module")
def graded():
    (ROOT / "build").mkdir(exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix="test-course-variants-", dir=ROOT / "build"))
    course = tmp / "course"
    student_key = tmp / "answers_check.json"
    student_key.write_text(key.render(PLAIN, [NB]))
    env = {
        "COURSE_CELL_TIMEOUT": "20",
        "COURSE_LIB_ANSWERS": str(PLAIN),
        "COURSE_LIB_KEY": str(student_key),
        "PATH": release.env_for(course)["PATH"],  # nbgrader's gradebook runs alembic
    }
    patches = [*_registered(), mock.patch.dict(os.environ, env)]
    try:
        for p in patches:
            p.start()
        (course / "grading").mkdir(parents=True, mode=0o700)
        secret = course / "grading" / "variant_secret"
        secret.write_bytes(SECRET)
        secret.chmod(0o600)
        _add_students(course, ROSTER)
        status = release.release(course, [NB], 20, POINTS)
        assert status == {STEM: "ok"}, status
        records = {s: trusted.read_variant_key(course, STEM, s) for s in ROSTER}
        submissions.submit(course, "ann", STEM, _worked(course, records["ann"]))
        submissions.submit(course, "bob", STEM, _worked(course, records["ann"]))  # swapped
        submissions.submit(course, "cat", STEM, submissions.solved(course, STEM))
        released = nbformat.read(submissions.paths(course, STEM)[1], as_version=4)
        submissions.submit(course, "dan", STEM, released)
        submissions.submit(course, "eve", STEM, submissions.solved(course, STEM))
        outcomes = autograde.autograde(course, jobs=2, sandboxed=HAVE_BWRAP)
        yield types.SimpleNamespace(
            course=course, records=records, scores={o.student: o for o in outcomes}
        )
    finally:
        for p in reversed(patches):
            p.stop()
        shutil.rmtree(tmp, ignore_errors=True)


def _graded_nb(course: Path, student: str):
    return nbformat.read(course / "autograded" / student / STEM / f"{STEM}.ipynb", 4)


def _feedback(course: Path, student: str) -> str:
    return (course / "feedback" / student / STEM / f"{STEM}.html").read_text()


def _length(record) -> float:
    return float(record["data"]["cable"]["P20"]["length"])


def test_release_writes_every_roster_students_variant(graded):
    lengths = {s: _length(r) for s, r in graded.records.items()}
    assert len(set(lengths.values())) == len(ROSTER), lengths  # the fixture needs them apart
    assert abs(lengths["ann"] / lengths["bob"] - 1) > 0.005  # beyond the 0.1 % rule
    for student in ROSTER:
        delivered = tv.delivery_path(graded.course, STEM, student)
        body = json.loads(delivered.read_text())
        assert body["student"] == student and "key" not in body and "entries" not in body
        assert body["data"]["cable"]["P20"]["length"] == lengths[student]
        plain = trusted.variant_key_path(graded.course, STEM, student)
        for path in (delivered, plain):
            assert path.stat().st_mode & 0o777 == 0o600
    assert trusted.read_variant_key(graded.course, STEM, "eve") is None


def test_own_variant_full_marks_another_loses_exactly_the_varied_points(graded):
    assert (graded.scores["ann"].score, graded.scores["ann"].max_score) == (3.0, 3.0)
    assert graded.scores["bob"].score == 1.0  # half_g only: length_nmi (2 points) lost


def test_the_kernel_computes_with_the_students_own_data(graded):
    assert graded.scores["cat"].score == 3.0
    first = _graded_nb(graded.course, "cat").cells[2]  # after the variant cell, the setup
    text = "".join(o.get("text", "") for o in first.outputs)
    assert f"L = {_length(graded.records['cat']):.0f} m" in text, text


def test_unchanged_release_scores_zero(graded):
    assert graded.scores["dan"].score == 0.0


def test_student_without_a_variant_file_is_graded_on_variant_zero_with_a_note(graded):
    assert graded.scores["eve"].score == 3.0 and not graded.scores["eve"].not_graded
    nb = _graded_nb(graded.course, "eve")
    assert "Variant of eve: none" in nb.cells[0].source
    assert "L = 4000 m" in "".join(o.get("text", "") for o in nb.cells[2].outputs)
    page = _feedback(graded.course, "eve")
    assert "graded on variant 0" in page and "not on the roster" in page


def test_feedback_report_and_autograded_notebook_name_the_variant(graded):
    for student in ("ann", "bob", "cat"):
        record = graded.records[student]
        cell = _graded_nb(graded.course, student).cells[0]
        assert cell.cell_type == "markdown" and f"Variant of {student}: attempt" in cell.source
        assert cell.metadata["course_lib"]["variant"]["data"] == record["data"]
        given = f"P20.length = {_length(record):g} m"  # as the notebook names it, with its unit
        assert given in cell.source
        page = _feedback(graded.course, student)
        assert f"Variant of {student}: attempt {record['attempt']}" in page and given in page
    with open(graded.course / "autograde_report.csv", newline="") as fh:
        rows = {r["student"]: r for r in csv.DictReader(fh)}
    assert "graded on the variant of ann" in json.dumps(rows["ann"])


def test_no_plain_key_in_feedback_or_in_a_students_variant_file(graded):
    given = json.dumps(variants.variant_zero("04_cables").data)
    for student in ROSTER:
        record = graded.records[student]
        plain = {p: {n: e["value"] for n, e in t.items()} for p, t in record["entries"].items()}
        assert leaks.key_strings(plain), "the scan would look for nothing"
        files = {"variant file": tv.delivery_path(graded.course, STEM, student).read_text()}
        if student in ("cat", "dan"):  # their own code computed it, nothing typed in
            files["feedback"] = _feedback(graded.course, student)
        assert leaks.scan(files, plain, set(), given) == []
    # the scan finds a key value where there is one
    value = graded.records["ann"]["entries"]["FV"]["length_nmi"]["value"]
    ann = {"FV": {"length_nmi": value}}
    assert leaks.scan({"a page": f"length {value:.4g} nmi"}, ann, set(), "")


def test_staged_variant_files_are_gone_after_grading(graded):
    left = list((graded.course / ".grading").rglob("*.variant.json"))
    assert left == [] and variants.ENV not in os.environ


def test_class_table_and_a_student_added_later(graded, capsys):
    assert tv_main.main(["table", STEM, "--course-dir", str(graded.course)]) == 0
    out = capsys.readouterr().out
    for student in ROSTER:
        record = graded.records[student]
        assert f"{student}\t{record['attempt']}\tP20.heave_amplitude = " in out
        assert f"P20.length = {_length(record):g} m" in out
    before = {s: tv.delivery_path(graded.course, STEM, s).read_bytes() for s in ROSTER}
    _add_students(graded.course, ["fay"])
    with mock.patch.dict(os.environ, {"COURSE_LIB_ANSWERS": str(PLAIN)}):
        done = release.release_variants(graded.course, [STEM], [NB])
    # eve is on the roster now (graded once): she gets hers, and her grade is due again
    assert done == {STEM: ["eve", "fay"]}  # the others' files are unchanged
    assert _fresh(graded.course, "eve") is None
    assert _fresh(graded.course, "ann") is not None
    assert before == {s: tv.delivery_path(graded.course, STEM, s).read_bytes() for s in ROSTER}
    assert trusted.read_variant_key(graded.course, STEM, "fay")["student"] == "fay"


# Two submissions graded at once in one process: each kernel must compute with its own
# student's variant, and the process's environment (the Formgrader's server's, whose
# other kernels inherit it) stays as it was. The barrier holds both notebooks at the start
# of their execution, after both were staged and before either kernel starts (a variant
# passed by the process's environment then reaches both kernels as the last one staged).
# nbgrader 0.9.6 itself is not thread-safe here (its utils.setenv sets and deletes
# NBGRADER_EXECUTION in os.environ around each autograde): the script replaces it with a
# tolerant copy; its Formgrader handler grades one submission at a time.
CONCURRENT = """
import contextlib, os, sys, threading, time
from pathlib import Path
from nbgrader import utils
from nbgrader.apps import NbGraderAPI
from nbgrader.coursedir import CourseDirectory
from nbgrader.preprocessors import Execute
from traitlets.config.loader import PyFileConfigLoader

course, assignment, students = Path(sys.argv[1]), sys.argv[2], sys.argv[3:]
barrier = threading.Barrier(len(students))
execute = Execute.preprocess

def wait_then_execute(self, *args, **kwargs):  # both staged, neither kernel started
    barrier.wait(120)
    return execute(self, *args, **kwargs)

Execute.preprocess = wait_then_execute


lock, depth, saved = threading.Lock(), {}, {}


@contextlib.contextmanager
def setenv(**values):  # nbgrader's own deletes a key that the other thread deleted
    with lock:  # set by the first of the overlapping calls, restored by the last
        for k, v in values.items():
            if not depth.get(k):
                saved[k] = os.environ.get(k)
            depth[k] = depth.get(k, 0) + 1
            os.environ[k] = v
    try:
        yield
    finally:
        with lock:
            for k in values:
                depth[k] -= 1
                if not depth[k]:
                    old = saved.pop(k)
                    os.environ.pop(k, None) if old is None else os.environ.__setitem__(k, old)


utils.setenv = setenv
apis = {}
for s in students:  # config (and the hooks) loaded once per API, before any thread
    cfg = PyFileConfigLoader("nbgrader_config.py", path=str(course)).load_config()
    # each its own kernel socket folder: two kernels started at once in one process
    # would pick the same free ipc "port" (make autograde has one kernel per process)
    run = Path(cfg.KernelManager.ip).parent / s
    run.mkdir(mode=0o700, parents=True, exist_ok=True)
    cfg.KernelManager.ip = str(run / "kernel")
    apis[s] = NbGraderAPI(CourseDirectory(config=cfg), config=cfg)
before = dict(os.environ)  # after the config, which sets the kernels' data and fonts
failed = []

def grade(s):
    for attempt in range(4):
        r = apis[s].autograde(assignment, s, force=True, create=True)
        log = (r.get("log") or "") + (r.get("error") or "")
        if r.get("success") or "database is locked" not in log:
            break
        time.sleep(1 + attempt)
    if not r.get("success"):
        failed.append((s, log[-2000:]))

threads = [threading.Thread(target=grade, args=(s,)) for s in students]
for t in threads:
    t.start()
for t in threads:
    t.join()
changed = sorted(k for k in set(before) | set(os.environ) if before.get(k) != os.environ.get(k))
print(failed, changed)
sys.exit(1 if failed or changed else 0)
"""


def test_two_submissions_graded_at_once_in_one_process_keep_their_variants(graded):
    """The Formgrader's case: two autograde calls of one process at the same time. Each
    kernel sees its own student's variant (named in that kernel's launch), not the
    other's; the grading process's own environment is left as it was."""
    import subprocess
    import sys

    course, students = graded.course, ["ann", "cat"]
    env = {**os.environ, **release.env_for(course)}
    env["COURSE_SANDBOX"] = "bwrap" if HAVE_BWRAP else "none"
    env.pop(variants.ENV, None)
    r = subprocess.run(
        [sys.executable, "-c", CONCURRENT, str(course), STEM, *students],
        cwd=course, env=env, capture_output=True, text=True, timeout=600,
    )  # fmt: skip
    assert r.returncode == 0, r.stdout[-3000:] + r.stderr[-3000:]
    for student in students:
        setup = _graded_nb(course, student).cells[2]
        text = "".join(o.get("text", "") for o in setup.outputs)
        assert f"L = {_length(graded.records[student]):.0f} m" in text, (student, text)
    with contextlib.closing(_gradebook(course)) as gb:
        scores = {s: gb.find_submission(STEM, s).score for s in students}
    assert scores == {"ann": 3.0, "cat": 3.0}
    assert list((course / ".grading").rglob("*.variant.json")) == []


def _gradebook(course: Path):
    from nbgrader.api import Gradebook

    return Gradebook(f"sqlite:///{course / 'gradebook.db'}")


def _fresh(course: Path, student: str, assignment: str = STEM):
    """The submission's completion record if its grade is up to date, else None."""
    digest = state.folder_hash(course / "submitted" / student / assignment)
    inputs = incremental.inputs_digest(course, assignment)
    mine = incremental.submission_inputs(course, student, assignment, inputs)
    return incremental.fresh(course, student, assignment, digest, mine)


def _toy_course(root: Path, students: list[str]) -> Path:
    """A course folder with one graded, exported, up-to-date submission per student and
    a variant key for each (no nbgrader run: only the files make autograde looks at)."""
    course = root / "course"
    for part in ("source", "release"):
        (course / part / "hw1").mkdir(parents=True)
        (course / part / "hw1" / "hw1.ipynb").write_text(part)
    (course / "nbgrader_config.py").write_text("")
    (course / "grading").mkdir()
    (course / "grading" / "trusted_key.json").write_text("{}")
    for student in students:
        (course / "submitted" / student / "hw1").mkdir(parents=True)
        (course / "submitted" / student / "hw1" / "hw1.ipynb").write_text(student)
        for top, name in (("autograded", "hw1.ipynb"), ("feedback", "hw1.html")):
            (course / top / student / "hw1").mkdir(parents=True)
            (course / top / student / "hw1" / name).write_text("x")
        record = {"assignment": "hw1", "student": student, "attempt": 0, "data": {},
                  "check_key": {}, "entries": {}}  # fmt: skip
        trusted.write_variant_key(course, record)
    for student in students:
        digest = state.folder_hash(course / "submitted" / student / "hw1")
        base = incremental.inputs_digest(course, "hw1")
        inputs = incremental.submission_inputs(course, student, "hw1", base)
        rec = {"hash": digest, "inputs": inputs, "done": True, "score": 1.0, "max_score": 1.0}
        state.write_marker(course, student, "hw1", rec)
    (course / "grades.csv").write_text("")
    return course


def test_a_changed_variant_key_regrades_that_student_only(tmp_path, monkeypatch):
    """The student's variant key is an input of their submission: a release that
    changes it (another attempt, another key) makes that grade due, nobody else's."""
    course = _toy_course(tmp_path, ["ann", "bob", "cat"])
    assert incremental.done_outcomes(course) is not None  # all up to date
    record = trusted.read_variant_key(course, "hw1", "bob")
    trusted.write_variant_key(course, {**record, "attempt": 1})
    assert incremental.done_outcomes(course) is None
    assert [s for s in ("ann", "bob", "cat") if _fresh(course, s, "hw1") is None] == ["bob"]
    graded = []  # what make autograde would grade (the graders themselves not run)
    monkeypatch.setattr(autograde, "_precheck", lambda c, s, a: ("", [], None))
    monkeypatch.setattr(
        autograde, "_grade_all", lambda c, todo, *args: graded.extend(s for s, _, _ in todo)
    )
    monkeypatch.setattr(autograde, "_finish", lambda *args: [])
    autograde.autograde(course, jobs=1, sandboxed=False)
    assert graded == ["bob"]


def test_the_variant_is_staged_per_notebook_and_named_in_its_kernels_launch(tmp_path, monkeypatch):
    """Cheap, no kernel: each notebook's resources name its own student's staged file, and
    the kernel's launch gets it in that kernel's environment; the process's is unchanged."""
    from course_lib.grader import hooks

    course = _toy_course(tmp_path, ["ann", "bob"])
    monkeypatch.setenv(variants.ENV, "/the/instructor/own.variant.json")
    grader = types.SimpleNamespace(coursedir=types.SimpleNamespace(root=str(course)))
    resources = {s: {"nbgrader": {"assignment": "hw1", "student": s}} for s in ("ann", "bob")}
    resources["eve"] = {"nbgrader": {"assignment": "hw1", "student": "eve"}}  # no variant
    for r in resources.values():
        hooks._stage_variant(grader, r)
    launched = []
    monkeypatch.setitem(hooks._ORIG, "Execute.setup_kernel", lambda self, **kw: launched.append(kw))
    for s in ("ann", "bob", "eve"):
        hooks._setup_kernel(types.SimpleNamespace(resources=resources[s]), env={"X": s})
    seen = [kw["env"][variants.ENV] for kw in launched]
    assert [json.loads(Path(p).read_text())["student"] for p in seen[:2]] == ["ann", "bob"]
    assert seen[2] == "" and [kw["env"]["X"] for kw in launched] == ["ann", "bob", "eve"]
    assert os.environ[variants.ENV] == "/the/instructor/own.variant.json"
    for folder in grader._course_variant_dirs:
        shutil.rmtree(folder, ignore_errors=True)


# ------------------------------------------------- finding the variant with no setup (cheap)


def _file(folder: Path, assignment: str, student: str) -> Path:
    folder.mkdir(parents=True, exist_ok=True)
    v = variants.draw(b"s", "04_cables", student)
    v = variants.Variant(assignment, student, 0, v.data)
    return variants.write_variant_file(folder / f"{assignment}{variants.SUFFIX}", v)


def test_find_in_the_default_folder_by_the_notebooks_folder(tmp_path, monkeypatch):
    home = tmp_path / "home"
    _file(home / ".course_lib" / "variants", "04_cables", "ann")
    work = tmp_path / "marine-control" / "04_cables"
    work.mkdir(parents=True)
    monkeypatch.setenv("HOME", str(home))
    monkeypatch.delenv(variants.ENV, raising=False)
    monkeypatch.delenv("JUPYTERHUB_USER", raising=False)
    monkeypatch.chdir(work)
    found = variants.find()
    assert found is not None and found.student == "ann"
    monkeypatch.chdir(tmp_path)  # another folder: found by the data file it varies
    assert variants.find() is None
    assert variants.find("cable").student == "ann"
    assert variants.find("container_ship") is None
    monkeypatch.setenv(variants.ENV, "")  # set but empty: variant 0
    assert variants.find("cable") is None


def test_find_refuses_another_hub_users_file(tmp_path, monkeypatch):
    path = _file(tmp_path, "04_cables", "ann")
    monkeypatch.setenv(variants.ENV, str(path))
    monkeypatch.setenv("JUPYTERHUB_USER", "bob")
    with pytest.raises(ValueError, match="'ann''s, not 'bob''s"):
        variants.find()
    monkeypatch.setenv("JUPYTERHUB_USER", "ann")
    assert variants.find().student == "ann"
