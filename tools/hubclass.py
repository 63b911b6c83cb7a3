"""A class on the hub in a few commands: accounts, grading of everyone, the students' repo.

Used by ``python -m tools.hub`` (tools/hub.py):

* :func:`roster` - students and instructors from a CSV (``username,first_name,last_name,
  email,role``): system users with their real names (GECOS and nbgrader's gradebook, which
  the Formgrader shows), new accounts get a generated password written to a file only
  root can read; existing accounts keep theirs unless asked.
* :func:`grade_all` - collect, autograde (in parallel), generate and release feedback for
  every collected submission of an assignment, each step going on past a failing student;
  it ends with who failed and why (also ``~/course/grade-<assignment>.json``).
* :func:`student_repo` - a git repository of the release and the course_lib wheel, never
  the source: what the nbgitpuller link and the Kubernetes hook pull. It is scanned for
  solution markers and key values before it is committed.
"""

from __future__ import annotations

import csv
import datetime as _dt
import json
import os
import pwd
import re
import secrets
import shutil
import subprocess
import sys
import time
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
#: What ``useradd`` (Debian's NAME_REGEX), PAM and nbgrader (no ``+``) all accept.
USERNAME = re.compile(r"^[a-z_][a-z0-9_-]{0,31}$")
ROLES = ("student", "instructor")
#: Solution markers that must never reach a student (nbgrader's and the workbook's).
MARKERS = ("BEGIN SOLUTION", "END SOLUTION", "BEGIN HIDDEN TESTS", "END HIDDEN TESTS")


class RosterError(ValueError):
    """A roster or a user name that cannot be used; the message says which and why."""


def check_username(name: str) -> str:
    """``name`` if it is a login name useradd and PAM accept, else a clear error.

    >>> check_username("ana_martinez")
    'ana_martinez'
    >>> check_username("Ana.Martinez")  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    tools.hubclass.RosterError: username 'Ana.Martinez' is not allowed: ... (e.g. 'ana_martinez')
    """
    if USERNAME.match(name):
        return name
    hint = re.sub(r"[^a-z0-9_-]", "_", name.lower()).lstrip("-0123456789")[:32] or "student1"
    raise RosterError(
        f"username {name!r} is not allowed: use 1 to 32 lower-case letters, digits, '-' or "
        f"'_', starting with a letter or '_' (e.g. {hint!r})"
    )


@dataclass
class Member:
    username: str
    first_name: str
    last_name: str
    email: str = ""
    role: str = "student"


def read_roster(path: Path) -> list[Member]:
    """The roster's rows, all checked before anything is changed (line numbers in errors)."""
    with open(path, newline="", encoding="utf-8") as fh:
        rows = list(csv.DictReader(fh))
    members, seen, errors = [], set(), []
    for i, row in enumerate(rows, start=2):
        row = {(k or "").strip().lower(): (v or "").strip() for k, v in row.items()}
        try:
            name = check_username(row.get("username", ""))
            role = row.get("role", "") or "student"
            if role not in ROLES:
                raise RosterError(f"role must be one of {', '.join(ROLES)}, got {role!r}")
            if name in seen:
                raise RosterError(f"username {name!r} appears twice")
            for field in ("first_name", "last_name"):
                if any(c in row.get(field, "") for c in ":,\n"):
                    raise RosterError(f"{field} may not hold ':' or ','")
        except RosterError as exc:
            errors.append(f"{path}:{i}: {exc}")
            continue
        seen.add(name)
        members.append(
            Member(name, row.get("first_name", ""), row.get("last_name", ""),
                   row.get("email", ""), role)
        )  # fmt: skip
    if errors:
        raise RosterError("the roster has errors, nothing was changed:\n" + "\n".join(errors))
    return members


def new_password() -> str:
    """16 URL-safe characters, never one that a spreadsheet reads as a formula's start
    (``token_urlsafe`` begins with ``-`` one time in 64): the passwords file shows it
    as it is (:func:`write_passwords`)."""
    from course_lib.grader.csvsafe import FORMULA_START

    while (pw := secrets.token_urlsafe(12)).startswith(FORMULA_START):
        pass
    return pw


def check_password(password: str) -> str:
    """``password`` if the passwords file can hold it as it is, else RosterError: one
    that begins with a formula's character (``= + - @``, a tab or line break) would be
    written with the spreadsheet's text mark ``'`` before it (the rule of the grade
    exports, :func:`course_lib.grader.csvsafe.text_cell`), which is no longer it."""
    from course_lib.grader.csvsafe import text_cell

    if text_cell(password) != password or "\n" in password or "\r" in password:
        raise RosterError(
            "--password-stdin: the password may not begin with '=', '+', '-', '@' or a "
            "space before one, nor hold a line break (a spreadsheet would run it as a "
            "formula; the passwords file is CSV)"
        )
    return password


def write_passwords(path: Path, pairs: list[tuple[str, str]]) -> Path:
    """Append ``user,password`` rows to ``path`` (CSV, created 0600 in a 0700 folder,
    root's), by the grade exports' rule (:func:`course_lib.grader.csvsafe.safe_rows`:
    no cell that a spreadsheet runs as a formula; a comma or quote quoted)."""
    from course_lib.grader.csvsafe import safe_rows

    text = safe_rows([[name, pw] for name, pw in pairs])
    path.parent.mkdir(parents=True, exist_ok=True)
    path.parent.chmod(0o700)
    fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_APPEND | os.O_NOFOLLOW, 0o600)
    os.fchmod(fd, 0o600)
    with os.fdopen(fd, "a", encoding="utf-8", newline="") as fh:
        fh.write(text)
    return path


def set_passwords(pairs: list[tuple[str, str]]) -> None:
    """All passwords in one ``chpasswd`` call, through its stdin (never argv)."""
    if pairs:
        text = "".join(f"{n}:{p}\n" for n, p in pairs)
        subprocess.run(["chpasswd"], input=text, text=True, check=True)


def ensure_account(name: str, group: str, full_name: str = "") -> bool:
    """Create the system user (home 0700) or add it to ``group``; True if it is new."""
    try:
        pwd.getpwnam(name)
        new = False
        cmd = ["usermod", "-a", "-G", group] + (["-c", full_name] if full_name else [])
        subprocess.run([*cmd, name], check=True)
    except KeyError:
        new = True
        cmd = ["useradd", "--create-home", "--shell", "/bin/bash", "--groups", group]
        subprocess.run([*cmd, *(["-c", full_name] if full_name else []), name], check=True)
    os.chmod(pwd.getpwnam(name).pw_dir, 0o700)  # no student reads another's home
    return new


#: Run as an instructor in the course environment: the roster's names into nbgrader's
#: gradebook (the Formgrader's "Manage Students" shows them).
_GRADEBOOK = """
import json, os, sys
from nbgrader.api import Gradebook
rows = json.load(sys.stdin)
url = "sqlite:///" + os.path.expanduser("~/course/gradebook.db")
with Gradebook(url, course_id=os.environ["COURSE_ID"]) as gb:
    for r in rows:
        gb.update_or_create_student(r["username"], first_name=r["first_name"] or None,
                                    last_name=r["last_name"] or None, email=r["email"] or None)
print(len(rows))
"""


def as_instructor(name: str, cmd: list[str], env: dict[str, str], **kw):
    """``cmd`` as the instructor ``name`` in their course folder, with the hub's env."""
    home = pwd.getpwnam(name).pw_dir
    pairs = [f"{k}={v}" for k, v in {"HOME": home, "USER": name, **env}.items()]
    return subprocess.run(
        ["runuser", "-u", name, "--", "env", "-i", *pairs, *cmd],
        cwd=os.path.join(home, "course"), capture_output=True, text=True, **kw,
    )  # fmt: skip


def gradebook_names(instructor: str, members: list[Member], env: dict[str, str], py: Path):
    rows = [m.__dict__ for m in members if m.role == "student"]
    r = as_instructor(instructor, [str(py), "-c", _GRADEBOOK], env, input=json.dumps(rows))
    if r.returncode != 0:
        raise RuntimeError(f"gradebook of {instructor}: {r.stderr.strip()[-800:]}")


# --- grading everyone -------------------------------------------------------------------


def _nbgrader(instructor: str, env: dict[str, str], *args: str, timeout: float = 1800):
    return as_instructor(instructor, ["nbgrader", *args], env, timeout=timeout)


def _why(r: subprocess.CompletedProcess) -> str:
    """The telling lines of a failed nbgrader run (not its "see the traceback above")."""
    text = r.stdout + r.stderr
    lines = [
        ln.strip()
        for ln in text.splitlines()
        if ("ERROR" in ln or "Error" in ln) and "see the the above traceback" not in ln
    ]
    return " | ".join(lines[-3:]) if lines else text.strip()[-300:]


def _per_student(instructor, env, step: list[str], student: str) -> str | None:
    """One nbgrader step for one student; None when it worked, else why not. A locked
    gradebook (parallel writers on sqlite) is retried."""
    for attempt in range(4):
        r = _nbgrader(instructor, env, *step, "--student", student)
        log = Path(pwd.getpwnam(instructor).pw_dir) / "course" / "grade-logs"
        log.mkdir(exist_ok=True)
        (log / f"{student}-{step[0]}.log").write_text(r.stdout + r.stderr)
        subprocess.run(["chown", "-R", instructor, str(log)], check=False)
        if r.returncode == 0:
            return None
        if "database is locked" not in r.stdout + r.stderr:
            break
        time.sleep(2 + 3 * attempt)
    return _why(r) or f"exit {r.returncode}"


def grade_all(instructor: str, assignment: str, env: dict[str, str], jobs: int = 2) -> dict:
    """Collect, autograde, generate and release feedback for every student of
    ``assignment``; never stops at one student. Returns (and writes to
    ``~instructor/course/grade-<assignment>.json``) who got through and who failed where."""
    course = Path(pwd.getpwnam(instructor).pw_dir) / "course"
    failed: dict[str, dict[str, str]] = {}
    r = _nbgrader(instructor, env, "collect", assignment, "--update")
    collected = {}
    report_file = course / f"collect-{assignment}.json"
    if report_file.exists():
        collected = json.loads(report_file.read_text())
        for s, why in collected.get("failed", {}).items():
            failed.setdefault(s, {})["collect"] = why
    elif r.returncode != 0:
        failed["*"] = {"collect": _why(r)}
    students = sorted(
        p.parent.name for p in (course / "submitted").glob(f"*/{assignment}") if p.is_dir()
    )
    todo = [s for s in students if s not in failed]
    steps = (["autograde", assignment, "--force"], ["generate_feedback", assignment, "--force"])
    for step in steps:
        with ThreadPoolExecutor(max_workers=max(1, jobs)) as pool:
            runs = [pool.submit(_per_student, instructor, env, step, s) for s in todo]
            outcomes = [(s, run.result()) for s, run in zip(todo, runs, strict=True)]
        for s, why in outcomes:
            if why:
                failed.setdefault(s, {})[step[0]] = why
        todo = [s for s, why in outcomes if not why]
    r = _nbgrader(instructor, env, "release_feedback", assignment)
    for m in re.finditer(r"Feedback not released for (\S+): (.*)", r.stdout + r.stderr):
        failed.setdefault(m.group(1), {})["release_feedback"] = m.group(2)
    if r.returncode != 0 and not failed:
        failed["*"] = {"release_feedback": _why(r)}
    summary = {
        "assignment": assignment,
        "students": students,
        "graded": [s for s in students if s not in failed],
        "failed": failed,
        "collect_skipped": collected.get("skipped", {}),
        "collect_ignored": collected.get("ignored", []),
    }
    out = course / f"grade-{assignment}.json"
    out.write_text(json.dumps(summary, indent=1) + "\n")
    subprocess.run(["chown", instructor, str(out)], check=False)
    return summary


def print_summary(summary: dict) -> None:
    n, ok = len(summary["students"]), len(summary["graded"])
    print(f"{summary['assignment']}: {ok} of {n} students collected, graded and given feedback")
    for s, steps in sorted(summary["failed"].items()):
        for step, why in steps.items():
            print(f"  FAILED {s} at {step}: {why}")
    for s, lines in sorted(summary["collect_skipped"].items()):
        for line in lines:
            print(f"  {s}: {line}")
    for line in summary["collect_ignored"]:
        print(f"  IGNORED {line}")


# --- the students' repository ------------------------------------------------------------


def scan_for_leaks(folder: Path, solutions: list[Path], skip: tuple[str, ...] = ()) -> list[str]:
    """Solution markers, solution lines, method tests' references and key values in the
    text files under ``folder`` (tools.course.leaks), course_lib's own lines exempt as in
    the wheel scan; folders named in ``skip`` (and ``.git``) are not scanned."""
    from tools.course import leaks

    files = {}
    for p in sorted(folder.rglob("*")):
        parts = p.relative_to(folder).parts
        if {".git", *skip} & set(parts) or p.is_symlink() or not p.is_file():
            continue
        if p.suffix == ".whl":
            files.update(leaks.files_of(p))
        elif text := _text(p):
            files[str(p)] = text

    # the wheel's METADATA is the README, which documents the markers by name, and the
    # grading modules (course_lib.grader) name them to handle them: a module of the wheel
    # that is exactly the checkout's course_lib source is library code, not a solution
    def library_module(name: str, text: str) -> bool:
        _, _, inner = name.partition(".whl!")
        src = ROOT / inner
        return inner.startswith("course_lib/") and src.is_file() and src.read_text() == text

    found = [
        f"{n}: marker {m!r}"
        for n, t in files.items()
        if not n.endswith(".dist-info/METADATA") and not library_module(n, t)
        for m in MARKERS
        if m in t
    ]
    refs = sorted(leaks.method_references(solutions))
    found += [
        f"{n}: method test reference {r!r}"
        for n, t in files.items()
        if not library_module(n, t)
        for r in refs
        if r in t
    ]
    library = "\n".join(p.read_text() for p in (ROOT / "course_lib").rglob("*.py"))
    lines = {ln for ln in leaks.solution_lines(solutions) if ln not in library}
    plain = leaks.load_plain(ROOT / "data" / "answers.toml")
    return found + leaks.scan(files, plain, lines, leaks.given_text())


def _text(p: Path) -> str:
    from tools.course import leaks

    if p.suffix not in leaks.TEXT_SUFFIXES:
        return ""
    return leaks._text(p.name, p.read_text(encoding="utf-8", errors="replace"))


def student_repo(release: Path, out: Path, wheel: Path | None, solutions: list[Path]) -> Path:
    """A git repository (branch ``main``) of an nbgrader release folder and the wheel.

    ``release`` is a course's ``release/`` (``make release`` or the instructor's
    ``~/course/release``): one folder per assignment, the student version. Refuses to
    commit when the leak scan finds anything; ``out`` is made afresh each time (a new
    commit on top of the previous one, so that nbgitpuller updates the homes)."""
    if not release.is_dir() or not any(release.iterdir()):
        raise SystemExit(f"{release} holds no released assignment (make release first)")
    keep_git = out / ".git"
    work = out.with_name(out.name + ".new")
    shutil.rmtree(work, ignore_errors=True)
    work.mkdir(parents=True)
    for a in sorted(p for p in release.iterdir() if p.is_dir()):
        shutil.copytree(a, work / a.name, symlinks=False, ignore=shutil.ignore_patterns(".*"))
    if wheel is not None:
        (work / "wheels").mkdir()
        shutil.copy(wheel, work / "wheels" / wheel.name)
    (work / "README.md").write_text(
        "# Marine control: the assignments\n\nThe released notebooks (no solutions) and the "
        "course_lib wheel (`pip install wheels/*.whl`).\n"
    )
    found = scan_for_leaks(work, solutions)
    if found:
        shutil.rmtree(work)
        raise SystemExit("the student repository would leak:\n" + "\n".join(found[:20]))
    if keep_git.exists():
        shutil.move(str(keep_git), work / ".git")
    shutil.rmtree(out, ignore_errors=True)
    work.rename(out)
    git = ["git", "-C", str(out), "-c", "user.name=course", "-c", "user.email=course@localhost"]
    if not (out / ".git").exists():
        subprocess.run([*git, "init", "-q", "-b", "main"], check=True)
    subprocess.run([*git, "add", "-A"], check=True)
    stamp = _dt.datetime.now(_dt.UTC).strftime("%Y-%m-%d %H:%M UTC")
    subprocess.run([*git, "commit", "-q", "--allow-empty", "-m", f"release {stamp}"], check=True)
    return out


@dataclass
class RosterResult:
    made: list[str]
    updated: list[str]
    passwords: list[tuple[str, str]]
    members: list[Member]


def load_roster(path: Path, groups: dict[str, str], reset: bool = False) -> RosterResult:
    """Accounts for every row of the roster (checked first, all rows or none); new
    accounts, and all of them with ``reset``, get a generated password (returned, for
    :func:`write_passwords`; set through chpasswd's stdin)."""
    members = read_roster(path)
    result = RosterResult([], [], [], members)
    for m in members:
        full = f"{m.first_name} {m.last_name}".strip()
        new = ensure_account(m.username, groups[m.role], full)
        (result.made if new else result.updated).append(m.username)
        if new or reset:
            result.passwords.append((m.username, new_password()))
    set_passwords(result.passwords)
    return result


if __name__ == "__main__":  # pragma: no cover
    sys.exit("use python -m tools.hub")
