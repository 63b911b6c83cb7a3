"""A class of 100 from a CSV in one command (``tools.hub roster``), on the tests' hub:
real names where the Formgrader shows them, generated passwords only in a root-only
file, existing accounts left alone, bad user names refused before anything changes."""

from __future__ import annotations

import json
import os
import pwd
import stat

import pytest
from hubharness import VENV, Client, Hub, User

pytestmark = pytest.mark.hub

N = 100


@pytest.fixture(scope="module")
def roster(hub: Hub, tmp_path_factory):
    run = hub.students[0].name.rsplit("-", 1)[0]  # hubt<run>: removed by the harness too
    rows = [(f"{run}-r{i:03d}", f"Ana{i}", f"Martínez {i}") for i in range(N)]
    csv = tmp_path_factory.mktemp("roster") / "class.csv"
    csv.write_text(
        "username,first_name,last_name,email,role\n"
        + "".join(f"{u},{f},{last},{u}@example.org,student\n" for u, f, last in rows),
        encoding="utf-8",
    )
    yield csv, rows
    for u, _, _ in rows:
        hub.tool("remove", u, check=False)


def _shadow(name: str) -> str:
    for line in open("/etc/shadow", encoding="utf-8"):
        if line.startswith(name + ":"):
            return line.split(":")[1]
    raise KeyError(name)


def test_a_roster_of_100_loads_in_one_command(hub: Hub, roster):
    csv, rows = roster
    r = hub.tool("roster", str(csv), check=False)
    assert r.returncode == 0, r.stdout + r.stderr
    assert f"{N} accounts created" in r.stdout
    for u, first, last in rows:
        entry = pwd.getpwnam(u)
        assert entry.pw_gecos == f"{first} {last}"
        assert stat.S_IMODE(os.stat(entry.pw_dir).st_mode) == 0o700
    # the passwords: in a file only root reads, one per new account, never printed
    pw_file = hub.state / "secrets" / "passwords.csv"
    st = pw_file.stat()
    assert st.st_uid == 0 and stat.S_IMODE(st.st_mode) == 0o600
    assert stat.S_IMODE(pw_file.parent.stat().st_mode) == 0o700
    passwords = dict(line.split(",", 1) for line in pw_file.read_text().splitlines())
    assert all(u in passwords for u, _, _ in rows)
    assert not any(passwords[u].strip() in r.stdout + r.stderr for u, _, _ in rows)
    student = hub.students[0]
    denied = hub.as_user(student, "cat", str(pw_file))
    assert denied.returncode != 0 and "Permission denied" in denied.stderr
    # a generated password logs in to the hub (PAM)
    first = rows[0][0]
    assert Client(hub.url).login(User(first, passwords[first].strip())).status in (302, 303)
    # the Formgrader's names: nbgrader's gradebook of the instructor
    code = (
        "import json, os; from nbgrader.api import Gradebook; "
        "gb = Gradebook('sqlite:///' + os.path.expanduser('~/course/gradebook.db'), "
        "course_id=os.environ['COURSE_ID']); "
        "print(json.dumps({s.id: [s.first_name, s.last_name] for s in gb.students}))"
    )
    g = hub.as_user(hub.instructor, str(VENV / "bin" / "python"), "-c", code)
    assert g.returncode == 0, g.stderr
    names = json.loads(g.stdout.strip().splitlines()[-1])
    for u, f, last in rows:
        assert names[u] == [f, last]


def test_loading_again_resets_no_password(hub: Hub, roster):
    csv, rows = roster
    before = {u: _shadow(u) for u, _, _ in rows[:5]}
    r = hub.tool("roster", str(csv), check=False)
    assert r.returncode == 0 and "0 accounts created" in r.stdout and "0 passwords" in r.stdout
    assert {u: _shadow(u) for u in before} == before
    # only with the flag (one account, through `user`, which reads no password from argv)
    u = rows[0][0]
    r = hub.tool("user", u, "--reset-password", check=False)
    assert r.returncode == 0 and _shadow(u) != before[u]
    assert "--password " not in hub.tool("user", "--help").stdout  # only --password-stdin


def test_bad_usernames_are_refused_with_a_clear_error_and_nothing_changes(hub: Hub, tmp_path):
    csv = tmp_path / "bad.csv"
    run = hub.students[0].name.rsplit("-", 1)[0]
    csv.write_text(f"username,first_name,last_name\n{run}-ok,A,B\nAna.Martinez,Ana,Martinez\n")
    r = hub.tool("roster", str(csv), check=False)
    assert r.returncode == 2
    assert "bad.csv:3" in r.stderr and "'Ana.Martinez' is not allowed" in r.stderr, r.stderr
    assert "ana_martinez" in r.stderr  # the suggestion
    with pytest.raises(KeyError):
        pwd.getpwnam(f"{run}-ok")  # all rows checked before any account is made
    r = hub.tool("user", "Ana.Martinez", check=False)
    assert r.returncode == 2 and "not allowed" in r.stderr
