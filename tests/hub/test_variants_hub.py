"""Per-student variants on the class hub (issue 25's done-when), with 04_cables.

The hub's ``course`` step (``python -m tools.hub course``) writes every student's variant
key into the instructor's course and their variant file into their home
(``~/.course_lib/variants/04_cables.variant.json``, theirs, mode 0600), which the
released notebook finds with no setup. Two students fetch 04, see different given
numbers in the first output, hand in their own worked notebooks (their variant's
answers typed in, as worked by hand) through the exchange, and both score full marks
("Autograde all", ``tools.hub grade``); their notebooks swapped, each loses exactly the
points of the variant-dependent answers on which the two variants differ. Run as root
with ``HUB_TESTS=1`` (``make hub-test``).
"""

from __future__ import annotations

import ast
import json
import pwd
import subprocess
import sys
from pathlib import Path

import nbformat
import pytest
from hubharness import ROOT, Hub, User, api_token, running_hub, skip_reason

pytestmark = pytest.mark.hub

sys.path.insert(0, str(ROOT))
from course_lib.handin_reading import compare  # noqa: E402
from tools.course import submissions  # noqa: E402

NOTEBOOK = ROOT / "notebooks" / "04_cables.ipynb"
A = NOTEBOOK.stem
SCORES = """\
import json, sys
from nbgrader.api import Gradebook
with Gradebook("sqlite:///" + sys.argv[1]) as gb:
    print(json.dumps({s: gb.find_submission(sys.argv[2], s).score for s in sys.argv[3:]}))
"""
FIRST_OUTPUT = """\
import nbformat
from nbclient import NotebookClient
nb = nbformat.read("04_cables.ipynb", 4)
first = next(c for c in nb.cells if c.cell_type == "code")
nb.cells = [first]
NotebookClient(nb, timeout=300, kernel_name="python3").execute()
print("".join(o.get("text", "") for o in nb.cells[0].outputs))
"""


def _ok(r: subprocess.CompletedProcess, what: str) -> subprocess.CompletedProcess:
    assert r.returncode == 0, f"{what} failed:\n{r.stdout[-3000:]}\n{r.stderr[-3000:]}"
    return r


@pytest.fixture(scope="module")
def hub():
    reason = skip_reason()
    if reason:
        pytest.skip(reason)
    with running_hub(notebooks=(NOTEBOOK,)) as h:
        yield h


def _variant_file(user: User) -> Path:
    return user.home / ".course_lib" / "variants" / f"{A}.variant.json"


def _record(hub: Hub, user: User) -> dict:
    assert hub.instructor is not None
    path = hub.instructor.home / "course" / "grading" / "variants" / A / f"{user.name}.json"
    return json.loads(path.read_text())


def _checks(source: str) -> list[tuple[str, str, str]]:
    """(problem, name, variable) of each ``check``/``verify`` call on a plain name."""
    out = []
    for node in ast.walk(ast.parse(source.split("### BEGIN HIDDEN TESTS")[0])):
        if isinstance(node, ast.Call) and getattr(node.func, "attr", "") in ("check", "verify"):
            args = node.args
            if len(args) >= 3 and isinstance(args[2], ast.Name):
                if all(isinstance(a, ast.Constant) for a in args[:2]):
                    out.append((args[0].value, args[1].value, args[2].id))
    return out


def _worked(course: Path, record: dict) -> tuple[dict, dict[str, set]]:
    """The solved notebook with every variant-dependent answer typed in (this variant's
    key values, as a student who worked them out by hand: the numbers, booleans); and,
    per test cell, the (problem, name) pairs typed in that it checks."""
    nb = submissions.solved(course, A)
    answer, tests = None, {}
    for cell in nb.cells:
        meta = cell.get("metadata", {}).get("nbgrader", {})
        if meta.get("solution"):
            answer = cell
        elif meta.get("grade") and answer is not None:
            tests[meta["grade_id"]] = set()
            for problem, name, var in _checks(cell.source):
                entry = record["entries"].get(problem, {}).get(name)
                if entry is not None and isinstance(entry["value"], bool | int | float):
                    answer.source += f"\n{var} = {entry['value']!r}  # worked by hand"
                    tests[meta["grade_id"]].add((problem, name))
    return nb, tests


def _differs(a: dict, b: dict) -> bool:
    """Whether variant a's value fails variant b's rule: the grader's own rule
    (:func:`course_lib.handin_reading.compare`, grid cells within rtol), which must agree
    with the plain relative gap wherever that is far from the edge. Near the edge
    (rtol/2 to 2 rtol) the grid decides: two students' variants can land there, as a
    hub run found (04: 630 against 629, a gap of 1.6e-3 at rtol 1e-3)."""
    x, y = a["value"], b["value"]
    if isinstance(y, bool) or isinstance(x, bool):
        return x != y
    ok, _ = compare("P", "x", float(x), float(y), b["floor"], b["rtol"])
    gap = abs(x - y) / max(abs(y), b["floor"], 1e-300)
    if gap < b["rtol"] / 2 or gap > 2 * b["rtol"]:
        assert ok == (gap < b["rtol"] / 2), (a, b, gap)
    return not ok


def _hand_in(hub: Hub, user: User, nb: dict, token: str) -> None:
    folder = user.home / hub.course_id / A
    (folder / f"{A}.ipynb").write_text(json.dumps(nb), encoding="utf-8")
    subprocess.run(["chown", f"{user.name}:{user.name}", str(folder / f"{A}.ipynb")], check=True)
    env = {"JUPYTERHUB_API_TOKEN": token}
    _ok(hub.as_user(user, "nbgrader", "submit", A, extra_env=env), f"submit {user.name}")


def _grade(hub: Hub) -> dict[str, float]:
    prof = hub.instructor
    assert prof is not None
    r = hub.tool("grade", A, "--instructor", prof.name, "-j", "2", check=False)
    assert r.returncode == 0, r.stdout[-3000:] + r.stderr[-3000:]
    gradebook = prof.home / "course" / "gradebook.db"
    names = [s.name for s in hub.students]
    r = _ok(hub.as_user(prof, "python", "-c", SCORES, str(gradebook), A, *names), "scores")
    return json.loads(r.stdout)


def test_each_student_has_their_own_variant_file_only(hub: Hub):
    s1, s2 = hub.students
    for me, other in ((s1, s2), (s2, s1)):
        path = _variant_file(me)
        st = path.stat()
        assert st.st_uid == pwd.getpwnam(me.name).pw_uid
        assert st.st_mode & 0o777 == 0o600 and path.parent.stat().st_mode & 0o777 == 0o700
        body = json.loads(path.read_text())
        assert body["student"] == me.name and "key" not in body and "entries" not in body
        assert _ok(hub.as_user(me, "cat", str(path)), "read my own").stdout
        r = hub.as_user(other, "cat", str(path))
        assert r.returncode != 0 and "Permission denied" in r.stderr, (r.stdout, r.stderr)
    assert _record(hub, s1)["data"] != _record(hub, s2)["data"]


def test_two_students_see_different_numbers_score_full_and_swapped_lose(hub: Hub):
    prof = hub.instructor
    assert prof is not None
    course = prof.home / "course"
    _ok(hub.as_user(prof, "nbgrader", "generate_assignment", A, "--force", cwd=course), "gen")
    _ok(hub.as_user(prof, "nbgrader", "release_assignment", A, "--force", cwd=course), "release")
    s1, s2 = hub.students
    shown = {}
    for s in (s1, s2):
        _ok(hub.as_user(s, "nbgrader", "fetch_assignment", A), f"fetch {s.name}")
        folder = s.home / hub.course_id / A
        r = _ok(hub.as_user(s, "python", "-c", FIRST_OUTPUT, cwd=folder), f"run {s.name}")
        shown[s.name] = r.stdout
        length = _record(hub, s)["data"]["cable"]["P20"]["length"]
        assert f"{'P20':>8s}.{'length':<26s} {length:>10.4g} m" in r.stdout, r.stdout
    assert shown[s1.name] != shown[s2.name]
    records = {s.name: _record(hub, s) for s in (s1, s2)}
    worked = {s.name: _worked(course, records[s.name]) for s in (s1, s2)}
    source = nbformat.read(course / "source" / A / f"{A}.ipynb", 4)
    points = {
        c.metadata.nbgrader["grade_id"]: float(c.metadata.nbgrader.get("points", 0))
        for c in source.cells
        if c.get("metadata", {}).get("nbgrader", {}).get("grade")
        and not c.metadata.nbgrader.get("solution")
    }
    full = sum(points.values())
    tokens = {s.name: api_token(hub, s) for s in (s1, s2)}
    for s in (s1, s2):  # each their own
        _hand_in(hub, s, worked[s.name][0], tokens[s.name])
    assert _grade(hub) == {s1.name: full, s2.name: full}
    for me, other in ((s1, s2), (s2, s1)):  # swapped: each hands in the other's
        _hand_in(hub, me, worked[other.name][0], tokens[me.name])
    scores = _grade(hub)
    for me, other in ((s1, s2), (s2, s1)):
        mine, theirs = records[me.name]["entries"], records[other.name]["entries"]
        lost = sum(
            points[gid]
            for gid, pairs in worked[other.name][1].items()
            if any(
                p in theirs and n in theirs[p] and _differs(theirs[p][n], mine[p][n])
                for p, n in pairs
            )
        )
        assert 0 < lost < full
        assert scores[me.name] == pytest.approx(full - lost), (me.name, scores, lost)
