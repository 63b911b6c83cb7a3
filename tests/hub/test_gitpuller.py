"""The nbgitpuller link of ``tools.hub link`` brings a workbook into a student's home, and
pulling again keeps the student's own edits (nbgitpuller's merge rules)."""

from __future__ import annotations

import json
import shutil
import subprocess
import tempfile
import urllib.parse
from pathlib import Path

import pytest
from hubharness import NOTEBOOK, Client, Hub, api_token, start_server

import tools.hub as hubtool

pytestmark = pytest.mark.hub


@pytest.fixture
def workbook_repo(hub: Hub):
    """A small git repository of the workbook (one notebook) the student's server can read
    (owned by the student: git refuses repositories of other users, which a real course
    avoids by pulling over https from its git host)."""
    student = hub.students[-1]
    tmp = Path(tempfile.mkdtemp(prefix="hubt-gitpuller-"))
    work = tmp / "workbook"
    (work / "notebooks").mkdir(parents=True)
    shutil.copy(NOTEBOOK, work / "notebooks" / NOTEBOOK.name)
    git = ["git", "-c", "user.name=Course", "-c", "user.email=course@example.org"]
    subprocess.run([*git, "init", "-q", "-b", "main", str(work)], check=True)
    subprocess.run([*git, "-C", str(work), "add", "."], check=True)
    subprocess.run([*git, "-C", str(work), "commit", "-q", "-m", "workbook"], check=True)
    subprocess.run(["chown", "-R", f"{student.name}:{student.name}", str(tmp)], check=True)
    tmp.chmod(0o755)
    yield work
    shutil.rmtree(tmp, ignore_errors=True)


def _pull(hub: Hub, token: str, name: str, repo: str) -> list[dict]:
    q = urllib.parse.urlencode({"repo": repo, "branch": "main"})
    r = Client(hub.url, token).get(f"/user/{name}/git-pull/api?{q}", timeout=300)
    assert r.status == 200, (r.status, r.body[:300])
    events = [json.loads(line[5:]) for line in r.body.splitlines() if line.startswith("data:")]
    assert events and events[-1].get("phase") == "finished", events[-3:]
    return events


def test_the_link_pulls_the_workbook_into_the_home(hub: Hub, workbook_repo: Path):
    student = hub.students[-1]
    token = api_token(hub, student)
    start_server(hub, token, student.name)
    repo = f"file://{workbook_repo}"
    link = hubtool.link(repo, hub.url, "main", folder="workbook")
    assert link.startswith(f"{hub.url}/hub/user-redirect/git-pull?")
    # the link, followed by the student's logged-in browser, lands on their own git-pull
    # page (through the spawn page when the hub starts their server first)
    b = Client(hub.url)
    assert b.login(student).status in (302, 303)
    landed = b.get(link.removeprefix(hub.url), timeout=300)
    assert landed.status == 200, (landed.status, landed.url)
    assert urllib.parse.urlparse(landed.url).path == f"/user/{student.name}/git-pull", landed.url
    _pull(hub, token, student.name, repo)
    pulled = student.home / "workbook" / "notebooks" / NOTEBOOK.name
    assert pulled.exists()
    r = hub.as_user(student, "stat", "-c", "%U", str(pulled))
    assert r.stdout.strip() == student.name
    # a student's edit survives the next pull
    edited = hub.as_user(student, "sh", "-c", f"echo '# mine' >> '{pulled}'")
    assert edited.returncode == 0
    _pull(hub, token, student.name, repo)
    assert pulled.read_text().rstrip().endswith("# mine")
