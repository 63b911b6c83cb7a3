"""nbgrader exchange plugins for the hardened exchange (:mod:`course_lib.grader.exchange`).

Set in the hub's course-wide nbgrader settings (tools/hub.py)::

    c.ExchangeFactory.submit = "course_lib.grader.nbexchange.ExchangeSubmit"
    c.ExchangeFactory.collect = "course_lib.grader.nbexchange.ExchangeCollect"
    c.ExchangeFactory.release_feedback = "course_lib.grader.nbexchange.ExchangeReleaseFeedback"

* :class:`ExchangeSubmit` (the student's server): stages the assignment folder (regular
  files only, :func:`~course_lib.grader.staging.stage`), sends the files to the
  exchange service with the student's hub token, keeps the service's receipt (its time
  and feedback secret) in nbgrader's cache, so that fetch_feedback finds the feedback.
  Every file left out is logged, which the student sees.
* :class:`ExchangeCollect` (the instructor): :func:`~course_lib.grader.exchange.collect`,
  which takes only the service's submissions, through staging, and goes on past a
  failing student; the list of who failed and why ends the log.
* :class:`ExchangeReleaseFeedback`: nbgrader's, one student at a time, going on past a
  student whose feedback cannot be released.

The plugins need nbgrader (the hub's environment has it); the rest of the package does
not import this module.
"""

from __future__ import annotations

import base64
import json
import os
import shutil
import stat
import tempfile
import urllib.error
import urllib.request
from pathlib import Path

from nbgrader.exchange.abc.exchange import ExchangeError
from nbgrader.exchange.default import collect as _collect
from nbgrader.exchange.default import release_feedback as _release_feedback
from nbgrader.exchange.default import submit as _submit
from traitlets import Unicode

from . import exchange, state
from .staging import stage

__all__ = ["ExchangeCollect", "ExchangeReleaseFeedback", "ExchangeSubmit"]

#: what nbgrader's release_feedback reads beside a student's feedback pages
SUBMISSION_FILES = ("timestamp.txt", "submission_secret.txt")
MAX_SUBMISSION_FILE = 4096


class ExchangeSubmit(_submit.ExchangeSubmit):
    """Submit through the exchange service: the server names and times the submission."""

    service_url = Unicode(
        os.environ.get("COURSE_EXCHANGE_URL", "http://127.0.0.1:8003"),
        help="The exchange service's URL (hub/exchange_service.py).",
    ).tag(config=True)

    def init_dest(self) -> None:
        if self.coursedir.course_id == "":
            self.fail("No course id specified. Re-run with --course flag.")
        self.cache_path = os.path.join(self.cache, self.coursedir.course_id)

    def _upload(self, files: dict[str, bytes]) -> dict:
        token = os.environ.get("JUPYTERHUB_API_TOKEN", "")
        if not token:
            self.fail("No hub token (JUPYTERHUB_API_TOKEN): submit from your server on the hub.")
        body = json.dumps(
            {
                "course": self.coursedir.course_id,
                "assignment": self.coursedir.assignment_id,
                "files": {k: base64.b64encode(v).decode("ascii") for k, v in files.items()},
            }
        ).encode()
        req = urllib.request.Request(
            self.service_url.rstrip("/") + "/submit",
            data=body,
            method="POST",
            headers={"Authorization": f"token {token}", "Content-Type": "application/json"},
        )
        try:
            with urllib.request.urlopen(req, timeout=120) as r:
                return json.loads(r.read())
        except urllib.error.HTTPError as e:
            detail = e.read().decode("utf-8", "replace")[:500]
            self.fail(f"The exchange refused the submission ({e.code}): {detail}")
        except OSError as e:
            self.fail(f"The exchange service is not reachable ({e}); nothing was submitted.")
        raise AssertionError("unreachable")

    def copy_files(self) -> None:
        self.init_release()
        self.check_filename_diff()
        with tempfile.TemporaryDirectory() as tmp:
            staged = Path(tmp) / "s"
            report = stage(self.src_path, staged)
            for line in report.lines():
                self.log.warning("Not submitted: %s", line)
            files = {}
            for rel in report.copied:
                if rel in exchange.RESERVED:
                    self.log.warning("Not submitted: %s: a name the exchange writes itself", rel)
                    continue
                files[rel] = (staged / rel).read_bytes()
            receipt = self._upload(files)
            for rel, why in receipt.get("skipped", []):
                self.log.warning("Not submitted (refused by the exchange): %s: %s", rel, why)
            # nbgrader's cache, as its own submit keeps it: fetch_feedback reads it.
            self.timestamp = receipt["timestamp"]
            name = f"{receipt['student']}+{receipt['assignment']}+{self.timestamp}"
            cache = Path(self.cache_path) / name
            cache.parent.mkdir(parents=True, exist_ok=True)
            shutil.copytree(staged, cache, dirs_exist_ok=True)
        (cache / "timestamp.txt").write_text(self.timestamp)
        (cache / "submission_secret.txt").write_text(receipt["secret"])
        self.log.info(
            "Submitted as: %s %s %s (%d files, time of the exchange)",
            self.coursedir.course_id, self.coursedir.assignment_id, self.timestamp,
            len(receipt.get("files", [])),
        )  # fmt: skip


class ExchangeCollect(_collect.ExchangeCollect):
    """Collect the service's submissions only, through staging, past any failing student."""

    def init_src(self) -> None:
        if self.coursedir.course_id == "":
            self.fail("No course id specified. Re-run with --course flag.")
        self.course_path = os.path.join(self.root, self.coursedir.course_id)
        self.inbound_path = os.path.join(self.course_path, "inbound")
        if not os.access(self.inbound_path, os.R_OK | os.X_OK):
            self.fail(f"You cannot read the exchange's inbound folder: {self.inbound_path}")

    def copy_files(self) -> None:
        submitted = Path(self.coursedir.root) / self.coursedir.submitted_directory
        report = exchange.collect(
            Path(self.course_path), submitted, self.coursedir.assignment_id, update=self.update
        )
        for line in report.lines():
            (self.log.error if line.startswith(("FAILED", "IGNORED")) else self.log.info)(line)
        out = Path(self.coursedir.root) / f"collect-{self.coursedir.assignment_id}.json"
        out.write_text(json.dumps(report.__dict__, indent=1, default=str) + "\n")
        self.log.info(
            "Collected %d, failed %d, entries ignored %d (report: %s)",
            len(report.collected), len(report.failed), len(report.ignored), out,
        )  # fmt: skip
        self.report = report


class ExchangeReleaseFeedback(_release_feedback.ExchangeReleaseFeedback):
    """nbgrader's release_feedback for each student in turn; one failure stops nobody."""

    def _submission_files(self, student: str) -> None:
        """nbgrader reads the submission's time and feedback secret beside the pages
        (``feedback/<student>/<assignment>/``), where the feedback hooks
        (:mod:`course_lib.grader.hooks`) copy no file: they come from the collected
        submission, ``submitted/<student>/<assignment>/`` (small regular files only)."""
        cd = self.coursedir
        src = Path(cd.format_path(cd.submitted_directory, student, cd.assignment_id))
        for name in SUBMISSION_FILES:
            st = os.lstat(src / name)
            if not stat.S_ISREG(st.st_mode) or st.st_size > MAX_SUBMISSION_FILE:
                raise ValueError(f"{src / name}: not a small regular file")
            state.write_atomic(Path(self.src_path) / name, (src / name).read_bytes())

    def copy_files(self) -> None:
        base = Path(self.src_path)  # type: ignore[has-type]  # feedback/<student or *>/<a>
        found = base.parent.parent.glob(f"*/{base.name}")  # feedback/<student>/<assignment>
        students = sorted(p.parent.name for p in found if p.is_dir())
        if self.coursedir.student_id not in ("", "*"):
            students = [s for s in students if s == self.coursedir.student_id]
        failed = {}
        for student in students:
            self.src_path = self.coursedir.format_path(
                self.coursedir.feedback_directory, student, self.coursedir.assignment_id
            )
            try:
                self._submission_files(student)
                super().copy_files()
            except (OSError, ExchangeError, ValueError) as exc:
                failed[student] = f"{type(exc).__name__}: {exc}"
                self.log.error("Feedback not released for %s: %s", student, failed[student])
        self.failed = failed
        if failed:
            self.log.error(
                "Feedback released for %d of %d students; not for: %s",
                len(students) - len(failed), len(students),
                "; ".join(f"{s} ({w})" for s, w in failed.items()),
            )  # fmt: skip
