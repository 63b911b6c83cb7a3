"""Who may see what on the class's hub: tested against a running hub and real system
users, each denial next to a positive control (the owner can), so that no test passes
because the thing it protects is missing."""

from __future__ import annotations

import pytest
from hubharness import ASSIGNMENT, EXCHANGE, Client, Hub, api_token, start_server

pytestmark = pytest.mark.hub


def _ok(r, what):
    assert r.returncode == 0, f"{what} failed:\n{r.stdout}\n{r.stderr}"


@pytest.fixture(scope="module")
def course(hub: Hub):
    """The instructor releases 05 with nbgrader's commands; student 1 fetches and submits."""
    prof, s1 = hub.instructor, hub.students[0]
    assert prof is not None
    _ok(
        hub.as_user(
            prof, "nbgrader", "generate_assignment", ASSIGNMENT, "--force", cwd=prof.home / "course"
        ),  # fmt: skip
        "generate",
    )
    _ok(
        hub.as_user(
            prof, "nbgrader", "release_assignment", ASSIGNMENT, "--force", cwd=prof.home / "course"
        ),  # fmt: skip
        "release",
    )
    if not (s1.home / hub.course_id / ASSIGNMENT).exists():  # other hub tests may have
        _ok(hub.as_user(s1, "nbgrader", "fetch_assignment", ASSIGNMENT), "fetch")
    token = {"JUPYTERHUB_API_TOKEN": api_token(hub, s1)}  # as in the student's server
    _ok(hub.as_user(s1, "nbgrader", "submit", ASSIGNMENT, extra_env=token), "submit")
    # as root; the newest of student 1's (other hub tests may have submitted before)
    mine = [p for p in (hub.exchange_course / "inbound").iterdir() if p.name.startswith(s1.name)]
    inbound = sorted((p for p in mine if p.name.startswith(s1.name + "+")),
                     key=lambda p: (p / "timestamp.txt").read_text())  # fmt: skip
    assert inbound and (inbound[-1] / "receipt.json").exists()
    return {
        "submission": inbound[-1] / f"{ASSIGNMENT}.ipynb",
        "fetched": s1.home / hub.course_id / ASSIGNMENT / f"{ASSIGNMENT}.ipynb",
        "source": prof.home / "course" / "source" / ASSIGNMENT / f"{ASSIGNMENT}.ipynb",
        "gradebook": prof.home / "course" / "gradebook.db",
    }


@pytest.fixture(scope="module")
def tokens(hub: Hub):
    return {u.name: api_token(hub, u) for u in hub.users}


def test_a_student_cannot_read_another_students_home(hub: Hub, course):
    s1, s2 = hub.students
    assert hub.as_user(s1, "cat", str(course["fetched"])).returncode == 0  # control: the owner can
    for cmd in (
        ["ls", str(s1.home)],
        ["cat", str(course["fetched"])],
        ["cat", str(s1.home / ".bashrc")],
    ):
        r = hub.as_user(s2, *cmd)
        assert r.returncode != 0 and "Permission denied" in r.stderr, (cmd, r.stdout[:200])


def test_a_student_cannot_read_another_students_submission(hub: Hub, course):
    """The hardened exchange (course_lib.grader.exchange): ``inbound/`` is root's, readable
    by the instructors' group only; a submission's folder and files too (0750/0640). No
    student lists it, reads a submission even knowing its full name, or writes there.
    The collected copy is in the instructor's private home."""
    s1, s2 = hub.students
    sub = course["submission"]
    assert sub.exists()
    inbound = hub.exchange_course / "inbound"
    for who in (s1, s2):  # nobody lists the inbound, not even the submitter
        r = hub.as_user(who, "ls", str(inbound))
        assert r.returncode != 0 and "Permission denied" in r.stderr, r.stdout
        r = hub.as_user(who, "cat", str(sub))  # the full name known: still nothing
        assert r.returncode != 0 and "Permission denied" in r.stderr, r.stdout
        r = hub.as_user(who, "mkdir", str(inbound / f"{s2.name}+{ASSIGNMENT}+x+y"))
        assert r.returncode != 0 and "Permission denied" in r.stderr, r.stdout
    assert hub.as_user(hub.instructor, "head", "-c", "1", str(sub)).returncode == 0  # control
    student, assignment, _stamp, rand = sub.parent.name.split("+")
    assert (student, assignment) == (s1.name, ASSIGNMENT) and len(rand) >= 8
    # nbgrader shows a student only their own submissions
    r = hub.as_user(s2, "nbgrader", "list", "--inbound")
    assert s1.name not in r.stdout + r.stderr
    # what the instructor collects lands in their home, which no student can enter
    r = hub.as_user(s2, "ls", str(hub.instructor.home))
    assert r.returncode != 0 and "Permission denied" in r.stderr


def test_a_student_cannot_read_the_instructors_source_or_gradebook(hub: Hub, course):
    prof = hub.instructor
    for key in ("source", "gradebook"):
        assert hub.as_user(prof, "head", "-c", "16", str(course[key])).returncode == 0  # control
        for s in hub.students:
            r = hub.as_user(s, "head", "-c", "16", str(course[key]))
            assert r.returncode != 0 and "Permission denied" in r.stderr, (key, s.name)
    # nor the instructor's course folder through nbgrader's exchange (released copy only)
    released = hub.exchange_course / "outbound" / ASSIGNMENT / f"{ASSIGNMENT}.ipynb"
    text = released.read_text()
    assert "### BEGIN SOLUTION" not in text and "### BEGIN HIDDEN TESTS" not in text


def test_a_student_cannot_reach_another_users_server(hub: Hub, tokens):
    s1, s2 = hub.students
    for s in (s1, s2):
        start_server(hub, tokens[s.name], s.name)
    mine = Client(hub.url, tokens[s1.name]).get(f"/user/{s1.name}/api/contents")
    assert mine.status == 200, mine  # control
    for path in (
        f"/user/{s2.name}/api/contents",
        f"/user/{s2.name}/api/kernels",
        f"/user/{hub.instructor.name}/formgrader/api/assignments",
    ):
        r = Client(hub.url, tokens[s1.name]).get(path, follow=False)
        assert r.status in (302, 403, 404) and '"content"' not in r.body, (path, r.status)
    # with a logged-in browser session: the other user's Lab is refused
    c = Client(hub.url)
    assert c.login(s1).status in (302, 303)
    r = c.get(f"/user/{s2.name}/lab")
    assert r.status == 403 or "/hub/login" in r.url or f"/user/{s2.name}/lab" not in r.url, r.url


def test_a_student_is_not_a_hub_admin(hub: Hub, tokens):
    for u in hub.users:  # the instructor is not an admin either
        c = Client(hub.url, tokens[u.name])
        me = c.get("/hub/api/user")
        assert me.status == 200 and me.json()["admin"] is False and me.json()["name"] == u.name
        assert c.get("/hub/api/users").status == 403
        other = next(o for o in hub.users if o is not u)
        assert c.request("POST", f"/hub/api/users/{other.name}/server", {}).status in (403, 404)
        assert c.request("DELETE", f"/hub/api/users/{other.name}").status in (403, 404)
    b = Client(hub.url)
    b.login(hub.students[0])
    assert b.get("/hub/admin").status == 403


def test_unauthenticated_requests_get_only_the_login_page(hub: Hub):
    s1, prof = hub.students[0], hub.instructor
    paths = [
        "/",
        "/hub/",
        "/hub/home",
        "/hub/admin",
        "/hub/token",
        "/hub/spawn",
        f"/user/{s1.name}/lab",
        f"/user/{s1.name}/api/contents",
        f"/user/{s1.name}/files/.bashrc",
        f"/user/{prof.name}/formgrader",
        "/hub/api/users",
        f"/hub/api/users/{s1.name}",
        f"/hub/api/users/{s1.name}/tokens",
    ]
    for path in paths:
        r = Client(hub.url).get(path)
        login_page = (
            r.status == 200
            and r.url.split("?")[0].endswith("/hub/login")
            and 'name="password"' in r.body
        )
        refused = r.status in (401, 403) and '"name"' not in r.body and '"content"' not in r.body
        assert login_page or refused, (path, r.status, r.url)
    assert Client(hub.url).get("/hub/login").status == 200
    # a wrong password: no session
    bad = Client(hub.url)
    r = bad.login(type(s1)(s1.name, s1.password + "x"))
    assert r.status == 403
    after = bad.get(f"/user/{s1.name}/api/contents")
    assert after.status == 403 or after.url.split("?")[0].endswith("/hub/login"), after.status
    assert '"content"' not in after.body


def test_one_users_token_does_not_work_for_another(hub: Hub, tokens):
    s1, s2 = hub.students
    start_server(hub, tokens[s2.name], s2.name)
    own = Client(hub.url, tokens[s2.name])
    assert own.get(f"/hub/api/users/{s2.name}").status == 200  # control
    assert own.get(f"/user/{s2.name}/api/status").status == 200
    foreign = Client(hub.url, tokens[s1.name])
    assert foreign.get(f"/hub/api/users/{s2.name}").status in (403, 404)
    assert foreign.get(f"/hub/api/users/{s2.name}/tokens").status in (403, 404)
    assert foreign.request("POST", f"/hub/api/users/{s2.name}/tokens", {}).status in (403, 404)
    assert foreign.request("DELETE", f"/hub/api/users/{s2.name}/server").status in (403, 404)
    r = foreign.get(f"/user/{s2.name}/api/status", follow=False)
    assert r.status in (302, 403), r.status
    # a made-up token is nobody's
    assert Client(hub.url, "0" * 32).get("/hub/api/user").status == 403
    assert EXCHANGE.exists()
