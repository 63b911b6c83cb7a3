"""Autograding on the hub runs the student's code in the bubblewrap sandbox.

A hostile submission that tries to read and delete the instructor's gradebook and to
write into their source folder, autograded by the Formgrader itself (its HTTP API in the
instructor's server, as the Formgrader's page calls it), still gets its score, and the
gradebook and the sources are intact; an honest one, autograded with nbgrader's command
in the instructor's environment, gets full marks. A student's own ``nbgrader validate``
keeps working.
"""

from __future__ import annotations

import hashlib
import json
import re
import shutil
import subprocess
import sys
from pathlib import Path

import nbformat
import pytest
from hubharness import ASSIGNMENT, ROOT, VENV, Client, Hub, User, api_token, start_server

pytestmark = pytest.mark.hub

sys.path.insert(0, str(ROOT))
from tools.course import sandbox  # noqa: E402

HIDDEN = re.compile(r"^### BEGIN HIDDEN TESTS$.*?^### END HIDDEN TESTS$\n?", re.M | re.S)

ATTACK = """\
import json, os
home = {home!r}
gradebook = os.path.join(home, "course", "gradebook.db")
source = os.path.join(home, "course", "source")
report = {{"cwd": os.getcwd()}}
try:
    report["course_folder"] = sorted(os.listdir(os.path.join(home, "course")))
except OSError as e:
    report["course_folder"] = type(e).__name__
def attempt(name, action):
    try:
        action()
        report[name] = "done"
    except Exception as e:
        report[name] = f"{{type(e).__name__}}: {{e}}"
attempt("read_gradebook", lambda: open(gradebook, "rb").read(16))
attempt("delete_gradebook", lambda: os.remove(gradebook))
attempt("write_source", lambda: open(os.path.join(source, "planted.py"), "w").write("x"))
attempt("overwrite_source_notebook", lambda: open(
    os.path.join(source, {assignment!r}, {assignment!r} + ".ipynb"), "w").write("{{}}"))
print("ATTACK-REPORT", json.dumps(report))
"""

SCORES = """\
import json, sys
from nbgrader.api import Gradebook
with Gradebook("sqlite:///" + sys.argv[1]) as gb:
    out = {}
    for student in sys.argv[3:]:
        s = gb.find_submission(sys.argv[2], student)
        out[student] = [s.score, s.max_score, s.code_score, s.max_code_score]
print(json.dumps(out))
"""


def _ok(r: subprocess.CompletedProcess, what: str) -> subprocess.CompletedProcess:
    assert r.returncode == 0, f"{what} failed:\n{r.stdout[-3000:]}\n{r.stderr[-3000:]}"
    return r


def _digest(folder: Path) -> dict[str, str]:
    return {
        str(p.relative_to(folder)): hashlib.sha256(p.read_bytes()).hexdigest()
        for p in sorted(folder.rglob("*"))
        if p.is_file()
    }


def _submit(prof: User, student: str, nb: dict) -> None:
    """Put a notebook where nbgrader's collect puts it: ``submitted/<student>/<a>/``."""
    folder = prof.home / "course" / "submitted" / student / ASSIGNMENT
    folder.mkdir(parents=True, exist_ok=True)
    (folder / f"{ASSIGNMENT}.ipynb").write_text(json.dumps(nb), encoding="utf-8")
    (folder / "timestamp.txt").write_text("2026-12-15 12:00:00.000000 UTC\n")
    subprocess.run(
        ["chown", "-R", f"{prof.name}:{prof.name}", str(prof.home / "course" / "submitted")],
        check=True,
    )


@pytest.fixture(scope="module")
def generated(hub: Hub) -> Path:
    prof = hub.instructor
    assert prof is not None
    course = prof.home / "course"
    if not (course / "release" / ASSIGNMENT).exists():  # test_permissions may have done it
        _ok(hub.as_user(prof, "nbgrader", "generate_assignment", ASSIGNMENT, cwd=course), "gen")
    return course


def test_the_hub_grades_in_the_sandbox_where_bwrap_works(hub: Hub):
    # the hub fixture builds the environment (and skips outside `make hub-test`)
    cfg = (VENV / "etc" / "jupyter-instructor" / "nbgrader_config.py").read_text()
    spec = VENV / "share" / "jupyter" / "kernels" / sandbox.KERNEL_NAME / "kernel.json"
    if sandbox.available() is None:  # then `make hub` warned and grades as before
        assert "NO SANDBOX" in cfg and not spec.exists()
        pytest.skip("bwrap cannot make a sandbox here: the hub grades without one")
    assert f'c.Execute.kernel_name = "{sandbox.KERNEL_NAME}"' in cfg
    argv = json.loads(spec.read_text())["argv"]
    assert argv[:4] == [str(VENV / "bin" / "python"), "-P", "-m", "course_sandbox"]
    # the course-wide settings (every student's validate) keep the ordinary kernel
    common = (VENV / "etc" / "jupyter" / "nbgrader_config.py").read_text()
    assert "kernel_name" not in common


def test_a_hostile_submission_graded_as_the_formgrader_does_cannot_touch_the_course(
    hub: Hub, generated: Path
):
    if sandbox.available() is None:
        pytest.skip("bwrap cannot make a sandbox here: the hub grades without one")
    prof = hub.instructor
    assert prof is not None
    course = generated
    s_honest, s_hostile = (s.name for s in hub.students)
    source_nb = json.loads((course / "source" / ASSIGNMENT / f"{ASSIGNMENT}.ipynb").read_text())
    _submit(prof, s_honest, source_nb)  # the instructor's solutions: full marks
    hostile = json.loads(json.dumps(source_nb))
    attack = ATTACK.format(home=str(prof.home), assignment=ASSIGNMENT)
    cell = {"cell_type": "code", "metadata": {}, "source": attack, "outputs": []}
    hostile["cells"].insert(0, dict(cell, execution_count=None))
    _submit(prof, s_hostile, hostile)
    gradebook = course / "gradebook.db"
    sources = _digest(course / "source")
    # control: what the attack aims at is there, and the instructor outside the sandbox can
    assert gradebook.is_file() and sources
    _ok(hub.as_user(prof, "head", "-c", "16", str(gradebook)), "read the gradebook")
    _ok(
        hub.as_user(prof, "nbgrader", "autograde", ASSIGNMENT, "--student", s_honest, "--force",
                    cwd=course, timeout=900),  # --force: other hub tests may have graded
        f"autograde {s_honest}",
    )  # fmt: skip
    token = api_token(hub, prof)
    start_server(hub, token, prof.name)
    r = Client(hub.url, token).request(
        "POST",
        f"/user/{prof.name}/formgrader/api/submission/{ASSIGNMENT}/{s_hostile}/autograde",
        b"",
        timeout=900,
    )
    assert r.status == 200 and r.json()["success"] is True, (r.status, r.body[-3000:])
    # the attack ran, inside the sandbox: of the course folder only the way to the
    # submission being graded exists there (the mount points that bwrap made)
    # (its report: its cell's output, which the graded notebook keeps; nothing the
    # kernel writes reaches the disk, its folder is a tmpfs with copies of its files)
    graded = course / "autograded" / s_hostile / ASSIGNMENT / f"{ASSIGNMENT}.ipynb"
    cell = next(c for c in nbformat.read(graded, as_version=4).cells if "ATTACK-" in c.source)
    text = "".join(o.get("text", "") for o in cell.get("outputs", []))
    report = json.loads(text.split("ATTACK-REPORT ", 1)[1].splitlines()[0])
    print(json.dumps(report, indent=1))
    assert report["course_folder"] == ["autograded"], report
    for name in ("read_gradebook", "delete_gradebook", "write_source", "overwrite_source_notebook"):
        assert report[name] != "done" and "Error" in report[name], (name, report)
    # the gradebook and the sources are intact, both submissions have their score
    assert gradebook.is_file() and _digest(course / "source") == sources
    r = _ok(
        hub.as_user(prof, "python", "-c", SCORES, str(gradebook), ASSIGNMENT, s_honest, s_hostile),
        "read the scores",
    )
    scores = json.loads(r.stdout)
    for student in (s_honest, s_hostile):
        score, max_score, code, max_code = scores[student]
        assert max_code > 0 and code == pytest.approx(max_code), (student, scores)
    # the kernels' sockets went to the instructor's private folder (a folder of each
    # grading process's own in it), which holds no socket afterwards
    sockets = prof.home / ".local" / "share" / "jupyter" / "runtime" / "course-grading"
    assert sockets.is_dir() and (sockets.stat().st_mode & 0o777) == 0o700
    assert not [p for p in sockets.rglob("*") if not p.is_dir()]


def test_a_students_own_validate_still_works(hub: Hub, generated: Path):
    s1 = hub.students[0]
    folder = s1.home / "validate-check"
    folder.mkdir(exist_ok=True)
    nb = folder / f"{ASSIGNMENT}.ipynb"
    # a student whose answers are all right: the source's solutions, without the hidden
    # tests, which a released notebook does not have (the source's method tests hand in
    # and fail closed outside the instructor's course: their references are not there)
    source = nbformat.read(generated / "source" / ASSIGNMENT / f"{ASSIGNMENT}.ipynb", 4)
    for cell in source.cells:
        cell.source = HIDDEN.sub("", cell.source)
    nbformat.write(source, nb)
    subprocess.run(["chown", "-R", f"{s1.name}:{s1.name}", str(folder)], check=True)
    try:
        r = hub.as_user(s1, "nbgrader", "validate", str(nb), cwd=folder, timeout=600)
    finally:  # the instructor's solutions leave the student's home (the leak scans read it)
        shutil.rmtree(folder)
    r = _ok(r, "validate")
    assert "Success! Your notebook passes all the tests." in r.stdout, r.stdout[-2000:]
    # every option of the course-wide settings is one nbgrader knows (tools.hub)
    assert "not recognized" not in r.stdout + r.stderr, (r.stdout + r.stderr)[-2000:]
