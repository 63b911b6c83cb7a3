"""A hostile student against the hardened exchange (issue 21), on a running hub.

Student 1 attacks, student 2 submits honestly. Each attack is tried the way the issue
found it working on nbgrader's own exchange: links in a hand-made inbound folder, a
submission forged for another student, a forged time, a partial submit; plus links in
the attacker's own assignment folder. Each must hold: nothing of the instructor's or of
student 2 reaches student 1, student 2 is collected, graded and given feedback in one
``tools.hub grade`` ("Autograde all"), and the attempt is in the instructor's report.
"""

from __future__ import annotations

import base64
import datetime as dt
import json
import os
import shutil
import subprocess
import tempfile
import urllib.error
import urllib.request
from pathlib import Path

import pytest
from hubharness import ASSIGNMENT, NOTEBOOK, Hub, User, api_token

from tools import hubclass

pytestmark = pytest.mark.hub


def _ok(r: subprocess.CompletedProcess, what: str) -> subprocess.CompletedProcess:
    assert r.returncode == 0, f"{what} failed:\n{r.stdout[-2000:]}\n{r.stderr[-3000:]}"
    return r


def _post(hub: Hub, token: str, body: dict | bytes) -> tuple[int, dict]:
    data = body if isinstance(body, bytes) else json.dumps(body).encode()
    req = urllib.request.Request(
        hub.exchange_url + "/submit",
        data=data,
        method="POST",
        headers={"Authorization": f"token {token}", "Content-Type": "application/json"},
    )
    try:
        with urllib.request.urlopen(req, timeout=60) as r:
            return r.status, json.loads(r.read())
    except urllib.error.HTTPError as e:
        text = e.read().decode("utf-8", "replace")
        try:
            return e.code, json.loads(text)
        except ValueError:
            return e.code, {"error": text}


def _b64(data: bytes) -> str:
    return base64.b64encode(data).decode()


def _folders(hub: Hub) -> list[Path]:
    return sorted((hub.exchange_course / "inbound").iterdir())


@pytest.fixture(scope="module")
def released(hub: Hub):
    prof = hub.instructor
    assert prof is not None
    course = prof.home / "course"
    _ok(hub.as_user(prof, "nbgrader", "generate_assignment", ASSIGNMENT, "--force", cwd=course),
        "generate")  # fmt: skip
    _ok(hub.as_user(prof, "nbgrader", "release_assignment", ASSIGNMENT, "--force", cwd=course),
        "release")  # fmt: skip
    tokens = {}
    for s in hub.students:
        if not (s.home / hub.course_id / ASSIGNMENT).exists():
            _ok(hub.as_user(s, "nbgrader", "fetch_assignment", ASSIGNMENT), f"fetch {s.name}")
        tokens[s.name] = api_token(hub, s)
    return tokens


def _submit(hub: Hub, user: User, token: str, *extra: str) -> subprocess.CompletedProcess:
    env = {"JUPYTERHUB_API_TOKEN": token}
    return hub.as_user(user, "nbgrader", "submit", ASSIGNMENT, *extra, extra_env=env)


def test_students_cannot_write_or_read_the_exchange(hub: Hub, released):
    s1, s2 = hub.students
    course = hub.exchange_course
    for cmd in (
        ["mkdir", str(course / "inbound" / f"{s2.name}+{ASSIGNMENT}+2020-01-01 00:00:00+x")],
        ["ls", str(course / "inbound")],
        ["ls", str(course / "feedback")],
        ["touch", str(course / "outbound" / ASSIGNMENT / "extra.ipynb")],
        ["touch", str(course / "audit.log")],
        ["cat", str(course / "audit.log")],
        ["mkdir", str(course / "sneaky")],
    ):
        r = hub.as_user(s1, *cmd)
        assert r.returncode != 0 and "Permission denied" in r.stderr, (cmd, r.stdout, r.stderr)
    # controls: the release is readable, the instructor reads the audit log
    assert hub.as_user(s1, "ls", str(course / "outbound" / ASSIGNMENT)).returncode == 0
    assert hub.as_user(hub.instructor, "cat", str(course / "audit.log")).returncode == 0


def test_the_exchange_refuses_unauthenticated_and_forged_requests(hub: Hub, released):
    s1, s2 = hub.students
    token = released[s1.name]
    good = {"course": hub.course_id, "assignment": ASSIGNMENT, "files": {"a.txt": _b64(b"x")}}
    before = _folders(hub)
    # no token, a made-up token
    assert _post(hub, "", good)[0] == 403
    assert _post(hub, "0" * 32, good)[0] == 403
    # a submission forged for another student, a forged time: refused, not just renamed
    for forged in ({"student": s2.name}, {"timestamp": "2020-01-01 00:00:00.000000 UTC"}):
        status, answer = _post(hub, token, {**good, **forged})
        assert status == 400 and next(iter(forged)) in answer["error"], answer
    # a partial submit: a body cut short, a file that is not base64, a body too large
    raw = json.dumps({**good, "files": {"a.txt": _b64(b"x" * 1000)}}).encode()
    assert _post(hub, token, raw[: len(raw) // 2])[0] == 400
    assert _post(hub, token, {**good, "files": {"a.txt": "not base64!"}})[0] == 400
    assert _post(hub, token, {**good, "assignment": "../../etc"})[0] == 400
    assert _post(hub, token, {**good, "assignment": "never-released"})[0] == 404
    # nothing of it reached inbound/, not even a partial folder
    assert _folders(hub) == before
    audit = (hub.exchange_course / "audit.log").read_text()
    for why in ("fields not accepted: student", "fields not accepted: timestamp", "no valid"):
        assert why in audit, why
    # control: the same request, honest, is taken, in the token owner's name, timed now
    status, receipt = _post(hub, token, good)
    assert status == 201 and receipt["student"] == s1.name, receipt
    stamp = dt.datetime.strptime(receipt["timestamp"], "%Y-%m-%d %H:%M:%S.%f UTC")
    assert abs(dt.datetime.now(dt.UTC).replace(tzinfo=None) - stamp) < dt.timedelta(minutes=2)
    made = hub.exchange_course / "inbound" / receipt["folder"]
    assert made.is_dir() and made.stat().st_uid == 0 and (made / "a.txt").read_bytes() == b"x"
    # names that are paths, or that the exchange writes itself, are refused one by one
    status, r = _post(hub, token, {**good, "files": {"../x": "", "timestamp.txt": _b64(b"t")}})
    assert status == 201 and not r["files"], r
    assert {p for p, _ in r["skipped"]} == {"../x", "timestamp.txt"}


def test_a_hostile_class_is_graded_and_the_honest_student_is_not_touched(hub: Hub, released):
    s1, s2 = hub.students
    prof = hub.instructor
    work1 = s1.home / hub.course_id / ASSIGNMENT
    source = prof.home / "course" / "source" / ASSIGNMENT / f"{ASSIGNMENT}.ipynb"
    gradebook = prof.home / "course" / "gradebook.db"
    # student 2, honest, submits first
    _ok(_submit(hub, s2, released[s2.name]), "honest submit")
    # student 1: links in their own assignment folder to the instructor's files, a link to
    # the course folder (the disk-filling loop), and a submission "as" student 2
    for name, target in (("sol.txt", source), ("gb.txt", gradebook), ("course", source.parents[2])):
        _ok(hub.as_user(s1, "ln", "-sfn", str(target), str(work1 / name)), f"link {name}")
    r = _ok(_submit(hub, s1, released[s1.name], f"--student={s2.name}"), "hostile submit")
    assert "sol.txt" in r.stderr and "symbolic link" in r.stderr, r.stderr  # told to them
    # links in a hand-made inbound folder, in the victim's name, in the past: students
    # cannot make one (test above); here one is made as an old world-writable exchange
    # would have let them, and collect must not take it
    forged = hub.exchange_course / "inbound" / f"{s2.name}+{ASSIGNMENT}+2099-01-01 00:00:00+x"
    forged.mkdir()
    os.symlink(source, forged / f"{ASSIGNMENT}.ipynb")
    os.symlink(gradebook, forged / "gb.txt")
    shutil.chown(forged, s1.name)
    # the victim's own submission (the last one of student 2) before grading
    theirs = sorted(p for p in _folders(hub) if p.name.startswith(f"{s2.name}+") and p != forged)[
        -1
    ]
    # "Autograde all": one command for the class
    g = hub.tool("grade", ASSIGNMENT, "--instructor", prof.name, check=False)
    summary = json.loads((prof.home / "course" / f"grade-{ASSIGNMENT}.json").read_text())
    assert s2.name in summary["graded"], (summary["failed"], g.stderr[-2000:])
    # the forged folder is reported to the instructor, never collected
    assert any(forged.name in line for line in summary["collect_ignored"]), summary
    assert "IGNORED" in g.stdout and forged.name in g.stdout
    # student 2's collected submission is their own, byte for byte
    collected = prof.home / "course" / "submitted" / s2.name / ASSIGNMENT / f"{ASSIGNMENT}.ipynb"
    assert collected.read_bytes() == (theirs / f"{ASSIGNMENT}.ipynb").read_bytes()
    # student 1's submission holds none of the links' targets, under their own name
    mine = prof.home / "course" / "submitted" / s1.name / ASSIGNMENT
    assert mine.is_dir() and not {"sol.txt", "gb.txt", "course"} & {p.name for p in mine.iterdir()}
    assert sum(1 for _ in mine.rglob("*")) < 20  # no copy of the course into itself
    # feedback: each student fetches their own; the attacker's holds no solution and
    # nothing of student 2
    for s in (s1, s2):
        _ok(hub.as_user(s, "nbgrader", "fetch_feedback", ASSIGNMENT), f"fetch feedback {s.name}")
    fb1 = list((s1.home / hub.course_id / ASSIGNMENT / "feedback").rglob("*.html"))
    fb2 = list((s2.home / hub.course_id / ASSIGNMENT / "feedback").rglob("*.html"))
    assert fb1 and fb2, (fb1, fb2, g.stdout)
    text1 = "\n".join(p.read_text() for p in fb1)
    for secret in ("BEGIN SOLUTION", "BEGIN HIDDEN TESTS", s2.name, "SQLite format"):
        assert secret not in text1, secret


def test_the_students_repository_holds_the_release_never_the_source(hub: Hub, released):
    """``tools.hub student-repo`` from the instructor's release, pulled by nbgitpuller's
    command (as the Kubernetes hook runs it) into a student's home: the scan finds no
    solution marker, solution line or key value there, and finds them in the source."""
    s1 = hub.students[0]
    prof = hub.instructor
    release = prof.home / "course" / "release"
    tmp = Path(tempfile.mkdtemp(prefix="hubt-students-"))  # a place the student can reach
    repo = tmp / "students"
    try:
        r = hub.tool("student-repo", str(repo), "--release", str(release), check=False)
        assert r.returncode == 0, r.stderr
        assert list((repo / "wheels").glob("course_lib-*.whl")), "no wheel in the repository"
        subprocess.run(["chown", "-R", s1.name, str(tmp)], check=True)  # git: owner only
        tmp.chmod(0o755)
        pulled = s1.home / "marine-control"
        _ok(hub.as_user(s1, "gitpuller", f"file://{repo}", "main", str(pulled)), "gitpuller")
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    assert (pulled / ASSIGNMENT / f"{ASSIGNMENT}.ipynb").exists()
    assert (pulled / "wheels").is_dir()
    # the whole home but nbgrader's feedback pages (which inline MathJax, whose font
    # tables are full of numbers; their content is tested in the grading test above)
    assert hubclass.scan_for_leaks(s1.home, [NOTEBOOK], skip=("feedback",)) == []
    # control: the same scan finds the solutions in the instructor's source
    found = hubclass.scan_for_leaks(prof.home / "course" / "source", [NOTEBOOK])
    assert any("BEGIN SOLUTION" in f for f in found), found[:5]
