"""One JupyterLab server for a browser test: started on a free port with a token, its
configuration and runtime files in a folder of its own, waited for until it answers,
and stopped afterwards (the launch the JupyterLab, settings and Formgrader tests share);
and Run All Cells in an open notebook (the JupyterLab and hub tests)."""

from __future__ import annotations

import os
import socket
import subprocess
import sys
import time
import urllib.request
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

TOKEN = "course-workbook-test"


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@contextmanager
def running(
    state: Path,
    args: list[str],
    *,
    cwd: Path,
    env: dict[str, str] | None = None,
    start_timeout: float = 120,
) -> Iterator[str]:
    """JupyterLab with ``args`` (besides port, address and token) run from ``cwd``;
    ``state``: the folder of its config, runtime files and log; ``env``: variables on
    top of this process's. Yields the server's URL (append ``?token=TOKEN``)."""
    state.mkdir(parents=True, exist_ok=True)
    port = free_port()
    full_env = {
        **os.environ,
        **(env or {}),
        "JUPYTER_CONFIG_DIR": str(state / ".jupyter"),
        "JUPYTER_RUNTIME_DIR": str(state / ".runtime"),
    }
    cmd = [sys.executable, "-m", "jupyterlab", *args, "--no-browser", f"--port={port}",
           "--ip=127.0.0.1", f"--ServerApp.token={TOKEN}", "--allow-root"]  # fmt: skip
    log_path = state / "lab.log"
    log = open(log_path, "w")
    proc = subprocess.Popen(cmd, stdout=log, stderr=subprocess.STDOUT, env=full_env, cwd=cwd)
    url = f"http://127.0.0.1:{port}"
    try:
        deadline = time.monotonic() + start_timeout
        while True:
            try:
                urllib.request.urlopen(f"{url}/api/status?token={TOKEN}", timeout=2)
                break
            except OSError:
                if proc.poll() is not None:
                    raise RuntimeError(log_path.read_text()) from None
                if time.monotonic() > deadline:
                    raise RuntimeError(f"JupyterLab did not start in {start_timeout:g} s") from None
                time.sleep(0.25)
        yield url
    finally:
        # the server's own shutdown stops its kernels and exits, in about a second (on
        # SIGTERM a server with a kernel open waited out a 20 s grace, then was killed);
        # a server still there after 10 s (a kernel caught starting) is ended: it only
        # served this test
        if proc.poll() is None:
            try:
                req = urllib.request.Request(
                    f"{url}/api/shutdown?token={TOKEN}", method="POST", data=b""
                )
                urllib.request.urlopen(req, timeout=5)
                proc.wait(timeout=10)
            except (OSError, subprocess.TimeoutExpired):
                pass
        if proc.poll() is None:
            proc.terminate()
            try:
                proc.wait(timeout=5)
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait()
        log.close()


PROMPTS = "[...document.querySelectorAll('.jp-CodeCell .jp-InputPrompt')].map(e => e.textContent)"
IDLE = "() => document.body.innerText.includes('| Idle')"


def run_all(
    page, *, idle_s: float = 90, run_s: float = 240, settle_s: float = 60, wait_start: bool = True
) -> None:
    """Run All Cells in the open notebook and wait until no cell is left to run.

    Waits first for the kernel (the status bar reads "Python 3 (ipykernel) | Idle" once
    it is connected), up to ``idle_s``; then, with ``wait_start``, for Run All to mark
    queued cells "[*]"; then up to ``run_s`` for none to be left, and for the kernel to
    be idle again (up to ``settle_s``)."""
    page.wait_for_function(IDLE, timeout=idle_s * 1000)
    page.click("li.lm-MenuBar-item:has-text('Run')")
    page.click("li.lm-Menu-item:has-text('Run All Cells')")
    if wait_start:
        page.wait_for_function(f"() => {PROMPTS}.some(t => t.includes('*'))", timeout=60_000)
    page.wait_for_function(f"() => !{PROMPTS}.some(t => t.includes('*'))", timeout=run_s * 1000)
    page.wait_for_function(IDLE, timeout=settle_s * 1000)
