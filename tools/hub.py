"""A JupyterHub for the class on this machine: ``make hub`` / ``make hub-stop``.

Subcommands (run as root: the hub starts each user's server as that system user)::

    python -m tools.hub venv            # the single-user environment (runtime lock + wheel)
    python -m tools.hub start           # exchange, settings, hub in the background
    python -m tools.hub stop
    python -m tools.hub user NAME [--instructor] [--password-stdin] [--reset-password]
    python -m tools.hub roster CLASS.csv [--reset-passwords]    # a class in one command
    python -m tools.hub remove NAME                              # delete that user and home
    python -m tools.hub course NAME [NOTEBOOK ...]  # nbgrader source notebooks for instructor NAME
    python -m tools.hub variants --instructor NAME [ASSIGNMENT ...]  # each student's variant
    python -m tools.hub grade ASSIGNMENT --instructor NAME [-j 2]   # "Autograde all"
    python -m tools.hub student-repo OUT [--release DIR]        # release + wheel, no source
    python -m tools.hub link --repo URL --host https://hub...   # an nbgitpuller link

Passwords are never arguments: ``user`` reads one from stdin (``--password-stdin``) or
generates one; generated passwords go to ``HUB_PASSWORDS`` (default
``build/hub/secrets/passwords.csv``, mode 0600 in a 0700 folder).

State (hub database, cookie secret, logs, the venv) lives in ``HUB_STATE`` (default
``build/hub/``). Nothing here deletes a user's home, the exchange or a course's grades.
"""

from __future__ import annotations

import argparse
import grp
import hashlib
import os
import pwd
import shutil
import signal
import subprocess
import sys
import time
import urllib.parse
import urllib.request
from pathlib import Path

from tools import hubclass, hubenv
from tools.course import sandbox
from tools.hubsettings import (
    INSTRUCTOR_LAB_PLUGINS,
    INSTRUCTOR_SERVER_EXTENSIONS,
    _install_feedback,
)
from tools.hubsettings import SANDBOX_MODULE as SANDBOX_MODULE  # the tests read them here
from tools.hubsettings import SANDBOX_SOCKETS as SANDBOX_SOCKETS
from tools.hubsettings import write_kernelspec as write_kernelspec
from tools.hubsettings import write_settings as _write_settings

ROOT = Path(__file__).resolve().parent.parent
HUB_DIR = ROOT / "hub"
STATE = Path(os.environ.get("HUB_STATE", ROOT / "build" / "hub"))
VENV = Path(os.environ.get("HUB_VENV", STATE / "venv"))
EXCHANGE = Path(os.environ.get("NBGRADER_EXCHANGE", "/srv/nbgrader/exchange"))
STUDENTS = os.environ.get("COURSE_STUDENTS", "course-students")
INSTRUCTORS = os.environ.get("COURSE_INSTRUCTORS", "course-instructors")
COURSE_ID = os.environ.get("COURSE_ID", "marine-control")
#: Generated passwords (``user``, ``roster``): a file only root can read.
PASSWORDS = Path(os.environ.get("HUB_PASSWORDS", STATE / "secrets" / "passwords.csv"))
PORT = int(os.environ.get("HUB_PORT", "8000"))
URL = f"http://127.0.0.1:{PORT}"
#: The address students reach the hub at, for links (``link``); no default on purpose.
PUBLIC_URL = os.environ.get("HUB_PUBLIC_URL", "")
# The servers run as the course's users: the interpreter (the one that made the
# project's venv, Python 3.11 as the lock needs) must be one they can execute.
HUB_PYTHON = os.environ.get("HUB_PYTHON", str(Path(sys.base_prefix) / "bin" / "python3.11"))
PROXY = HUB_DIR / "node_modules" / ".bin" / "configurable-http-proxy"


def run(cmd: list[str], **kw) -> None:
    print("$", " ".join(str(c) for c in cmd), flush=True)
    subprocess.run([str(c) for c in cmd], check=True, **kw)


def _grant_traverse(path: Path) -> None:
    """Let every user reach ``path`` (o+x on its parents), saying what was changed.

    Needed where Python is installed under a private home (pyenv under /root, say); a
    department server's system Python needs nothing.
    """
    for parent in reversed(path.resolve().parents):
        mode = parent.stat().st_mode
        if not mode & 0o001:
            print(f"granting o+x (traverse, not list) on {parent} so that the course's users "
                  f"can run {path}")  # fmt: skip
            parent.chmod(mode | 0o001)


def requirement_files() -> list[Path]:
    """What the single-user environment installs (here and in the image): the runtime
    lock (the full lock until the runtime/development split exists), then the hub's pins."""
    runtime = ROOT / "requirements-runtime.txt"
    lock = runtime if runtime.exists() else ROOT / "requirements-lock.txt"
    return [lock, HUB_DIR / "requirements-hub.txt"]


def sandbox_available() -> str | None:
    """bwrap if it can make the grading sandbox for the course's (unprivileged) users.

    tools.course.sandbox's own probe, and when this runs as root the same probe again as
    the user ``nobody``: root may create namespaces where other users may not.
    """
    exe = sandbox.available()
    if exe is None or os.geteuid() != 0 or shutil.which("runuser") is None:
        return exe
    probe = ["runuser", "-u", "nobody", "--", exe, "--unshare-all", *sandbox.SYSTEM, "/bin/true"]
    try:
        r = subprocess.run(probe, capture_output=True, timeout=20, cwd="/")
    except (OSError, subprocess.TimeoutExpired):
        return None
    return exe if r.returncode == 0 else None


def write_settings(venv_dir: Path = VENV) -> None:
    """The environment's settings (:func:`tools.hubsettings.write_settings`), with the
    grading sandbox if :func:`sandbox_available`."""
    _write_settings(venv_dir, sandbox_available())


def _inputs_digest() -> str:
    """What the environment is made from: the requirement files, the package's source,
    its metadata (the README is the wheel's long description: a stale one kept a README
    that the students' repository scan refused) and the settings written into it."""
    h = hashlib.sha256(hubenv.lock_digest(requirement_files(), HUB_PYTHON).encode())
    files = [
        ROOT / "pyproject.toml",
        ROOT / "README.md",
        ROOT / "tools" / "hubsettings.py",
        ROOT / "tools" / "course" / "feedback.py",
        ROOT / "tools" / "course" / "sandbox.py",
    ]
    files += sorted((ROOT / "course_lib").rglob("*.py")) + sorted((ROOT / "data").glob("*"))
    for f in files:
        if f.is_file():
            h.update(f.name.encode() + b"\0" + f.read_bytes())
    return h.hexdigest()


def _up_to_date() -> bool:
    return hubenv.is_complete(VENV, _inputs_digest())


def _has_setuptools(python: str) -> bool:
    """Whether ``python`` has the setuptools that pyproject.toml's build-system needs."""
    probe = "import setuptools, sys; sys.exit(int(setuptools.__version__.split('.')[0]) < 68)"
    return subprocess.run([python, "-c", probe], capture_output=True).returncode == 0


def venv() -> None:
    """The single-user (and hub) environment: runtime lock, hub lock, course_lib wheel.

    The locks go into an environment keyed on their hash (tools.hubenv: a changed lock
    gets a fresh one, an interrupted build is never reused); ``VENV`` is switched to it
    once the wheel and the settings are in too."""
    _grant_traverse(Path(HUB_PYTHON))
    env = hubenv.locked_env(VENV, HUB_PYTHON, requirement_files(), run)
    hubenv.begin(env)
    py = env / "bin" / "python"
    wheels = VENV.parent / "wheels"  # beside the environment, where student-repo takes it
    shutil.rmtree(wheels, ignore_errors=True)
    # The wheel is built by the interpreter that runs this (the project's .venv, which has
    # setuptools), or in pip's build isolation: the runtime lock has no build tools.
    builder = [sys.executable, "-m", "pip", "wheel", "--no-build-isolation"]
    if not _has_setuptools(sys.executable):
        builder = [py, "-m", "pip", "wheel"]
    run([*builder, "--quiet", "--no-deps", "-w", wheels, ROOT])
    run(
        [
            py,
            "-m",
            "pip",
            "install",
            "--quiet",
            "--no-deps",
            "--force-reinstall",
            *wheels.glob("*.whl"),
        ]
    )
    _install_feedback(py)
    write_settings(env)
    jupyter = env / "bin" / "jupyter"
    for ext in INSTRUCTOR_SERVER_EXTENSIONS:
        run([jupyter, "server", "extension", "disable", "--sys-prefix", ext])
    for plugin in INSTRUCTOR_LAB_PLUGINS:
        run([jupyter, "labextension", "disable", "--level=sys_prefix", plugin])
        run([jupyter, "labextension", "lock", "--level=sys_prefix", plugin])
    hubenv.finish(env, VENV, _inputs_digest())


def _group(name: str) -> None:
    try:
        grp.getgrnam(name)
    except KeyError:
        run(["groupadd", name])


def user(
    name: str, password: str | None, instructor: bool = False, reset: bool = False
) -> str | None:
    """Create (or update) a system user of the course; instructors get the Formgrader.

    A new account gets ``password`` (read from stdin by the command line, never from its
    arguments) or a generated one, written to the root-only passwords file. An existing
    account keeps its password unless ``reset``. Returns the password set, if any.
    """
    hubclass.check_username(name)
    group = INSTRUCTORS if instructor else STUDENTS
    _group(group)
    new = hubclass.ensure_account(name, group)
    if new or reset:
        password = password or hubclass.new_password()
        hubclass.set_passwords([(name, password)])
        where = hubclass.write_passwords(PASSWORDS, [(name, password)])
        print(f"{name}: password set (in {where}, readable by root only)")
    else:
        password = None
        print(f"{name}: exists, password unchanged (--reset-password to set a new one)")
    if instructor:
        _instructor_settings(name, Path(pwd.getpwnam(name).pw_dir))
    return password


def roster(path: Path, reset: bool = False) -> hubclass.RosterResult:
    """Students and instructors of a CSV roster (tools.hubclass.load_roster), their
    names also in every instructor's gradebook; new passwords into PASSWORDS."""
    for g in (STUDENTS, INSTRUCTORS):
        _group(g)
    result = hubclass.load_roster(path, {"student": STUDENTS, "instructor": INSTRUCTORS}, reset)
    if result.passwords:
        hubclass.write_passwords(PASSWORDS, result.passwords)
    instructors = [m.username for m in result.members if m.role == "instructor"]
    instructors += [
        u for u in grp.getgrnam(INSTRUCTORS).gr_mem if u not in instructors
    ]  # every instructor's gradebook shows the class
    for name in instructors:
        _instructor_settings(name, Path(pwd.getpwnam(name).pw_dir))
        hubclass.gradebook_names(name, result.members, _user_env(), VENV / "bin" / "python")
    print(
        f"roster {path}: {len(result.made)} accounts created, {len(result.updated)} updated, "
        f"{len(result.passwords)} passwords set (in {PASSWORDS}, readable by root only)"
    )
    return result


def _user_env(instructor: bool = True) -> dict[str, str]:
    """The environment the hub gives a user's server (hub/jupyterhub_config.py)."""
    env = {
        "PATH": f"{VENV / 'bin'}:/usr/local/bin:/usr/bin:/bin",
        "COURSE_ID": COURSE_ID,
        "NBGRADER_EXCHANGE": str(EXCHANGE),
        "JUPYTER_PREFER_ENV_PATH": "0",
        "OPENBLAS_NUM_THREADS": "1",
        "OMP_NUM_THREADS": "1",
    }
    if instructor:
        env["JUPYTER_CONFIG_PATH"] = str(VENV / "etc" / "jupyter-instructor")
    return env


def _instructor_settings(name: str, home: Path) -> None:
    """The instructor's course folder ``~/course`` (private); their Formgrader comes from
    the hub (``INSTRUCTOR_CONFIG``, see hub/jupyterhub_config.py)."""
    course = home / "course"
    course.mkdir(exist_ok=True)
    course.chmod(0o700)
    subprocess.run(["chown", f"{name}:{name}", str(course)], check=True)


def remove(name: str) -> None:
    """Delete a course user made by :func:`user` and their home (tests, end of term)."""
    try:
        pwd.getpwnam(name)
    except KeyError:
        return
    for _ in range(20):  # userdel refuses while the user still has processes (exit 8)
        subprocess.run(["pkill", "-KILL", "-u", name], check=False)  # that user's only
        r = subprocess.run(["userdel", "--remove", name], capture_output=True, text=True)
        if r.returncode in (0, 12):  # 12: the home could not be removed entirely
            return
        time.sleep(0.5)
    raise SystemExit(f"could not delete the user {name}: {r.stderr.strip()}")


def course(instructor: str, notebooks: list[Path]) -> list[Path]:
    """Put nbgrader source notebooks (markers -> nbgrader metadata, tools.course.source)
    into the instructor's ``~/course/source/<stem>/``; they generate and release them
    from the Formgrader."""
    from course_lib.grader import trusted
    from tools.course.source import kernel_language_info, load_points, source_notebook
    from tools.nbtools import read, write

    entry = pwd.getpwnam(instructor)
    home = Path(entry.pw_dir)
    made = []
    # the language_info of the students' kernels (the hub's environment), so a released
    # notebook is not "modified" in JupyterLab as soon as its kernel starts
    # (before `make hub` has built the environment: the Python it is built from)
    python = VENV / "bin" / "python"
    info = kernel_language_info(python if python.exists() else HUB_PYTHON)
    for path in notebooks:
        folder = home / "course" / "source" / path.stem
        folder.mkdir(parents=True, exist_ok=True)
        target = folder / f"{path.stem}.ipynb"
        write(source_notebook(read(path), path.stem, load_points(), info), target)
        made.append(target)
    # the trusted scorer's key (the plain key, the method tests' references), as `make
    # release` writes it: the Formgrader's autograde scores from it (course_lib.grader.trusted)
    trusted.install_key(home / "course")
    subprocess.run(["chown", "-R", f"{instructor}:{instructor}", str(home / "course")], check=True)
    (home / "course" / "source").chmod(0o700)
    from tools.variants import MODULES

    with_variants = [p.stem for p in notebooks if p.stem in MODULES]
    if with_variants:  # every student of the group now; `variants` again for later ones
        variants(instructor, with_variants)
    return made


VARIANT_FOLDER = (".course_lib", "variants")  # course_lib.variants.DEFAULT_FOLDER


def _open_dir(name: str, dir_fd: int, uid: int, gid: int) -> int:
    """The folder ``name`` in ``dir_fd`` (made, 0700, owned by uid:gid), opened without
    following a link: a student's link there is refused, never written through."""
    try:
        os.mkdir(name, 0o700, dir_fd=dir_fd)
    except FileExistsError:
        pass
    fd = os.open(name, os.O_RDONLY | os.O_DIRECTORY | os.O_NOFOLLOW, dir_fd=dir_fd)
    os.fchown(fd, uid, gid)
    os.fchmod(fd, 0o700)
    return fd


def deliver_variant(student: str, source: Path) -> Path:
    """Copy a variant file into the student's home, as
    ``~/.course_lib/variants/<assignment>.variant.json``: owned by the student, mode 0600,
    in folders of mode 0700. Written as root through folder descriptors that follow no
    link, to a temporary name renamed into place (a link the student left at the name is
    replaced, never followed)."""
    entry = pwd.getpwnam(student)
    uid, gid = entry.pw_uid, entry.pw_gid
    fd = os.open(entry.pw_dir, os.O_RDONLY | os.O_DIRECTORY | os.O_NOFOLLOW)
    try:
        for part in VARIANT_FOLDER:
            inner = _open_dir(part, fd, uid, gid)
            os.close(fd)
            fd = inner
        tmp = f".{source.name}.{os.getpid()}.tmp"
        out = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL | os.O_NOFOLLOW, 0o600, dir_fd=fd)
        with os.fdopen(out, "wb") as fh:
            fh.write(source.read_bytes())
            os.fchown(fh.fileno(), uid, gid)
            os.fchmod(fh.fileno(), 0o600)
        os.rename(tmp, source.name, src_dir_fd=fd, dst_dir_fd=fd)
    finally:
        os.close(fd)
    return Path(entry.pw_dir, *VARIANT_FOLDER, source.name)


def variants(instructor: str, assignments: list[str] | None = None) -> dict[str, list[str]]:
    """Per-student variants on the hub (issue 25): for every assignment with variants
    (``assignments``, default all of ``tools.variants.MODULES`` whose source is in the
    instructor's course) and every member of the students' group, the variant key into
    the instructor's ``~/course/grading/variants/`` and the student's variant file into
    their home (:func:`deliver_variant`), where the released notebook finds it with no
    setup (``course_lib.variants.find``). Run it again for students added later;
    returns {assignment: students delivered}."""
    from tools import variants as tv

    home = Path(pwd.getpwnam(instructor).pw_dir)
    course = home / "course"
    students = sorted(grp.getgrnam(STUDENTS).gr_mem)
    stems = assignments or [s for s in sorted(tv.MODULES) if (course / "source" / s).is_dir()]
    done: dict[str, list[str]] = {}
    for stem in stems:
        nb = ROOT / "notebooks" / f"{stem}.ipynb"
        tv.release_course(course, stem, students, [nb] if nb.is_file() else None)
        done[stem] = []
        for student in students:
            deliver_variant(student, tv.delivery_path(course, stem, student))
            done[stem].append(student)
    subprocess.run(["chown", "-R", f"{instructor}:{instructor}", str(course)], check=True)
    return done


def exchange() -> list[str]:
    """The exchange's folders for the course (course_lib.grader.exchange.prepare): only
    root (the hub's exchange service) writes inbound/, instructors read it; instructors
    write outbound/ and feedback/. Returns what was found wrong (an old world-writable
    exchange's leftovers), which is printed for the instructor."""
    from course_lib.grader.exchange import prepare

    EXCHANGE.mkdir(parents=True, exist_ok=True)
    os.chown(EXCHANGE, 0, 0)
    os.chmod(EXCHANGE, 0o755)  # no longer world-writable: nobody makes folders here
    EXCHANGE.parent.chmod(0o755)
    found = prepare(EXCHANGE / COURSE_ID, INSTRUCTORS)
    for line in found:
        print(f"exchange: {line}")
    return found


def _alive(pid_file: Path) -> int | None:
    try:
        pid = int(pid_file.read_text().strip())
        os.kill(pid, 0)
        return pid
    except (OSError, ValueError):
        return None


def start(wait: float = 60.0) -> None:
    if os.geteuid() != 0:
        raise SystemExit("make hub must run as root (it starts servers as the course's users)")
    if not PROXY.exists():
        run(["npm", "ci", "--silent", "--prefix", HUB_DIR])
    if not _up_to_date():  # first use, or a lock / course_lib changed since
        venv()
    for g in (STUDENTS, INSTRUCTORS):
        _group(g)
    exchange()
    write_settings()
    STATE.mkdir(parents=True, exist_ok=True)
    STATE.chmod(0o755)
    if _alive(STATE / "jupyterhub.pid"):
        print(f"the hub is already running at {URL}")
        return
    log = open(STATE / "jupyterhub.log", "ab")
    env = dict(os.environ, HUB_STATE=str(STATE), HUB_VENV=str(VENV), HUB_PORT=str(PORT),
               COURSE_ID=COURSE_ID, NBGRADER_EXCHANGE=str(EXCHANGE))  # fmt: skip
    env["PATH"] = f"{VENV / 'bin'}:{PROXY.parent}:{env.get('PATH', '')}"
    proc = subprocess.Popen(
        [VENV / "bin" / "jupyterhub", "-f", HUB_DIR / "jupyterhub_config.py"],
        cwd=STATE, env=env, stdout=log, stderr=subprocess.STDOUT, start_new_session=True,
    )  # fmt: skip
    (STATE / "jupyterhub.pid").write_text(f"{proc.pid}\n")
    deadline = time.monotonic() + wait
    while time.monotonic() < deadline:
        if proc.poll() is not None:
            raise SystemExit(f"the hub exited ({proc.returncode}); see {STATE / 'jupyterhub.log'}")
        try:
            with urllib.request.urlopen(f"{URL}/hub/health", timeout=2) as r:
                if r.status == 200:
                    print(f"the hub is up at {URL} (log: {STATE / 'jupyterhub.log'})")
                    return
        except OSError:
            time.sleep(0.5)
    raise SystemExit(f"the hub did not answer within {wait:.0f} s; see {STATE / 'jupyterhub.log'}")


def stop() -> None:
    pid = _alive(STATE / "jupyterhub.pid")
    if pid is None:
        print("the hub is not running")
        return
    os.killpg(pid, signal.SIGTERM)  # the hub stops its proxy and the users' servers
    for _ in range(100):
        if _alive(STATE / "jupyterhub.pid") is None:
            break
        time.sleep(0.1)
    else:
        os.killpg(pid, signal.SIGKILL)
    for name in ("jupyterhub.pid", "proxy.pid"):
        (STATE / name).unlink(missing_ok=True)
    print("the hub is stopped")


def link(repo: str, host: str, branch: str = "main", folder: str = "marine-control") -> str:
    """An nbgitpuller link that clones or updates the students' repository (made by
    ``student-repo``, the release and the wheel, never this repository) into ``~/folder``."""
    if not host:
        raise SystemExit("link needs --host (or HUB_PUBLIC_URL): the address students open")
    query = urllib.parse.urlencode(
        {"repo": repo, "branch": branch, "targetpath": folder, "urlpath": f"lab/tree/{folder}"}
    )
    return f"{host.rstrip('/')}/hub/user-redirect/git-pull?{query}"


def main(argv: list[str]) -> int:
    ap = argparse.ArgumentParser(prog="python -m tools.hub", description=__doc__.split("\n")[0])
    sub = ap.add_subparsers(dest="cmd", required=True)
    sub.add_parser("venv")
    sub.add_parser("start")
    sub.add_parser("stop")
    rm = sub.add_parser("remove")
    rm.add_argument("name")
    co = sub.add_parser("course")
    co.add_argument("name")
    co.add_argument("notebooks", nargs="*", type=Path)
    va = sub.add_parser("variants", help="each student's variant into their home (issue 25)")
    va.add_argument("assignments", nargs="*")
    va.add_argument("--instructor", required=True)
    u = sub.add_parser("user", help="one account; its password from stdin or generated")
    u.add_argument("name")
    u.add_argument("--password-stdin", action="store_true", help="read the password from stdin")
    u.add_argument("--reset-password", action="store_true", help="also for an existing account")
    u.add_argument("--instructor", action="store_true")
    ro = sub.add_parser("roster", help="the accounts of a CSV (see tools/hubclass.py)")
    ro.add_argument("csv", type=Path)
    ro.add_argument("--reset-passwords", action="store_true")
    gr = sub.add_parser("grade", help="collect, autograde, feedback for everyone (Autograde all)")
    gr.add_argument("assignment")
    gr.add_argument("--instructor", required=True)
    gr.add_argument("-j", "--jobs", type=int, default=2)
    sr = sub.add_parser("student-repo", help="the students' git repository: release + wheel")
    sr.add_argument("out", type=Path)
    sr.add_argument("--release", type=Path, default=ROOT / "build" / "course" / "release")
    sr.add_argument("--wheel", type=Path, default=None)
    lk = sub.add_parser("link")
    lk.add_argument("--repo", required=True)
    lk.add_argument("--branch", default="main")
    lk.add_argument("--host", default=PUBLIC_URL)
    a = ap.parse_args(argv)
    try:
        return _dispatch(a)
    except hubclass.RosterError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2


def _dispatch(a: argparse.Namespace) -> int:
    if a.cmd == "venv":
        venv()
    elif a.cmd == "start":
        start()
    elif a.cmd == "stop":
        stop()
    elif a.cmd == "user":
        password = sys.stdin.readline().rstrip("\n") if a.password_stdin else None
        if a.password_stdin and not password:
            raise hubclass.RosterError("--password-stdin: no password on stdin")
        if password is not None:
            hubclass.check_password(password)
        user(a.name, password, a.instructor, a.reset_password)
    elif a.cmd == "roster":
        roster(a.csv, a.reset_passwords)
    elif a.cmd == "grade":
        summary = hubclass.grade_all(a.instructor, a.assignment, _user_env(), a.jobs)
        hubclass.print_summary(summary)
        return 1 if summary["failed"] else 0
    elif a.cmd == "student-repo":
        # the wheel `tools.hub venv` built (next to the environment)
        wheel = a.wheel or next(iter(sorted((VENV.parent / "wheels").glob("*.whl"))), None)
        if wheel is None:
            raise SystemExit(
                f"no course_lib wheel in {VENV.parent / 'wheels'}: run `python -m tools.hub venv`"
                " (or pass --wheel)"
            )
        sols = sorted((ROOT / "notebooks").glob("*.ipynb"))
        print(hubclass.student_repo(a.release, a.out, wheel, sols))
    elif a.cmd == "remove":
        remove(a.name)
    elif a.cmd == "variants":
        for stem, students in variants(a.instructor, a.assignments or None).items():
            print(f"{stem}: variants delivered to {len(students)} students")
    elif a.cmd == "course":
        for made in course(a.name, a.notebooks or sorted((ROOT / "notebooks").glob("*.ipynb"))):
            print(made)
    else:
        print(link(a.repo, a.host, a.branch))
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
