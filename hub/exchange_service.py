"""The class's exchange service: the only writer of ``inbound/`` (a JupyterHub service).

Run by the hub as a managed service (hub/jupyterhub_config.py), as root. A student's
server (the nbgrader plugin ``course_lib.grader.nbexchange.ExchangeSubmit``) sends the
files of a submission to ``POST /submit`` with the student's hub token; the service
asks the hub whose token it is (``GET /hub/api/user``) and stores the files with
:func:`course_lib.grader.exchange.record`, attributed to that user and timed by this
server's clock. A request that names a student or a time is refused and logged in the
course's audit log for the instructors.

The exchange's disk is the class's: every submission and the audit log share it. So a
student keeps the newest :data:`KEEP` submissions of an assignment (an older one is
removed when a new one is stored; the audit log says so), a request of more than
:data:`MAX_ENTRIES` files or with a name over :data:`MAX_NAME_CHARS` characters is
refused whole, and what a refused request named reaches the audit log and the answer
cut to :data:`MAX_DETAIL_CHARS` (before: each submission was kept, up to 50 MB each,
and a refused course name of 4 MB was a 4 MB line of the log; tests/hub/test_exchange_service.py).

Environment: ``JUPYTERHUB_API_URL`` (set by the hub), ``NBGRADER_EXCHANGE``,
``COURSE_ID``, ``COURSE_INSTRUCTORS`` (a group name or gid), ``COURSE_EXCHANGE_PORT``
(default 8003), ``COURSE_EXCHANGE_IP`` (default 127.0.0.1), ``COURSE_EXCHANGE_KEEP``
(default 3).
"""

from __future__ import annotations

import base64
import binascii
import json
import os
import shutil
import urllib.error
import urllib.request
from pathlib import Path

from tornado import ioloop, web

from course_lib.grader import exchange
from course_lib.grader.staging import Limits

EXCHANGE = Path(os.environ.get("NBGRADER_EXCHANGE", "/srv/nbgrader/exchange"))
COURSE_ID = os.environ.get("COURSE_ID", "marine-control")
INSTRUCTORS = os.environ.get("COURSE_INSTRUCTORS", "course-instructors")
API_URL = os.environ.get("JUPYTERHUB_API_URL", "http://127.0.0.1:8002/hub/api")
LIMITS = Limits()
ALLOWED_FIELDS = {"course", "assignment", "files"}
#: the submissions of one student and assignment kept in ``inbound/`` (the newest)
KEEP = int(os.environ.get("COURSE_EXCHANGE_KEEP", "3"))
#: the most entries a request may name (the staging keeps ``max_files`` of them)
MAX_ENTRIES = 4 * LIMITS.max_files
#: the longest name a request may give a file (the staging refuses over 255 bytes)
MAX_NAME_CHARS = 1024
#: what the audit log and an answer keep of a text that a request chose
MAX_DETAIL_CHARS = 200


def short(value: object, limit: int = MAX_DETAIL_CHARS) -> object:
    """``value`` for the audit log: a text cut to ``limit`` characters (saying how long
    it was), a list to its first 20 entries, each cut; anything else as it is.

    >>> short("x" * 300, 10)
    'xxxxxxxxxx... (300 characters)'
    >>> short(["a"] * 30)[-2:]
    ['a', '... (30 in all)']
    """
    if isinstance(value, str):
        return value if len(value) <= limit else f"{value[:limit]}... ({len(value)} characters)"
    if isinstance(value, (list, tuple)):
        kept = [short(v, limit) for v in value[:20]]
        return kept + ([f"... ({len(value)} in all)"] if len(value) > 20 else [])
    return value


def prune(course: Path, student: str, assignment: str, keep: int = KEEP) -> list[str]:
    """Remove all but the newest ``keep`` submissions of ``student`` and ``assignment``
    from ``course/inbound`` (by the time in their names, the service's own); returns the
    folders removed. Only the service's folders (``<student>+<assignment>+<time>+<id>``)
    are looked at; :func:`shutil.rmtree` follows no link (the service writes none)."""
    inbound = course / "inbound"
    prefix = f"{student}+{assignment}+"
    mine = sorted(
        e.name[len(prefix) :]
        for e in os.scandir(inbound)
        if e.name.startswith(prefix) and e.is_dir(follow_symlinks=False)
    )
    gone = [prefix + rest for rest in mine[: max(0, len(mine) - keep)]]
    for name in gone:
        shutil.rmtree(inbound / name)
    return gone


def hub_user(token: str) -> dict | None:
    """The hub's model of the token's owner, or None for a token the hub refuses."""
    req = urllib.request.Request(f"{API_URL}/user", headers={"Authorization": f"token {token}"})
    try:
        with urllib.request.urlopen(req, timeout=10) as r:
            model = json.loads(r.read())
    except (urllib.error.URLError, ValueError, OSError):
        return None
    return model if model.get("kind", "user") == "user" and model.get("name") else None


class Submit(web.RequestHandler):
    def _token(self) -> str:
        auth = self.request.headers.get("Authorization", "")
        scheme, _, token = auth.partition(" ")
        return token.strip() if scheme.lower() in ("token", "bearer") else ""

    def _refuse(self, status: int, why: str, **details) -> None:
        why = str(short(why))
        details = {k: short(v) for k, v in details.items()}
        exchange.audit(EXCHANGE / COURSE_ID, "refused", reason=why, **details)
        self.set_status(status)
        self.finish({"error": why})

    def post(self) -> None:
        token = self._token()
        model = hub_user(token) if token else None
        peer = self.request.remote_ip
        if model is None:
            return self._refuse(403, "no valid hub token", peer=peer)
        user = model["name"]
        try:
            body = json.loads(self.request.body)
        except ValueError:
            return self._refuse(400, "the body is not JSON", user=user)
        if not isinstance(body, dict):
            return self._refuse(400, "the body is not a JSON object", user=user)
        extra = sorted(set(body) - ALLOWED_FIELDS)
        if extra:  # a student or a time named by the client: an attempt, reported
            return self._refuse(400, f"fields not accepted: {', '.join(extra)}", user=user)
        course, assignment = body.get("course"), body.get("assignment")
        if course != COURSE_ID:
            return self._refuse(404, f"unknown course {course!r}", user=user)
        if not isinstance(assignment, str) or not exchange.valid_name(assignment, "assignment"):
            return self._refuse(400, "assignment must be a plain name", user=user)
        if not exchange.valid_name(user):
            return self._refuse(403, f"user name {user!r} is not a plain name", user=user)
        if not (EXCHANGE / COURSE_ID / "outbound" / assignment).is_dir():
            return self._refuse(404, f"assignment {assignment!r} is not released", user=user)
        raw = body.get("files")
        if not isinstance(raw, dict):
            return self._refuse(400, "files must be an object of name: base64", user=user)
        if len(raw) > MAX_ENTRIES:
            return self._refuse(413, f"more than {MAX_ENTRIES} files", user=user)
        if any(len(str(k)) > MAX_NAME_CHARS for k in raw):
            return self._refuse(400, f"a file name over {MAX_NAME_CHARS} characters", user=user)
        try:
            files = {str(k): base64.b64decode(v, validate=True) for k, v in raw.items()}
        except (binascii.Error, TypeError, ValueError):
            return self._refuse(400, "files must be base64", user=user)
        receipt = exchange.record(
            EXCHANGE / COURSE_ID, user, assignment, files, group=INSTRUCTORS, limits=LIMITS
        )
        exchange.audit(
            EXCHANGE / COURSE_ID, "submitted", user=user, assignment=assignment,
            folder=receipt.folder, files=len(receipt.files), skipped=short(receipt.skipped),
        )  # fmt: skip
        for folder in prune(EXCHANGE / COURSE_ID, user, assignment):
            exchange.audit(EXCHANGE / COURSE_ID, "pruned", user=user, assignment=assignment,
                           folder=folder, kept=KEEP)  # fmt: skip
        self.set_status(201)
        self.finish(receipt.public())


class Health(web.RequestHandler):
    def get(self) -> None:
        self.finish({"ok": True})


def app() -> web.Application:
    prefix = r"(?:/services/course-exchange)?"  # direct, or through the hub's proxy
    return web.Application([(prefix + r"/submit", Submit), (prefix + r"/health", Health)])


def main() -> None:
    found = exchange.prepare(EXCHANGE / COURSE_ID, INSTRUCTORS)
    for line in found:
        exchange.audit(EXCHANGE / COURSE_ID, "found at start", detail=line)
    port = int(os.environ.get("COURSE_EXCHANGE_PORT", "8003"))
    # base64 makes a body a third larger than the files it carries
    ip = os.environ.get("COURSE_EXCHANGE_IP", "127.0.0.1")  # 0.0.0.0 in the hub's pod
    app().listen(port, ip, max_body_size=LIMITS.max_total_bytes * 4 // 3 + 65536)
    ioloop.IOLoop.current().start()


if __name__ == "__main__":
    main()
