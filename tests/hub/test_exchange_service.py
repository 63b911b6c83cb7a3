"""The exchange service's handler (hub/exchange_service.py) without a hub: the hub's
answer about a token is faked, the rest is the service's own code over HTTP. Cheap, so
in ``make test`` too; ``make hub-test`` (test_exchange.py) attacks the running service.

Issue 20, hostile round 5. Before the fixes, one authenticated student could fill the
exchange's disk, which every submission of the class and its audit log share:

* every submission was kept: each ``POST /submit`` stored up to 50 MB more in
  ``inbound/`` (12 posts of the same assignment: 12 folders);
* a refused request wrote what it was sent into the audit log: a course name of 4 MB
  was a 4 MB line (the body may hold 67 MB), and so was the name of a refused file;
* a request of 20 000 empty files was stored with a receipt (and an audit line) that
  listed every one refused.
"""

from __future__ import annotations

import base64
import concurrent.futures
import importlib.util
import json
import sys
from pathlib import Path

import pytest
from tornado.testing import AsyncHTTPTestCase

ROOT = Path(__file__).resolve().parents[2]


@pytest.fixture
def service(tmp_path, monkeypatch):
    """The service module, its exchange in ``tmp_path``, one released assignment."""
    monkeypatch.setenv("NBGRADER_EXCHANGE", str(tmp_path / "exchange"))
    monkeypatch.setenv("COURSE_ID", "course")
    spec = importlib.util.spec_from_file_location(
        "exchange_service_under_test", ROOT / "hub" / "exchange_service.py"
    )
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    monkeypatch.setattr(mod, "hub_user", lambda token: {"name": "mallory"} if token else None)
    monkeypatch.setattr(mod, "INSTRUCTORS", None)
    (tmp_path / "exchange" / "course" / "outbound" / "hw").mkdir(parents=True)
    return mod


def _post(service, body: dict) -> tuple[int, dict]:
    """One request to the service, in a thread of its own: tornado's test case runs an
    event loop of its own, which asyncio refuses in a thread where another loop runs (an
    xdist worker in which an earlier test left one running: three failures of make test)."""
    with concurrent.futures.ThreadPoolExecutor(1) as pool:
        return pool.submit(_post_here, service, body).result()


def _post_here(service, body: dict) -> tuple[int, dict]:
    class Case(AsyncHTTPTestCase):
        def get_app(self):
            return service.app()

        def runTest(self):  # noqa: N802 (unittest's name)
            pass

    case = Case()
    case.setUp()
    try:
        r = case.fetch("/submit", method="POST", body=json.dumps(body),
                       headers={"Authorization": "token t"})  # fmt: skip
        return r.code, json.loads(r.body or b"{}")
    finally:
        case.tearDown()


def _files(**named: bytes) -> dict[str, str]:
    return {k.replace("_", "."): base64.b64encode(v).decode() for k, v in named.items()}


def _audit(service) -> list[str]:
    return (service.EXCHANGE / "course" / "audit.log").read_text().splitlines()


def test_a_student_keeps_only_the_newest_submissions_of_an_assignment(service):
    for i in range(service.KEEP + 3):
        code, _ = _post(service, {"course": "course", "assignment": "hw",
                                  "files": _files(hw_ipynb=b"{}" + bytes(i))})  # fmt: skip
        assert code == 201
    inbound = service.EXCHANGE / "course" / "inbound"
    kept = sorted(p.name for p in inbound.iterdir() if p.name.startswith("mallory+hw+"))
    assert len(kept) == service.KEEP, kept
    newest = max(kept)
    assert (inbound / newest / "hw.ipynb").read_bytes() == b"{}" + bytes(service.KEEP + 2)
    assert sum('"pruned"' in line for line in _audit(service)) == 3


def test_what_a_request_names_reaches_the_audit_log_cut(service):
    code, answer = _post(service, {"course": "c" * (4 << 20), "assignment": "hw", "files": {}})
    assert code == 404 and len(json.dumps(answer)) < 1000
    code, _ = _post(service, {"course": "course", "assignment": "hw",
                              "files": {"n" * (1 << 20): "", "hw.ipynb": ""}})  # fmt: skip
    assert code == 400
    lines = _audit(service)
    assert len(lines) == 2 and max(len(line) for line in lines) < 1000, [len(x) for x in lines]


def test_a_request_of_too_many_files_is_refused_whole(service):
    files = {f"f{i}.txt": "" for i in range(20_000)}
    code, answer = _post(service, {"course": "course", "assignment": "hw", "files": files})
    assert code == 413, answer
    assert not (service.EXCHANGE / "course" / "inbound").exists() or not any(
        (service.EXCHANGE / "course" / "inbound").iterdir()
    )
    assert max(len(line) for line in _audit(service)) < 1000


if __name__ == "__main__":
    sys.exit(pytest.main([__file__, "-q"]))
