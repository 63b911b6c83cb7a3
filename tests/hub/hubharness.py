"""A JupyterHub of the tests' own: started and stopped by the test, with its own users.

Every run gets fresh system users ``hubt<run>-s1``, ``hubt<run>-s2``... and
``hubt<run>-prof`` in groups of its own, its own port, state folder
(``build/hub-test-<port>/``) and nbgrader course (``hubtest-<run>`` in the exchange), and
removes all of them afterwards (also the leftovers of an interrupted earlier run). It
reuses the single-user environment ``build/hub/venv`` (``python -m tools.hub venv``,
built on first use).
"""

from __future__ import annotations

import grp
import http.cookiejar
import json
import os
import pwd
import re
import secrets
import shutil
import socket
import subprocess
import sys
import time
import urllib.error
import urllib.parse
import urllib.request
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path

import pytest

from tools.hubclass import new_password  # as `tools.hub user` makes them: never a formula start

ROOT = Path(__file__).resolve().parents[2]
VENV = ROOT / "build" / "hub" / "venv"
EXCHANGE = Path("/srv/nbgrader/exchange")
PREFIX = "hubt"
# The released assignment of the hub tests.
NOTEBOOK = ROOT / "notebooks" / "05_ship_steering.ipynb"
ASSIGNMENT = NOTEBOOK.stem
# No virtual scrolling of notebook cells (every cell stays in the DOM for the browser).
LAB_SETTINGS = (
    ".jupyter/lab/user-settings/@jupyterlab/notebook-extension",
    "tracker.jupyterlab-settings",
    '{"windowingMode": "none"}',
)


def skip_reason() -> str | None:
    """Why the hub tests cannot run here (None if they can)."""
    if os.environ.get("HUB_TESTS") != "1":
        return (
            "the hub tests start a JupyterHub with system users of their own: they run with "
            "`make hub-test` (as root), which sets HUB_TESTS=1"
        )
    if sys.platform != "linux":
        return "the hub tests need Linux (system users, PAM)"
    if os.geteuid() != 0:
        return (
            "the hub tests need root (they create system users and start their servers): "
            "run `sudo make hub-test`"
        )
    for tool in ("useradd", "userdel", "chpasswd", "groupadd", "runuser"):
        if not shutil.which(tool):
            return f"the hub tests need {tool} (Debian package passwd / util-linux)"
    if not (
        ROOT / "hub" / "node_modules" / ".bin" / "configurable-http-proxy"
    ).exists() and not shutil.which("npm"):
        return "the hub tests need npm for configurable-http-proxy (Debian package npm)"
    if not Path("/etc/pam.d/login").exists():
        return "the hub tests need PAM (/etc/pam.d/login)"
    return None


def free_port() -> int:
    """A free port P with P+1, P+2 and P+3 free too (the proxy's API, the hub's own and
    the exchange service's)."""
    for _ in range(50):
        with socket.socket() as s:
            s.bind(("127.0.0.1", 0))
            port = s.getsockname()[1]
        if port > 65000:
            continue
        try:
            for extra in (1, 2, 3):
                with socket.socket() as s:
                    s.bind(("127.0.0.1", port + extra))
            return port
        except OSError:
            continue
    raise RuntimeError("no three consecutive free ports on 127.0.0.1")


@dataclass
class User:
    name: str
    password: str
    instructor: bool = False

    @property
    def home(self) -> Path:
        return Path(pwd.getpwnam(self.name).pw_dir)


@dataclass
class Hub:
    url: str
    state: Path
    course_id: str
    env: dict[str, str]
    students: list[User] = field(default_factory=list)
    instructor: User | None = None

    @property
    def users(self) -> list[User]:
        return self.students + ([self.instructor] if self.instructor else [])

    def tool(
        self, *args: str, check: bool = True, input: str | None = None
    ) -> subprocess.CompletedProcess:
        """``python -m tools.hub ARGS`` for this hub."""
        return subprocess.run(
            [sys.executable, "-m", "tools.hub", *args],
            cwd=ROOT,
            env=self.env,
            check=check,
            capture_output=True,
            text=True,
            input=input,
        )

    def as_user(
        self,
        user: User,
        *cmd: str,
        cwd: Path | None = None,
        timeout: float = 300,
        extra_env: dict[str, str] | None = None,
    ) -> subprocess.CompletedProcess:
        """A command run as that system user, in the course environment (as their server would)."""
        env = [
            "env",
            "-i",
            f"HOME={user.home}",
            f"USER={user.name}",
            f"PATH={VENV / 'bin'}:/usr/bin:/bin",
            f"COURSE_ID={self.course_id}",
            f"NBGRADER_EXCHANGE={EXCHANGE}",
            "JUPYTER_PREFER_ENV_PATH=0",
            "OPENBLAS_NUM_THREADS=1",
            f"COURSE_EXCHANGE_URL={self.exchange_url}",
            *(f"{k}={v}" for k, v in (extra_env or {}).items()),
        ]
        if user.instructor:  # as the hub starts an instructor's server (jupyterhub_config.py)
            env.append(f"JUPYTER_CONFIG_PATH={VENV / 'etc' / 'jupyter-instructor'}")
        return subprocess.run(
            ["runuser", "-u", user.name, "--", *env, *cmd],
            cwd=cwd or user.home,
            capture_output=True,
            text=True,
            timeout=timeout,
        )

    @property
    def exchange_url(self) -> str:
        """The exchange service (hub/exchange_service.py), on the hub's port + 3."""
        return f"http://127.0.0.1:{int(self.url.rsplit(':', 1)[1]) + 3}"

    @property
    def exchange_course(self) -> Path:
        return EXCHANGE / self.course_id


def _cleanup_stale() -> None:
    """Users, groups and courses left by an interrupted earlier run (names hubt<hex>-...)."""
    pat = re.compile(rf"^{PREFIX}[0-9a-f]{{6}}-")
    for entry in pwd.getpwall():
        if pat.match(entry.pw_name):
            subprocess.run(
                [sys.executable, "-m", "tools.hub", "remove", entry.pw_name], cwd=ROOT, check=False
            )
    for g in grp.getgrall():
        if pat.match(g.gr_name):
            subprocess.run(["groupdel", g.gr_name], check=False)
    if EXCHANGE.exists():
        for d in EXCHANGE.glob("hubtest-*"):
            shutil.rmtree(d, ignore_errors=True)


def hub_for_tests() -> Iterator[Hub]:
    """The body of a ``hub`` fixture: skip (with the reason) where the hub tests cannot
    run, else a running hub of the tests' own, removed afterwards. The hub tests share
    one for the session; the end-to-end test starts a fresh one (no earlier submissions)."""
    reason = skip_reason()
    if reason:
        pytest.skip(reason)
    with running_hub() as h:
        yield h


@contextmanager
def running_hub(
    n_students: int = 2,
    instructor: bool = True,
    notebooks: tuple[Path, ...] = (NOTEBOOK,),
    extra_env: dict[str, str] | None = None,
):
    """Start a hub with fresh users; stop it and delete them (and their homes) afterwards."""
    _cleanup_stale()
    run = secrets.token_hex(3)
    port = free_port()
    state = ROOT / "build" / f"hub-test-{port}"
    course_id = f"hubtest-{run}"
    env = dict(
        os.environ,
        HUB_STATE=str(state),
        HUB_VENV=str(VENV),
        HUB_PORT=str(port),
        COURSE_ID=course_id,
        NBGRADER_EXCHANGE=str(EXCHANGE),
        HUB_PASSWORDS=str(state / "secrets" / "passwords.csv"),
        COURSE_STUDENTS=f"{PREFIX}{run}-students",
        COURSE_INSTRUCTORS=f"{PREFIX}{run}-instructors",
        OPENBLAS_NUM_THREADS="1",
    )
    env.update(extra_env or {})
    hub = Hub(url=f"http://127.0.0.1:{port}", state=state, course_id=course_id, env=env)
    try:
        for i in range(n_students):
            u = User(f"{PREFIX}{run}-s{i + 1}", new_password())
            hub.tool("user", u.name, "--password-stdin", input=u.password + "\n")
            hub.students.append(u)
        if instructor:
            u = User(f"{PREFIX}{run}-prof", new_password(), instructor=True)
            hub.tool("user", u.name, "--password-stdin", "--instructor", input=u.password + "\n")
            hub.instructor = u
            if notebooks:
                hub.tool("course", u.name, *map(str, notebooks))
        for u in hub.users:
            folder = u.home / LAB_SETTINGS[0]
            subprocess.run(["runuser", "-u", u.name, "--", "mkdir", "-p", str(folder)], check=True)
            subprocess.run(
                ["runuser", "-u", u.name, "--", "tee", str(folder / LAB_SETTINGS[1])],
                input=LAB_SETTINGS[2],
                text=True,
                capture_output=True,
                check=True,
            )
        r = hub.tool("start", check=False)
        if r.returncode != 0:
            raise RuntimeError(f"the hub did not start:\n{r.stdout}\n{r.stderr}")
        yield hub
    finally:
        hub.tool("stop", check=False)
        logs = ROOT / "build" / "hub-test-logs"
        logs.mkdir(parents=True, exist_ok=True)
        if (state / "jupyterhub.log").exists():  # kept for a person to read
            shutil.copy(state / "jupyterhub.log", logs / f"{course_id}.log")
        for u in hub.users:
            hub.tool("remove", u.name, check=False)
        for g in (env["COURSE_STUDENTS"], env["COURSE_INSTRUCTORS"]):
            subprocess.run(["groupdel", g], check=False, capture_output=True)
        shutil.rmtree(hub.exchange_course, ignore_errors=True)
        shutil.rmtree(state, ignore_errors=True)


# --- HTTP as a browser or an API client would (stdlib only) -----------------------------


class NoRedirect(urllib.request.HTTPRedirectHandler):
    def redirect_request(self, *args, **kw):
        return None


@dataclass
class Response:
    status: int
    url: str
    headers: dict[str, str]
    body: str

    def header(self, name: str) -> str:
        """A response header by name, case-insensitively (the proxy sends lower case)."""
        return next((v for k, v in self.headers.items() if k.lower() == name.lower()), "")

    def json(self):
        return json.loads(self.body)


class Client:
    """An HTTP client with its own cookie jar; ``follow=False`` shows redirects as they are."""

    def __init__(self, base: str, token: str | None = None):
        self.base = base
        self.token = token
        self.jar = http.cookiejar.CookieJar()

    def request(
        self,
        method: str,
        path: str,
        data: dict | bytes | None = None,
        *,
        follow: bool = True,
        headers: dict[str, str] | None = None,
        form: bool = False,
        timeout: float = 60,
    ) -> Response:
        handlers: list = [urllib.request.HTTPCookieProcessor(self.jar)]
        if not follow:
            handlers.append(NoRedirect())
        opener = urllib.request.build_opener(*handlers)
        h = dict(headers or {})
        if self.token:
            h["Authorization"] = f"token {self.token}"
        body = None
        if isinstance(data, dict):
            if form:
                body = urllib.parse.urlencode(data).encode()
                h["Content-Type"] = "application/x-www-form-urlencoded"
            else:
                body = json.dumps(data).encode()
                h["Content-Type"] = "application/json"
        elif data is not None:
            body = data
        req = urllib.request.Request(self.base + path, data=body, method=method, headers=h)
        try:
            with opener.open(req, timeout=timeout) as r:
                return Response(
                    r.status, r.geturl(), dict(r.headers), r.read().decode("utf-8", "replace")
                )
        except urllib.error.HTTPError as e:
            return Response(
                e.code, e.geturl(), dict(e.headers), e.read().decode("utf-8", "replace")
            )

    def get(self, path: str, **kw) -> Response:
        return self.request("GET", path, **kw)

    def cookie(self, name: str) -> str | None:
        return next((c.value for c in self.jar if c.name == name), None)

    def login(self, user: User) -> Response:
        """The login form, as a browser submits it (xsrf cookie and field)."""
        page = self.get("/hub/login")
        xsrf = self.cookie("_xsrf") or ""
        m = re.search(r'name="_xsrf" value="([^"]+)"', page.body)
        if m:
            xsrf = m.group(1)
        return self.request(
            "POST",
            "/hub/login?next=",
            {"username": user.name, "password": user.password, "_xsrf": xsrf},
            form=True,
            follow=False,
        )


def api_token(hub: Hub, user: User) -> str:
    """A hub API token for ``user``: log in through the form (so that the hub knows the
    user), then ask the REST API for a token with the user's name and password."""
    c = Client(hub.url)
    r = c.login(user)
    if r.status not in (302, 303):
        raise RuntimeError(f"login of {user.name} failed: {r.status}")
    t = Client(hub.url).request(
        "POST",
        f"/hub/api/users/{user.name}/tokens",
        {"auth": {"username": user.name, "password": user.password}, "note": "hub tests"},
    )
    if t.status != 201:
        raise RuntimeError(f"no token for {user.name}: {t.status} {t.body[:200]}")
    return t.json()["token"]


def start_server(hub: Hub, token: str, name: str, timeout: float = 240) -> None:
    """Start ``name``'s single-user server with their API token and wait until the hub
    says it is ready (a running server is fine too)."""
    c = Client(hub.url, token)
    r = c.request("POST", f"/hub/api/users/{name}/server", {})
    assert r.status in (201, 202, 400), r  # 400: already running
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if c.get(f"/hub/api/users/{name}").json().get("servers", {}).get("", {}).get("ready"):
            return
        time.sleep(1)
    raise AssertionError(f"the server of {name} was not ready in {timeout} s")
